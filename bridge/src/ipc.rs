//! The iceoryx2 transport: one publish-subscribe service per topic, named
//! `spacehil/<run_id>/<topic>`, each paired with an event service that wakes the receiver.
//! A receiver spins on its subscriber for a configurable budget, then blocks on the event
//! listener in short slices, checking between slices that the peer process is alive, so a
//! dead or stalled peer is reported (role, pid, last tick) within a bounded time.
//!
//! Every topic but `ready` has exactly one publisher (the participant that owns it): a
//! second process that tries to publish there is refused by iceoryx2 and named here, and
//! a service someone else made with other settings is refused. Every wait is bounded
//! (iceoryx2 reads a timeout under 1 us as "forever"; a signal's EINTR is retried).

use std::time::{Duration, Instant};

use iceoryx2::node::NodeView;
use iceoryx2::port::backpressure_strategy::BackpressureStrategy;
use iceoryx2::port::listener::{Listener, ListenerWaitError};
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::port::update_connections::UpdateConnections;
use iceoryx2::port::{BackpressureAction, BackpressureInfo};
use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::PortFactory;

use crate::error::{BridgeError, Peer};
pub use crate::liveness::{pid_alive, pid_state, silent_peer, PidState};
pub use crate::node::check_run_id;
use crate::node::{ipc_err, spacehil_node};
use crate::reclaim::{
    live_node_named, open_recovering, reclaim_abandoned, reclaim_unused_services,
    UNFINISHED_SERVICE_AFTER,
};
pub use crate::reclaim::{participants_of, reclaim_run};
use crate::spin::{Spin, Usage};

/// Most processes on one run (plant, gnc, recorder, observers).
const MAX_PORTS: usize = 8;

/// Publishers a topic admits: `ready` is answered by every participant, every other
/// topic has one owner.
fn max_publishers(topic: &str) -> usize {
    if topic == "ready" {
        MAX_PORTS
    } else {
        1
    }
}

/// The shortest slice handed to a blocking wait (iceoryx2 turns a timeout of less than a
/// microsecond into a socket timeout of zero, which blocks forever).
const MIN_SLICE: Duration = Duration::from_millis(1);

/// How receivers wait.
#[derive(Clone, Copy, Debug)]
pub struct WaitPolicy {
    /// Busy-poll this long before blocking.
    pub spin: Duration,
    /// Longest a lockstep wait may last before the peer counts as stalled.
    pub stall_timeout: Duration,
}

impl Default for WaitPolicy {
    fn default() -> Self {
        Self {
            spin: Duration::from_micros(300),
            stall_timeout: Duration::from_secs(1),
        }
    }
}

/// The name of a topic's service in a run.
pub fn service_name(run_id: &str, topic: &str) -> String {
    format!("spacehil/{run_id}/{topic}")
}

type PubSub<M> =
    iceoryx2::service::port_factory::publish_subscribe::PortFactory<ipc::Service, M, ()>;
type Services<M> = (
    PubSub<M>,
    iceoryx2::service::port_factory::event::PortFactory<ipc::Service>,
);

/// The pids of the processes with a publisher on `ps`.
fn publisher_pids<M: ZeroCopySend + Copy + std::fmt::Debug + 'static>(ps: &PubSub<M>) -> Vec<u32> {
    let mut pids = Vec::new();
    ps.dynamic_config().list_publishers(|d| {
        if let Ok(pid) = d.node_id.pid::<ipc::Service>() {
            pids.push(pid.value() as u32);
        }
        CallbackProgression::Continue
    });
    pids
}

/// ": nodes pid A (name), ..." of the live nodes on `ps`, for error messages.
fn nodes_of<M: ZeroCopySend + Copy + std::fmt::Debug + 'static>(ps: &PubSub<M>) -> String {
    let mut out = Vec::new();
    let _ = ps.nodes(|state| {
        if let NodeState::Alive(view) = state {
            if let Some(d) = view.details() {
                out.push(format!(
                    "pid {} ({})",
                    d.process_id().value(),
                    d.name().as_str()
                ));
            }
        }
        CallbackProgression::Continue
    });
    if out.is_empty() {
        String::new()
    } else {
        format!("; it is open in {}", out.join(", "))
    }
}

/// The process's iceoryx2 node; removes what crashed runs left behind.
pub struct Participant {
    node: Node<ipc::Service>,
    run_id: String,
}

impl Participant {
    /// Joins run `run_id` as `role`. Refuses a run id whose `role` is taken by a live
    /// process (naming its pid); first reclaims what dead processes left behind.
    pub fn new(role: &str, run_id: &str) -> Result<Self, BridgeError> {
        check_run_id(run_id)?;
        set_log_level(LogLevel::Error);
        let node_name = format!("spacehil-{role}-{run_id}");
        if let Some(pid) = live_node_named(&node_name) {
            return Err(BridgeError::RunIdInUse {
                run_id: run_id.to_string(),
                role: role.to_string(),
                pid,
            });
        }
        // Before any open: a dead creator's zero-size segment would make iceoryx2 wait
        // forever, in the dead-node cleanup below or in a service open.
        reclaim_abandoned();
        let name = NodeName::new(&node_name).map_err(|e| ipc_err("node name", e))?;
        let node = spacehil_node(&name)?;
        reclaim_unused_services(&node, run_id, UNFINISHED_SERVICE_AFTER);
        Ok(Self {
            node,
            run_id: run_id.to_string(),
        })
    }

    pub fn run_id(&self) -> &str {
        &self.run_id
    }

    fn services<M: ZeroCopySend + Copy + std::fmt::Debug + 'static>(
        &self,
        topic: &str,
        buffer: usize,
        history: usize,
    ) -> Result<Services<M>, BridgeError> {
        self.services_with(topic, buffer, history, true)
    }

    fn services_with<M: ZeroCopySend + Copy + std::fmt::Debug + 'static>(
        &self,
        topic: &str,
        buffer: usize,
        history: usize,
        safe_overflow: bool,
    ) -> Result<Services<M>, BridgeError> {
        let name = service_name(&self.run_id, topic);
        let sn = ServiceName::new(&name).map_err(|e| ipc_err("service name", e))?;
        let publishers = max_publishers(topic);
        let open = || {
            self.node
                .service_builder(&sn)
                .publish_subscribe::<M>()
                .max_publishers(publishers)
                .max_subscribers(MAX_PORTS)
                .max_nodes(MAX_PORTS + 2)
                .subscriber_max_buffer_size(buffer)
                .history_size(history)
                .enable_safe_overflow(safe_overflow)
                .open_or_create()
        };
        let ps = open_recovering(&name, open).map_err(|e| self.squatted::<M>(&sn, &name, e))?;
        if ps.static_config().max_publishers() != publishers {
            return Err(BridgeError::Intruder(format!(
                "the service {name} was made by another program with other settings ({} \
                 publishers where spacehil allows {publishers}){}",
                ps.static_config().max_publishers(),
                nodes_of(&ps)
            )));
        }
        let en =
            ServiceName::new(&format!("{name}/wake")).map_err(|e| ipc_err("service name", e))?;
        let ev = open_recovering(&format!("{name}/wake"), || {
            self.node
                .service_builder(&en)
                .event()
                .max_notifiers(MAX_PORTS)
                .max_listeners(MAX_PORTS)
                .max_nodes(MAX_PORTS + 2)
                .open_or_create()
        })?;
        Ok((ps, ev))
    }

    /// Why the service `name` could not be opened, naming the processes that hold it when
    /// another program made it with settings spacehil cannot use (a squatter on the run id).
    fn squatted<M: ZeroCopySend + Copy + std::fmt::Debug + 'static>(
        &self,
        sn: &ServiceName,
        name: &str,
        e: BridgeError,
    ) -> BridgeError {
        let Ok(ps) = self
            .node
            .service_builder(sn)
            .publish_subscribe::<M>()
            .open()
        else {
            return e;
        };
        let held = nodes_of(&ps);
        if held.is_empty() {
            return e;
        }
        BridgeError::Intruder(format!(
            "the service {name} was made by another program, with settings spacehil cannot \
             use{held}: stop it, or choose another --run-id ({e})"
        ))
    }

    /// The topic's publisher, made by `make`. A slot held by a process that is gone (its
    /// node not cleaned up yet) is freed and `make` tried again; one held by a live
    /// process is refused, naming it.
    fn publisher<M, P, E>(
        &self,
        ps: &PubSub<M>,
        topic: &str,
        make: impl Fn(&PubSub<M>) -> Result<P, E>,
    ) -> Result<P, BridgeError>
    where
        M: ZeroCopySend + Copy + std::fmt::Debug + 'static,
        E: std::fmt::Debug,
    {
        match make(ps) {
            Ok(p) => Ok(p),
            Err(e) => {
                let holders = publisher_pids(ps);
                if holders.is_empty() || holders.iter().any(|p| pid_alive(*p)) {
                    return Err(self.publisher_refused(ps, topic, e));
                }
                let _ = self
                    .node
                    .blocking_cleanup_dead_nodes(Duration::from_millis(500));
                make(ps).map_err(|e| self.publisher_refused(ps, topic, e))
            }
        }
    }

    /// Why a publisher on `topic` was refused: another process holds the topic's one
    /// publisher slot (named), or iceoryx2's own reason.
    fn publisher_refused<M: ZeroCopySend + Copy + std::fmt::Debug + 'static>(
        &self,
        ps: &PubSub<M>,
        topic: &str,
        e: impl std::fmt::Debug,
    ) -> BridgeError {
        let holders = publisher_pids(ps);
        if holders.is_empty() {
            return ipc_err(&format!("publisher on {topic}"), e);
        }
        let pids: Vec<String> = holders.iter().map(|p| p.to_string()).collect();
        BridgeError::Intruder(format!(
            "process {} already publishes on {}: it is not part of this run (another run with \
             the same --run-id, or an intruder)",
            pids.join(", "),
            service_name(&self.run_id, topic)
        ))
    }

    /// A sender on `topic`.
    pub fn sender<M: ZeroCopySend + Copy + std::fmt::Debug + 'static>(
        &self,
        topic: &str,
        buffer: usize,
        history: usize,
    ) -> Result<Tx<M>, BridgeError> {
        let (ps, ev) = self.services::<M>(topic, buffer, history)?;
        Ok(Tx {
            publisher: self.publisher(&ps, topic, |ps| ps.publisher_builder().create())?,
            notifier: ev
                .notifier_builder()
                .create()
                .map_err(|e| ipc_err(&format!("notifier on {topic}"), e))?,
            lossless: None,
            wake: true,
        })
    }

    /// A lossless sender on `topic`: a full receiver buffer blocks the sender (the run
    /// slows down) for at most `timeout`, after which `send` fails with
    /// [`BridgeError::NotDraining`]. Receivers must be connected (see [`Tx::connect`]).
    pub fn lossless_sender<M: ZeroCopySend + Copy + std::fmt::Debug + 'static>(
        &self,
        topic: &str,
        buffer: usize,
        timeout: Duration,
    ) -> Result<Tx<M>, BridgeError> {
        let (ps, ev) = self.services_with::<M>(topic, buffer, 0, false)?;
        let publisher = self.publisher(&ps, topic, |ps| {
            ps.publisher_builder()
                .backpressure_strategy(BackpressureStrategy::RetryUntilDelivered)
                .set_backpressure_handler(move |info: &BackpressureInfo| {
                    if info.elapsed_time > timeout {
                        BackpressureAction::DiscardDataAndFail
                    } else {
                        if info.retries > 64 {
                            std::thread::sleep(Duration::from_micros(50));
                        }
                        BackpressureAction::Retry
                    }
                })
                .create()
        })?;
        Ok(Tx {
            publisher,
            notifier: ev
                .notifier_builder()
                .create()
                .map_err(|e| ipc_err(&format!("notifier on {topic}"), e))?,
            lossless: Some((topic.to_string(), timeout)),
            wake: true,
        })
    }

    /// A receiver for a [`Participant::lossless_sender`] on `topic`.
    pub fn lossless_receiver<M: ZeroCopySend + Copy + std::fmt::Debug + 'static>(
        &self,
        topic: &str,
        buffer: usize,
    ) -> Result<Rx<M>, BridgeError> {
        let (ps, ev) = self.services_with::<M>(topic, buffer, 0, false)?;
        Rx::new(ps, ev, topic)
    }

    /// A receiver on `topic`.
    pub fn receiver<M: ZeroCopySend + Copy + std::fmt::Debug + 'static>(
        &self,
        topic: &str,
        buffer: usize,
        history: usize,
    ) -> Result<Rx<M>, BridgeError> {
        let (ps, ev) = self.services::<M>(topic, buffer, history)?;
        Rx::new(ps, ev, topic)
    }
}

/// Sends copies of `M` on one topic and wakes its receivers.
pub struct Tx<M: ZeroCopySend + Copy + std::fmt::Debug + 'static> {
    publisher: Publisher<ipc::Service, M, ()>,
    notifier: Notifier<ipc::Service>,
    /// For lossless senders: topic and backpressure time limit.
    lossless: Option<(String, Duration)>,
    /// Whether `send` fires the wake-up event.
    wake: bool,
}

impl<M: ZeroCopySend + Copy + std::fmt::Debug + 'static> Tx<M> {
    /// The publisher's system-wide id (what receivers see as a sample's origin).
    pub fn id(&self) -> u128 {
        self.publisher.id().value()
    }

    pub fn send(&self, m: &M) -> Result<(), BridgeError> {
        self.publisher
            .send_copy(*m)
            .map_err(|e| match &self.lossless {
                Some((topic, timeout)) => BridgeError::NotDraining {
                    topic: topic.clone(),
                    waited_ms: timeout.as_millis() as u64,
                },
                None => ipc_err("send", e),
            })?;
        if self.wake {
            self.notifier.notify().map_err(|e| ipc_err("notify", e))?;
        }
        Ok(())
    }

    /// Sends without waking blocked receivers (they still find the sample when they look).
    pub fn quiet(mut self) -> Self {
        self.wake = false;
        self
    }

    /// Connects to the receivers that exist now (lossless delivery reaches only these).
    pub fn connect(&self) -> Result<(), BridgeError> {
        self.publisher
            .update_connections()
            .map_err(|e| ipc_err("update connections", e))
    }
}

/// Receives `M` from one topic.
pub struct Rx<M: ZeroCopySend + Copy + std::fmt::Debug + 'static> {
    service: PubSub<M>,
    subscriber: Subscriber<ipc::Service, M, ()>,
    listener: Listener<ipc::Service>,
    /// What this receiver's waits have taught it about spinning.
    spin: Spin,
}

impl<M: ZeroCopySend + Copy + std::fmt::Debug + 'static> Rx<M> {
    fn new(
        service: PubSub<M>,
        ev: iceoryx2::service::port_factory::event::PortFactory<ipc::Service>,
        topic: &str,
    ) -> Result<Self, BridgeError> {
        Ok(Rx {
            subscriber: service
                .subscriber_builder()
                .create()
                .map_err(|e| ipc_err(&format!("subscriber on {topic}"), e))?,
            listener: ev
                .listener_builder()
                .create()
                .map_err(|e| ipc_err(&format!("listener on {topic}"), e))?,
            service,
            spin: Spin::default(),
        })
    }

    /// The next sample, if one is there.
    pub fn try_recv(&self) -> Result<Option<M>, BridgeError> {
        Ok(self.try_recv_from()?.map(|(m, _)| m))
    }

    /// The next sample and the id of the publisher that sent it.
    pub fn try_recv_from(&self) -> Result<Option<(M, u128)>, BridgeError> {
        match self.subscriber.receive() {
            Ok(Some(s)) => Ok(Some((*s, s.origin().value()))),
            Ok(None) => Ok(None),
            Err(e) => Err(ipc_err("receive", e)),
        }
    }

    /// The pid of the publisher `origin` (a sample's), if it is still there. Looks through
    /// the service's publishers without allocating.
    pub fn publisher_pid(&self, origin: u128) -> Option<u32> {
        let mut found = None;
        self.service.dynamic_config().list_publishers(|d| {
            if d.publisher_id.value() == origin {
                found = d
                    .node_id
                    .pid::<ipc::Service>()
                    .map(|p| p.value() as u32)
                    .ok();
                return CallbackProgression::Stop;
            }
            CallbackProgression::Continue
        });
        found
    }

    /// `(publisher id, pid)` of every publisher on the topic now.
    pub fn publishers(&self) -> Vec<(u128, u32)> {
        let mut out = Vec::new();
        self.service.dynamic_config().list_publishers(|d| {
            let pid = d
                .node_id
                .pid::<ipc::Service>()
                .map(|p| p.value() as u32)
                .unwrap_or(0);
            out.push((d.publisher_id.value(), pid));
            CallbackProgression::Continue
        });
        out
    }

    /// Connects to the senders that exist now. A lossless receiver must do this after the
    /// sender exists (after Hello) and before answering Ready.
    pub fn connect(&self) -> Result<(), BridgeError> {
        self.subscriber
            .update_connections()
            .map_err(|e| ipc_err("update connections", e))
    }

    /// Blocks up to `slice` (at least [`MIN_SLICE`]) for a wake-up. A signal that
    /// interrupts the wait (SIGSTOP/SIGCONT, Ctrl-Z then `fg`) is no fault: it returns
    /// early and the caller looks again.
    pub fn block(&self, slice: Duration) -> Result<(), BridgeError> {
        match self.listener.timed_wait(|_| {}, slice.max(MIN_SLICE)) {
            Ok(_) | Err(ListenerWaitError::InterruptSignal) => Ok(()),
            Err(e) => Err(ipc_err("wait", e)),
        }
    }
}

/// Waits until `poll` yields a value: spins for what `rx` has learnt pays (at most
/// `policy.spin`; see [`crate::spin`]), then blocks on `rx`'s listener in slices of at
/// most 20 ms, checking `peer` between slices. Gives up at `deadline` with `Ok(None)`, or
/// with an error naming the peer if it died.
pub fn wait_until<M, T>(
    rx: &Rx<M>,
    policy: &WaitPolicy,
    deadline: Instant,
    peer: Option<&Peer>,
    mut poll: impl FnMut() -> Result<Option<T>, BridgeError>,
) -> Result<Option<T>, BridgeError>
where
    M: ZeroCopySend + Copy + std::fmt::Debug + 'static,
{
    let start = Instant::now();
    let budget = rx.spin.budget(policy.spin);
    let before = (!budget.is_zero()).then(Usage::now);
    let lost_core = |spun: Duration| before.is_some_and(|u| u.lost_core(spun));
    // Whether the spin lost its core, judged over the spin alone (blocking is no loss).
    let mut preempted = None;
    let mut blocked = false;
    loop {
        if let Some(v) = poll()? {
            let preempted = preempted.unwrap_or_else(|| lost_core(start.elapsed()));
            rx.spin.observe(start.elapsed(), policy.spin, preempted);
            return Ok(Some(v));
        }
        let now = Instant::now();
        if now < deadline && now - start < budget {
            std::hint::spin_loop();
            continue;
        }
        if preempted.is_none() {
            preempted = Some(lost_core(now - start));
        }
        // The peer is looked at after a slice that brought nothing (not before the first:
        // that would cost a /proc read on every wait that blocks), and also at the
        // deadline, so that a caller with short deadlines still learns of a death.
        if let (Some(p), true) = (peer, blocked) {
            if !pid_alive(p.pid) {
                // One last look: it may have answered just before dying.
                if let Some(v) = poll()? {
                    return Ok(Some(v));
                }
                return Err(BridgeError::PeerDied(p.clone()));
            }
        }
        if now >= deadline {
            return Ok(None);
        }
        let slice = (deadline - now).clamp(MIN_SLICE, Duration::from_millis(20));
        rx.block(slice)?;
        blocked = true;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_service_squatted_with_other_settings_is_refused_naming_the_squatter() {
        let id = format!("tsq{}", std::process::id());
        let node = NodeBuilder::new().create::<ipc::Service>().unwrap();
        let sn = ServiceName::new(&service_name(&id, "hello")).unwrap();
        let _squat = node
            .service_builder(&sn)
            .publish_subscribe::<spacehil_interface::Hello>()
            .max_subscribers(1)
            .create()
            .unwrap();
        let part = Participant::new("test", &id).unwrap();
        match part.receiver::<spacehil_interface::Hello>("hello", 1, 1) {
            Err(BridgeError::Intruder(m)) => assert!(
                m.contains(&format!("it is open in pid {}", std::process::id())),
                "{m}"
            ),
            Err(e) => panic!("refused without naming the squatter: {e}"),
            Ok(_) => panic!("a squatted service was used"),
        }
    }

    #[test]
    fn waits_with_deadlines_under_a_microsecond_end() {
        // iceoryx2 reads a timeout under 1 us as a socket timeout of 0: "wait forever".
        let id = format!("tw{}", std::process::id());
        let (tx, done) = std::sync::mpsc::channel();
        std::thread::spawn(move || {
            let part = Participant::new("test", &id).unwrap();
            let rx: Rx<spacehil_interface::End> = part.receiver("end", 1, 1).unwrap();
            let policy = WaitPolicy {
                spin: Duration::ZERO,
                stall_timeout: Duration::from_secs(1),
            };
            for ns in 0..500u64 {
                let deadline = Instant::now() + Duration::from_nanos(ns % 1500);
                let got = wait_until(&rx, &policy, deadline, None, || rx.try_recv());
                assert!(matches!(got, Ok(None)));
            }
            let _ = tx.send(());
        });
        // A bound for a hang, not a timing check: 500 waits of a few ms each.
        assert!(
            done.recv_timeout(Duration::from_secs(60)).is_ok(),
            "a wait with a sub-microsecond deadline did not return"
        );
    }

    #[test]
    fn a_short_wait_names_a_dead_peer() {
        let mut child = std::process::Command::new("true").spawn().unwrap();
        let pid = child.id();
        child.wait().unwrap();
        let id = format!("td{}", std::process::id());
        let part = Participant::new("test", &id).unwrap();
        let rx: Rx<spacehil_interface::End> = part.receiver("end", 1, 1).unwrap();
        let policy = WaitPolicy {
            spin: Duration::ZERO,
            stall_timeout: Duration::from_secs(1),
        };
        let peer = Peer {
            role: "gnc",
            pid,
            last_tick: 7,
        };
        let deadline = Instant::now() + Duration::from_millis(2);
        let got = wait_until(&rx, &policy, deadline, Some(&peer), || rx.try_recv());
        assert!(matches!(got, Err(BridgeError::PeerDied(p)) if p.pid == pid));
    }

    #[test]
    fn run_ids_are_checked() {
        for bad in ["", "a/b", "x".repeat(32).as_str(), "a b", "../x", "ü"] {
            assert!(check_run_id(bad).is_err(), "{bad:?}");
        }
        assert!(check_run_id("r1234-abc_9.x").is_ok());
    }
}
