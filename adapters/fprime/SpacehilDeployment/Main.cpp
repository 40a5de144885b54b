// The sample F´ deployment as a spacehil flight software:
//   SpacehilDeployment [RUN_ID]
// joins run RUN_ID (default: the SPACEHIL_RUN_ID that `spacehil run` sets), flies it with the
// JointHold law and exits 0 if the run completed, 1 if the plant ended it otherwise, 2 if the
// link failed (said by an event on the console, and on stderr as the process ends).
#include <Os/Os.hpp>
#include <Os/Task.hpp>
#include <cstdio>
#include <cstring>

#include "SpacehilDeployment/Top/SpacehilDeploymentTopology.hpp"

int main(int argc, char* argv[]) {
    if (argc > 2 || (argc == 2 && (std::strcmp(argv[1], "-h") == 0 || std::strcmp(argv[1], "--help") == 0))) {
        std::printf("usage: %s [RUN_ID]\n  joins the spacehil run RUN_ID (default: SPACEHIL_RUN_ID) and flies it\n",
                    argv[0]);
        return argc == 2 ? 0 : 2;
    }
    Os::init();
    SpacehilDeployment::TopologyState state;
    SpacehilDeployment::setupTopology(state);
    SpacehilDeployment::spacehilLink.fly(argc == 2 ? argv[1] : nullptr);
    while (!SpacehilDeployment::spacehilLink.finished()) {
        Os::Task::delay(Fw::TimeInterval(0, 10 * 1000));
    }
    SpacehilDeployment::teardownTopology(state);
    const int status = SpacehilDeployment::spacehilLink.exitStatus();
    std::fprintf(status == 0 ? stdout : stderr, "SpacehilDeployment: %s\n",
                 SpacehilDeployment::spacehilLink.statusText());
    return status;
}
