// The sample deployment's topology, in the order the autocoder's functions must run.
#include "SpacehilDeployment/Top/SpacehilDeploymentTopology.hpp"

namespace SpacehilDeployment {

void setupTopology(const TopologyState& state) {
    initComponents(state);
    setBaseIds();
    connectComponents();
    regCommands();
    configComponents(state);
    loadParameters();
    startTasks(state);
}

void teardownTopology(const TopologyState& state) {
    stopTasks(state);
    freeThreads(state);
    tearDownComponents(state);
}

}  // namespace SpacehilDeployment
