//! The iceoryx2 transport: one publish-subscribe service per topic, named
//! `spacehil/<run_id>/<topic>`, each paired with an event service that wakes the receiver.
//! A receiver spins on its subscriber for a configurable budget, then blocks on the event
//! listener in short slices, checking between slices that the peer process is alive, so a
//! dead or stalled peer is reported (role, pid, last tick) within a bounded time.

use std::time::{Duration, Instant};

use iceoryx2::port::backpressure_strategy::BackpressureStrategy;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::port::update_connections::UpdateConnections;
use iceoryx2::port::{BackpressureAction, BackpressureInfo};
use iceoryx2::prelude::*;

use crate::error::{BridgeError, Peer};

/// Most processes on one run (plant, gnc, recorder, observers).
const MAX_PORTS: usize = 8;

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

/// Whether process `pid` is alive (not gone, not a zombie).
pub fn pid_alive(pid: u32) -> bool {
    match std::fs::read_to_string(format!("/proc/{pid}/stat")) {
        Ok(stat) => {
            // "pid (comm) S ...": the state follows the last ')'.
            let state = stat
                .rsplit(')')
                .next()
                .and_then(|r| r.trim_start().chars().next());
            !matches!(state, Some('Z') | Some('X') | None)
        }
        Err(_) => false,
    }
}

type Services<M> = (
    iceoryx2::service::port_factory::publish_subscribe::PortFactory<ipc::Service, M, ()>,
    iceoryx2::service::port_factory::event::PortFactory<ipc::Service>,
);

/// The process's iceoryx2 node; removes what crashed runs left behind.
pub struct Participant {
    node: Node<ipc::Service>,
    run_id: String,
}

fn ipc_err(what: &str, e: impl std::fmt::Debug) -> BridgeError {
    BridgeError::Ipc(format!("{what}: {e:?}"))
}

impl Participant {
    pub fn new(role: &str, run_id: &str) -> Result<Self, BridgeError> {
        if run_id.is_empty() || run_id.len() >= crate::msg::NAME_LEN || run_id.contains('/') {
            return Err(BridgeError::Ipc(format!(
                "run id \"{run_id}\" must be 1 to {} characters without '/'",
                crate::msg::NAME_LEN - 1
            )));
        }
        set_log_level(LogLevel::Error);
        let name = NodeName::new(&format!("spacehil-{role}-{run_id}"))
            .map_err(|e| ipc_err("node name", e))?;
        let node = NodeBuilder::new()
            .name(&name)
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<ipc::Service>()
            .map_err(|e| ipc_err("cannot create the iceoryx2 node", e))?;
        // Stale shared memory of processes that died (SIGKILL) is released here.
        let _ = node.try_cleanup_dead_nodes();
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
        let ps = self
            .node
            .service_builder(&sn)
            .publish_subscribe::<M>()
            .max_publishers(2)
            .max_subscribers(MAX_PORTS)
            .max_nodes(MAX_PORTS + 2)
            .subscriber_max_buffer_size(buffer)
            .history_size(history)
            .enable_safe_overflow(safe_overflow)
            .open_or_create()
            .map_err(|e| ipc_err(&format!("service {name}"), e))?;
        let en =
            ServiceName::new(&format!("{name}/wake")).map_err(|e| ipc_err("service name", e))?;
        let ev = self
            .node
            .service_builder(&en)
            .event()
            .max_notifiers(MAX_PORTS)
            .max_listeners(MAX_PORTS)
            .max_nodes(MAX_PORTS + 2)
            .open_or_create()
            .map_err(|e| ipc_err(&format!("service {name}/wake"), e))?;
        Ok((ps, ev))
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
            publisher: ps
                .publisher_builder()
                .create()
                .map_err(|e| ipc_err(&format!("publisher on {topic}"), e))?,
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
        let publisher = ps
            .publisher_builder()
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
            .map_err(|e| ipc_err(&format!("publisher on {topic}"), e))?;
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
        Ok(Rx {
            subscriber: ps
                .subscriber_builder()
                .create()
                .map_err(|e| ipc_err(&format!("subscriber on {topic}"), e))?,
            listener: ev
                .listener_builder()
                .create()
                .map_err(|e| ipc_err(&format!("listener on {topic}"), e))?,
        })
    }

    /// A receiver on `topic`.
    pub fn receiver<M: ZeroCopySend + Copy + std::fmt::Debug + 'static>(
        &self,
        topic: &str,
        buffer: usize,
        history: usize,
    ) -> Result<Rx<M>, BridgeError> {
        let (ps, ev) = self.services::<M>(topic, buffer, history)?;
        Ok(Rx {
            subscriber: ps
                .subscriber_builder()
                .create()
                .map_err(|e| ipc_err(&format!("subscriber on {topic}"), e))?,
            listener: ev
                .listener_builder()
                .create()
                .map_err(|e| ipc_err(&format!("listener on {topic}"), e))?,
        })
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
    subscriber: Subscriber<ipc::Service, M, ()>,
    listener: Listener<ipc::Service>,
}

impl<M: ZeroCopySend + Copy + std::fmt::Debug + 'static> Rx<M> {
    /// The next sample, if one is there.
    pub fn try_recv(&self) -> Result<Option<M>, BridgeError> {
        match self.subscriber.receive() {
            Ok(Some(s)) => Ok(Some(*s)),
            Ok(None) => Ok(None),
            Err(e) => Err(ipc_err("receive", e)),
        }
    }

    /// Connects to the senders that exist now. A lossless receiver must do this after the
    /// sender exists (after Hello) and before answering Ready.
    pub fn connect(&self) -> Result<(), BridgeError> {
        self.subscriber
            .update_connections()
            .map_err(|e| ipc_err("update connections", e))
    }

    /// Blocks up to `slice` for a wake-up.
    pub fn block(&self, slice: Duration) -> Result<(), BridgeError> {
        self.listener
            .timed_wait(|_| {}, slice)
            .map(|_| ())
            .map_err(|e| ipc_err("wait", e))
    }
}

/// Waits until `poll` yields a value: spins for `policy.spin`, then blocks on `rx`'s
/// listener in slices of at most 20 ms, checking `peer` between slices. Gives up at
/// `deadline` with `Ok(None)`, or with an error naming the peer if it died.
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
    loop {
        if let Some(v) = poll()? {
            return Ok(Some(v));
        }
        let now = Instant::now();
        if now >= deadline {
            return Ok(None);
        }
        if now - start < policy.spin {
            std::hint::spin_loop();
            continue;
        }
        if let Some(p) = peer {
            if !pid_alive(p.pid) {
                // One last look: it may have answered just before dying.
                if let Some(v) = poll()? {
                    return Ok(Some(v));
                }
                return Err(BridgeError::PeerDied(p.clone()));
            }
        }
        let slice = (deadline - now).min(Duration::from_millis(20));
        rx.block(slice)?;
    }
}
