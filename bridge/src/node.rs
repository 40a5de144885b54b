//! The process's iceoryx2 node as spacehil makes it, and the names it checks: below both
//! the transport (`ipc`) and the clean-up of what crashed runs left (`reclaim`).

use iceoryx2::prelude::*;

use crate::error::BridgeError;

/// A run id: 1 to 31 characters of `[A-Za-z0-9._-]` (it becomes part of service and node
/// names).
pub fn check_run_id(run_id: &str) -> Result<(), BridgeError> {
    let ok_char = |c: char| c.is_ascii_alphanumeric() || matches!(c, '.' | '_' | '-');
    if run_id.is_empty()
        || run_id.len() >= spacehil_interface::NAME_LEN
        || !run_id.chars().all(ok_char)
    {
        return Err(BridgeError::Ipc(format!(
            "run id {run_id:?} must be 1 to {} characters of letters, digits, '.', '_' and '-'",
            spacehil_interface::NAME_LEN - 1
        )));
    }
    Ok(())
}

/// An iceoryx2 node named `name` that leaves dead-node cleanup to spacehil: iceoryx2 does
/// it on its own when a node is made and on every service open, waiting up to its 1 s
/// creation timeout per dead node that another process claimed to clean (after a killed
/// run, seconds per service). Here it is done once, without waiting, as the node is made
/// (stale shared memory of processes killed by SIGKILL is released), and again where a
/// dead node is in the way.
pub(crate) fn spacehil_node(name: &NodeName) -> Result<Node<ipc::Service>, BridgeError> {
    let mut config = Config::global_config().clone();
    config.global.node.cleanup_dead_nodes_on_creation = false;
    config.global.node.cleanup_dead_nodes_on_destruction = false;
    config.global.service.cleanup_dead_nodes_on_open = false;
    let node = NodeBuilder::new()
        .name(name)
        .config(&config)
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<ipc::Service>()
        .map_err(|e| ipc_err("cannot create the iceoryx2 node", e))?;
    let _ = node.try_cleanup_dead_nodes();
    Ok(node)
}

pub(crate) fn ipc_err(what: &str, e: impl std::fmt::Debug) -> BridgeError {
    BridgeError::Ipc(format!("{what}: {e:?}"))
}
