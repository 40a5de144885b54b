//! What earlier runs left on this host, and who is alive on it. A participant killed while
//! it made its iceoryx2 resources leaves some that iceoryx2 0.10 cannot reclaim (or waits
//! on forever); this module removes them, bounded, reading iceoryx2 0.10's file layout
//! (`/dev/shm/iox2_*`, `/tmp/iceoryx2/services/*.service`: 0600 while a service is made,
//! 0400 once complete). `tests/faults.rs` leaves such resources behind on purpose.

use std::path::PathBuf;
use std::time::Duration;

use iceoryx2::node::NodeView;
use iceoryx2::prelude::*;

use crate::error::BridgeError;
use crate::liveness::pid_alive;
use crate::node::{check_run_id, ipc_err, spacehil_node};

/// Where POSIX shared memory lives on Linux (iceoryx2's segments).
const SHM_DIR: &str = "/dev/shm";

/// Where iceoryx2 keeps its files and how it names them, from its configuration (a config
/// file, `/etc/iceoryx2/iceoryx2.toml` for instance, may move its root or rename them).
struct Files {
    root: PathBuf,
    prefix: String,
    services: PathBuf,
    nodes: PathBuf,
    service_suffix: String,
    monitor_suffix: String,
    details_suffix: String,
}

fn files() -> Files {
    let g = &Config::global_config().global;
    Files {
        root: PathBuf::from(g.root_path().to_string()),
        prefix: g.prefix.to_string(),
        services: PathBuf::from(g.service_dir().to_string()),
        nodes: PathBuf::from(g.node_dir().to_string()),
        service_suffix: g.service.static_config_storage_suffix.to_string(),
        monitor_suffix: g.node.monitor_suffix.to_string(),
        details_suffix: g.node.static_config_suffix.to_string(),
    }
}

/// How old a zero-size segment must be to count as abandoned: its creator sizes it right
/// after creating it (microseconds), so one this old belongs to a process that died.
const EMPTY_SEGMENT_AFTER: Duration = Duration::from_millis(500);
/// How old an unfinished service file must be to count as abandoned when nothing said so
/// yet (iceoryx2 itself gives up on one after its creation timeout, 1 s).
pub(crate) const UNFINISHED_SERVICE_AFTER: Duration = Duration::from_secs(2);

fn older_than(meta: &std::fs::Metadata, age: Duration) -> bool {
    meta.modified()
        .ok()
        .and_then(|t| t.elapsed().ok())
        .is_some_and(|e| e >= age)
}

/// Removes what a creator killed mid-creation left behind and iceoryx2 0.10 cannot
/// reclaim: zero-size shared-memory segments (its `open` retries forever on
/// `MappingSizeIsZero`, so dead-node cleanup would hang) and never-finalized service
/// files (every later open fails with `HangsInCreation`). Only this user's iceoryx2
/// resources are touched: empty segments older than [`EMPTY_SEGMENT_AFTER`] (one younger
/// is waited for, once, since the next open would hang on it), unfinished service files
/// older than [`UNFINISHED_SERVICE_AFTER`]. Returns how many were removed.
pub fn reclaim_abandoned() -> usize {
    reclaim(UNFINISHED_SERVICE_AFTER, false)
}

fn reclaim(unfinished_after: Duration, wait_young: bool) -> usize {
    use std::os::unix::fs::{MetadataExt, PermissionsExt};
    // SAFETY: geteuid(2) has no preconditions.
    let uid = unsafe { libc::geteuid() };
    let prefix = files().prefix;
    let mut removed = 0;
    for attempt in 0..2 {
        let mut young = false;
        for e in std::fs::read_dir(SHM_DIR).into_iter().flatten().flatten() {
            if !e.file_name().to_string_lossy().starts_with(&prefix) {
                continue;
            }
            let Ok(meta) = e.path().symlink_metadata() else {
                continue;
            };
            if !(meta.is_file() && meta.len() == 0 && meta.uid() == uid) {
                continue;
            }
            if !older_than(&meta, EMPTY_SEGMENT_AFTER) {
                young = true;
            } else if std::fs::remove_file(e.path()).is_ok() {
                removed += 1;
            }
        }
        if !young || attempt == 1 {
            break;
        }
        std::thread::sleep(EMPTY_SEGMENT_AFTER);
    }
    // A service's static config file is created read-write and made read-only once
    // complete. With `wait_young`, one younger than `unfinished_after` is waited for,
    // once: a live creator finishes in microseconds, so what is still unfinished then is
    // abandoned. Only those files: a node's monitor token, owner lock and tags stay
    // read-write for the node's whole life, and removing a live node's would make it
    // look dead to everyone (whose reclaim would then remove its services).
    let f = files();
    for attempt in 0..2 {
        let mut young = false;
        for e in std::fs::read_dir(&f.services)
            .into_iter()
            .flatten()
            .flatten()
        {
            let name = e.file_name().to_string_lossy().to_string();
            if !(name.starts_with(&f.prefix) && name.ends_with(&f.service_suffix)) {
                continue;
            }
            let Ok(meta) = e.path().symlink_metadata() else {
                continue;
            };
            // iceoryx2 0.10: 0600 while being made, 0400 once complete.
            let unfinished = meta.permissions().mode() & 0o777 == 0o600;
            if !(meta.is_file() && meta.uid() == uid && unfinished) {
                continue;
            }
            if !older_than(&meta, unfinished_after) {
                young = true;
            } else if std::fs::remove_file(e.path()).is_ok() {
                removed += 1;
            }
        }
        if !(young && wait_young) || attempt == 1 {
            break;
        }
        std::thread::sleep(unfinished_after);
    }
    removed
}

/// Opens (or creates) service `name` with `open`, through the states a run id's earlier
/// life can leave: a service its last owner is removing (looked at again for up to 1 s),
/// one a creator killed mid-creation left half made (reclaimed once it is 1 s old, then
/// opened once more).
pub(crate) fn open_recovering<T, E: std::fmt::Debug>(
    name: &str,
    open: impl Fn() -> Result<T, E>,
) -> Result<T, BridgeError> {
    let mut tries = 0;
    loop {
        match open() {
            Ok(s) => return Ok(s),
            // Passing states while another participant of the same run id removes what
            // the last run left (or makes the service): looked at again.
            Err(e)
                if [
                    "IsMarkedForDestruction",
                    "DoesNotExist",
                    "IsBeingCreatedByAnotherInstance",
                ]
                .iter()
                .any(|s| format!("{e:?}").contains(s))
                    && tries < 100 =>
            {
                tries += 1;
                std::thread::sleep(Duration::from_millis(10));
            }
            Err(e) => {
                // A service said to hang in creation: its unfinished file is abandoned
                // once it is 1 s old (waited for, if younger).
                // (Another participant of the run may have removed it meanwhile: open
                // once more in any case.)
                let hangs = format!("{e:?}").contains("HangsInCreation");
                let removed = if hangs {
                    reclaim(Duration::from_secs(1), true)
                } else {
                    reclaim(UNFINISHED_SERVICE_AFTER, false)
                };
                if removed == 0 && !hangs {
                    return Err(ipc_err(&format!("service {name}"), e));
                }
                return open().map_err(|e2| {
                    ipc_err(&format!("service {name}"), format!("{e:?}, then {e2:?}"))
                });
            }
        }
    }
}

/// Removes the services of run `run_id` that no live process uses: what an earlier run
/// under this id left when iceoryx2 could not clean it up (a port of a node whose records
/// are already gone keeps a topic's one publisher slot taken for good). Only services
/// made more than `min_age` ago are touched: a participant starting at the same time
/// registers on a service as it opens it, and makes the ones it does not find anew.
pub(crate) fn reclaim_unused_services(
    node: &Node<ipc::Service>,
    run_id: &str,
    min_age: Duration,
) -> usize {
    reclaim_unused(node, &format!("spacehil/{run_id}/"), min_age)
}

/// Removes the services named `prefix...` that no live process uses and that were made
/// more than `min_age` ago.
fn reclaim_unused(node: &Node<ipc::Service>, prefix: &str, min_age: Duration) -> usize {
    use iceoryx2::service::messaging_pattern::MessagingPattern as Pattern;
    use iceoryx2::service::static_config::messaging_pattern::MessagingPattern as Static;
    let mut unused = Vec::new();
    let f = files();
    let _ = ipc::Service::list(node.config(), |s| {
        let d = &s.static_details;
        if d.name().as_str().starts_with(prefix) {
            // Used while a registered node is alive (or another user's, which this one
            // cannot tell): a dead node, or one whose records are gone, uses nothing. A
            // live node also reads as dead while another process's dead-node cleanup
            // holds its owner lock (every participant runs one as it starts): dead is a
            // node whose process is gone.
            let used = s.dynamic_details.as_ref().is_some_and(|dd| {
                dd.nodes.iter().any(|n| match n {
                    NodeState::Alive(_) | NodeState::Inaccessible(_) => true,
                    NodeState::Dead(v) => v
                        .details()
                        .as_ref()
                        .is_some_and(|d| pid_alive(d.process_id().value() as u32)),
                    NodeState::Undefined(_) => false,
                })
            });
            let file = f.services.join(format!(
                "{}{}{}",
                f.prefix,
                d.service_hash().as_str(),
                f.service_suffix
            ));
            let old = file.metadata().is_ok_and(|m| older_than(&m, min_age));
            let pattern = match d.messaging_pattern() {
                Static::PublishSubscribe(_) => Some(Pattern::PublishSubscribe),
                Static::Event(_) => Some(Pattern::Event),
                _ => None,
            };
            if let (false, true, Some(p)) = (used, old, pattern) {
                unused.push((*d.name(), p));
            }
        }
        CallbackProgression::Continue
    });
    let mut removed = 0;
    for (name, pattern) in unused {
        // SAFETY: no live process is registered on the service (checked above), and a
        // participant of this run registers on a service before it uses it.
        if unsafe { node.force_remove_service(&name, pattern) }.unwrap_or(false) {
            removed += 1;
        }
    }
    removed
}

/// Before a launcher starts the participants of run `run_id`: removes what earlier runs
/// under this id left (empty segments, half-made services, services no live process
/// uses, whatever their age: nobody of this run has started yet). Returns how many.
pub fn reclaim_run(run_id: &str) -> Result<usize, BridgeError> {
    check_run_id(run_id)?;
    set_log_level(LogLevel::Error);
    let mut removed = reclaim_abandoned();
    let name = NodeName::new(&format!("spacehil-launcher-{run_id}"))
        .map_err(|e| ipc_err("node name", e))?;
    let node = spacehil_node(&name)?;
    removed += reclaim_unused_services(&node, run_id, Duration::ZERO);
    // What dead runs of any id left (processes killed, SIGKILL, a crashed machine):
    // otherwise every later participant reads it all again as it starts, and a start
    // that takes milliseconds on a clean host takes seconds on one that ran thousands.
    removed += remove_dead_spacehil_nodes(ORPHANED_AFTER);
    removed += reclaim_unused(&node, "spacehil/", ORPHANED_AFTER);
    removed += remove_orphaned_port_files(ORPHANED_AFTER);
    Ok(removed)
}

/// Removes what ports of dead processes left, older than `min_age` and this user's:
/// shared-memory segments (`/dev/shm/{prefix}*`) that no live process maps any more (from
/// `/proc/*/maps`; the management segment every node shares is kept), and event sockets
/// (`{prefix}{id}.event` under the root) that nobody listens on (a connect is refused).
/// iceoryx2 removes them with their node; a node killed (SIGKILL) after its records went
/// leaves them for good, and every later participant reads them all as it starts (on this
/// machine 2,100 of them cost each start 20-30 ms). Processes in another PID namespace
/// that share this `/dev/shm` are not seen: give such a container an iceoryx2 prefix of
/// its own. Returns how many files were removed.
fn remove_orphaned_port_files(min_age: Duration) -> usize {
    use std::os::unix::fs::{FileTypeExt, MetadataExt};
    // SAFETY: geteuid(2) has no preconditions.
    let uid = unsafe { libc::geteuid() };
    let f = files();
    let ours = |meta: &std::fs::Metadata| meta.uid() == uid && older_than(meta, min_age);
    let mut removed = 0;
    let candidates: Vec<PathBuf> = std::fs::read_dir(SHM_DIR)
        .into_iter()
        .flatten()
        .flatten()
        .filter(|e| {
            let name = e.file_name().to_string_lossy().to_string();
            name.starts_with(&f.prefix) && !name.contains("_node.")
        })
        .filter(|e| {
            e.path()
                .symlink_metadata()
                .is_ok_and(|m| m.is_file() && ours(&m))
        })
        .map(|e| e.path())
        .collect();
    if !candidates.is_empty() {
        let mapped = mapped_shm_files();
        for p in candidates {
            if !mapped.contains(&p) && std::fs::remove_file(&p).is_ok() {
                removed += 1;
            }
        }
    }
    for e in std::fs::read_dir(&f.root).into_iter().flatten().flatten() {
        let name = e.file_name().to_string_lossy().to_string();
        if !(name.starts_with(&f.prefix) && name.ends_with(".event")) {
            continue;
        }
        let Ok(meta) = e.path().symlink_metadata() else {
            continue;
        };
        if !(meta.file_type().is_socket() && ours(&meta)) {
            continue;
        }
        let listened = std::os::unix::net::UnixDatagram::unbound()
            .and_then(|s| s.connect(e.path()))
            .is_ok();
        if !listened && std::fs::remove_file(e.path()).is_ok() {
            removed += 1;
        }
    }
    removed
}

/// How old what a dead run left must be before a launcher of another run removes it: far
/// longer than any participant takes to register on what it makes.
const ORPHANED_AFTER: Duration = Duration::from_secs(60);

/// Removes the records of dead nodes that iceoryx2's own dead-node cleanup could not
/// remove (their services were already removed, or left inconsistent by a kill): spacehil
/// nodes whose process is gone, dead nodes without details, records left inconsistent and
/// records without a monitor token, once they are older than `min_age`. Returns how many.
fn remove_dead_spacehil_nodes(min_age: Duration) -> usize {
    let mut dead = Vec::new();
    let _ = Node::<ipc::Service>::list(Config::global_config(), |state| {
        if let NodeState::Dead(view) = &state {
            // A spacehil node whose process is gone, or a dead node whose details a
            // cleanup already removed (nothing of it is left to clean but its records).
            let removable = match view.details() {
                Some(d) => {
                    d.name().as_str().starts_with("spacehil-")
                        && !pid_alive(d.process_id().value() as u32)
                }
                None => true,
            };
            if removable {
                if let Ok(id) = u128::from_str_radix(&view.id().to_string(), 16) {
                    dead.push(id);
                }
            }
        }
        // Records left half made or half removed (a process killed meanwhile): old ones
        // belong to no live process.
        if let NodeState::Undefined(id) = &state {
            if let Ok(id) = u128::from_str_radix(&id.to_string(), 16) {
                dead.push(id);
            }
        }
        CallbackProgression::Continue
    });
    let f = files();
    let nodes = &f.nodes;
    dead.extend(tokenless_nodes(&f));
    let mut removed = 0;
    for id in dead {
        let dir = nodes.join(id.to_string());
        let old = dir.metadata().is_ok_and(|m| older_than(&m, min_age));
        if old && std::fs::remove_dir_all(&dir).is_ok() {
            let _ = std::fs::remove_file(
                nodes.join(format!("{}{id}{}_context", f.prefix, f.monitor_suffix)),
            );
            removed += 1;
        }
    }
    removed
}

/// Node records without a monitor token (`iox2_ID.node_monitor`): iceoryx2 lists only
/// nodes with a token, so it never sees these again (a dead node's cleanup interrupted
/// after it removed the token). A live node holds its token from the moment it has made
/// its records, so only ones older than a creation (see the caller) are taken, and only
/// spacehil's or ones without details.
fn tokenless_nodes(f: &Files) -> Vec<u128> {
    let mut found = Vec::new();
    for e in std::fs::read_dir(&f.nodes).into_iter().flatten().flatten() {
        let name = e.file_name().to_string_lossy().to_string();
        let Ok(id) = name.parse::<u128>() else {
            continue;
        };
        if f.nodes
            .join(format!("{}{id}{}", f.prefix, f.monitor_suffix))
            .exists()
        {
            continue;
        }
        let details = std::fs::read_to_string(
            e.path()
                .join(format!("{}node{}", f.prefix, f.details_suffix)),
        );
        let spacehil = details.as_ref().map_or(true, |d| {
            d.lines()
                .any(|l| l.trim_start().starts_with("name = \"spacehil-"))
        });
        if spacehil {
            found.push(id);
        }
    }
    found
}

/// Every `/dev/shm` file that a process this one can look at has mapped.
fn mapped_shm_files() -> std::collections::HashSet<PathBuf> {
    let mut mapped = std::collections::HashSet::new();
    for e in std::fs::read_dir("/proc").into_iter().flatten().flatten() {
        let is_pid = e
            .file_name()
            .to_string_lossy()
            .bytes()
            .all(|b| b.is_ascii_digit());
        let Ok(maps) = std::fs::read_to_string(e.path().join("maps"))
            .map_err(|_| ())
            .and_then(|m| if is_pid { Ok(m) } else { Err(()) })
        else {
            continue;
        };
        for line in maps.lines() {
            if let Some(at) = line.find("/dev/shm/") {
                let path = line[at..].trim_end_matches(" (deleted)");
                mapped.insert(PathBuf::from(path));
            }
        }
    }
    mapped
}

/// The pid of a live process, other than this one, with an iceoryx2 node named `name`.
pub(crate) fn live_node_named(name: &str) -> Option<u32> {
    let me = std::process::id();
    let mut found = None;
    let _ = Node::<ipc::Service>::list(Config::global_config(), |state| {
        if let NodeState::Alive(view) = state {
            if let Some(d) = view.details() {
                let pid = d.process_id().value() as u32;
                if d.name().as_str() == name && pid != me && pid_alive(pid) {
                    found = Some(pid);
                    return CallbackProgression::Stop;
                }
            }
        }
        CallbackProgression::Continue
    });
    found
}

/// `(role, pid)` of every live participant of run `run_id` on this host (from the
/// iceoryx2 node names `spacehil-<role>-<run_id>`), for a launcher that watches them.
pub fn participants_of(run_id: &str) -> Vec<(String, u32)> {
    set_log_level(LogLevel::Error);
    let suffix = format!("-{run_id}");
    let mut out = Vec::new();
    let _ = Node::<ipc::Service>::list(Config::global_config(), |state| {
        if let NodeState::Alive(view) = state {
            if let Some(d) = view.details() {
                let name = d.name().as_str();
                if let Some(role) = name
                    .strip_prefix("spacehil-")
                    .and_then(|r| r.strip_suffix(suffix.as_str()))
                {
                    out.push((role.to_string(), d.process_id().value() as u32));
                }
            }
        }
        CallbackProgression::Continue
    });
    out
}
