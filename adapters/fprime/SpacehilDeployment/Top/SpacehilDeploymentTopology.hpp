// The sample deployment's topology: set up (components made, connected, tasks started) and
// torn down.
#ifndef SPACEHIL_DEPLOYMENT_TOPOLOGY_HPP
#define SPACEHIL_DEPLOYMENT_TOPOLOGY_HPP

#include "SpacehilDeployment/Top/SpacehilDeploymentTopologyAc.hpp"

namespace SpacehilDeployment {

void setupTopology(const TopologyState& state);

void teardownTopology(const TopologyState& state);

}  // namespace SpacehilDeployment

#endif
