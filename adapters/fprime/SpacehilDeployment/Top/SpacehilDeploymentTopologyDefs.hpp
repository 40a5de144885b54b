// What the topology autocoder needs of the sample deployment: its state type and the health
// ping limits of the components that answer pings.
#ifndef SPACEHIL_DEPLOYMENT_TOPOLOGY_DEFS_HPP
#define SPACEHIL_DEPLOYMENT_TOPOLOGY_DEFS_HPP

#include <FpConfig.hpp>

namespace SpacehilDeployment {

//! Nothing to carry: the run id comes from the command line or SPACEHIL_RUN_ID.
struct TopologyState {};

namespace PingEntries {
namespace SpacehilDeployment_tlmSend {
enum { WARN = 3, FATAL = 5 };
}
}  // namespace PingEntries

}  // namespace SpacehilDeployment

#endif
