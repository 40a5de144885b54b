//! The link between the two gateways: a Zenoh session (TCP, no scouting: the bench listens,
//! the flight host connects), one key per direction for frames and one for heartbeats,
//! under `spacehil/<run_id>/gateway/`. Frames are sent reliably, blocking under congestion
//! and without batching; heartbeats go every [`HEARTBEAT_EVERY`] and may be dropped. A
//! side that hears nothing from the other (frame or heartbeat) for the link timeout
//! calls the link lost. Zenoh allocates per message: the gateway is not on the plant's or
//! the flight software's allocation-free path.

use std::mem::ManuallyDrop;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{mpsc, Arc, Mutex};
use std::time::{Duration, Instant};

use spacehil_bridge::auth::RunSecret;
use zenoh::qos::CongestionControl;
use zenoh::sample::Sample;
use zenoh::Wait;

use crate::frame::{decode, encode, Dir, Frame, Refused, Sequence};

/// How often each side sends a heartbeat.
pub const HEARTBEAT_EVERY: Duration = Duration::from_millis(100);

/// The longest a receive blocks before it looks at the heartbeats again.
const SLICE: Duration = Duration::from_millis(20);

/// Which end of the link this process is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Side {
    /// Listens on the endpoint; sends towards the flight host.
    Bench,
    /// Connects to the endpoint; sends towards the bench.
    Flight,
}

impl Side {
    fn outgoing(self) -> Dir {
        match self {
            Side::Bench => Dir::ToFlight,
            Side::Flight => Dir::ToBench,
        }
    }

    fn incoming(self) -> Dir {
        match self {
            Side::Bench => Dir::ToBench,
            Side::Flight => Dir::ToFlight,
        }
    }

    /// The other end, for messages.
    pub fn other(self) -> &'static str {
        match self {
            Side::Bench => "the flight host",
            Side::Flight => "the bench",
        }
    }
}

/// What the receiving callbacks saw, shared with the receiving thread.
struct Heard {
    epoch: Instant,
    /// Nanoseconds since `epoch` of the last frame or heartbeat heard, plus one (0: never).
    last_ns: AtomicU64,
    /// Frames dropped because they were not sealed with this run's secret.
    refused: AtomicU64,
    /// Why the first of them was refused.
    why_refused: Mutex<Option<String>>,
}

impl Heard {
    fn hear(&self) {
        let ns = self.epoch.elapsed().as_nanos() as u64 + 1;
        self.last_ns.store(ns, Ordering::Release);
    }

    /// How long ago the other side was last heard, if ever.
    fn silent_for(&self) -> Option<Duration> {
        match self.last_ns.load(Ordering::Acquire) {
            0 => None,
            ns => Some(
                self.epoch
                    .elapsed()
                    .saturating_sub(Duration::from_nanos(ns - 1)),
            ),
        }
    }

    fn refuse(&self, why: String) {
        if self.refused.fetch_add(1, Ordering::AcqRel) == 0 {
            *self.why_refused.lock().unwrap_or_else(|e| e.into_inner()) = Some(why);
        }
    }
}

/// Opens the link for run `run_id` at `endpoint` (`tcp/ADDR:PORT`).
pub fn open(
    side: Side,
    endpoint: &str,
    run_id: &str,
    secret: Option<RunSecret>,
    timeout: Duration,
) -> Result<(LinkTx, LinkRx), String> {
    if !endpoint.starts_with("tcp/") || endpoint.rsplit_once(':').is_none() {
        return Err(format!(
            "endpoint {endpoint:?}: expected tcp/ADDRESS:PORT (e.g. tcp/192.168.1.10:7447)"
        ));
    }
    let mut config = zenoh::Config::default();
    let quoted = serde_json::to_string(endpoint).map_err(|e| e.to_string())?;
    let (listen, connect) = match side {
        Side::Bench => (format!("[{quoted}]"), "[]".to_string()),
        Side::Flight => ("[]".to_string(), format!("[{quoted}]")),
    };
    for (key, value) in [
        ("mode", "\"peer\"".to_string()),
        ("listen/endpoints", listen),
        ("connect/endpoints", connect),
        ("scouting/multicast/enabled", "false".to_string()),
        ("scouting/gossip/enabled", "false".to_string()),
        // One message per write, no batching or priority queues: the lowest latency.
        ("transport/unicast/lowlatency", "true".to_string()),
        ("transport/unicast/qos/enabled", "false".to_string()),
        // A flight host started before the bench finds it within 0.1-0.5 s, not 1-4 s.
        (
            "connect/retry",
            "{period_init_ms: 100, period_max_ms: 500, period_increase_factor: 2}".to_string(),
        ),
    ] {
        config
            .insert_json5(key, &value)
            .map_err(|e| format!("Zenoh configuration {key} = {value}: {e}"))?;
    }
    let session = zenoh::open(config)
        .wait()
        .map_err(|e| format!("cannot open the link at {endpoint}: {e}"))?;
    let base = format!("spacehil/{run_id}/gateway");
    let key =
        |d: Dir, hb: bool| format!("{base}/{}{}", d.key(), if hb { "/heartbeat" } else { "" });
    let heard = Arc::new(Heard {
        epoch: Instant::now(),
        last_ns: AtomicU64::new(0),
        refused: AtomicU64::new(0),
        why_refused: Mutex::new(None),
    });
    let (frames_tx, frames_rx) = mpsc::channel::<Result<Frame, String>>();
    let incoming = side.incoming();
    let data_sub = {
        let (heard, secret, seq) = (
            heard.clone(),
            secret.clone(),
            Mutex::new(Sequence::default()),
        );
        session
            .declare_subscriber(key(incoming, false))
            .callback(move |sample: Sample| {
                let bytes = sample.payload().to_bytes();
                match decode(&bytes, incoming, secret.as_ref()) {
                    Ok((n, frame)) => {
                        let ordered = seq.lock().unwrap_or_else(|e| e.into_inner()).accept(n);
                        heard.hear();
                        let _ = frames_tx.send(ordered.map(|_| frame));
                    }
                    Err(Refused::Unsealed(why)) => heard.refuse(why),
                    Err(Refused::Malformed(why)) => {
                        let _ = frames_tx.send(Err(format!("a malformed frame: {why}")));
                    }
                }
            })
            .wait()
            .map_err(|e| format!("cannot subscribe on the link: {e}"))?
    };
    let heartbeat_sub = {
        let (heard, secret, last) = (heard.clone(), secret.clone(), AtomicU64::new(0));
        session
            .declare_subscriber(key(incoming, true))
            .callback(move |sample: Sample| {
                let bytes = sample.payload().to_bytes();
                match decode(&bytes, incoming, secret.as_ref()) {
                    // Heartbeats may be dropped, never replayed: only a newer one counts.
                    Ok((n, Frame::Heartbeat)) if last.fetch_max(n, Ordering::AcqRel) < n => {
                        heard.hear()
                    }
                    Err(Refused::Unsealed(why)) => heard.refuse(why),
                    _ => {}
                }
            })
            .wait()
            .map_err(|e| format!("cannot subscribe on the link: {e}"))?
    };
    let publisher = session
        .declare_publisher(key(side.outgoing(), false))
        .congestion_control(CongestionControl::Block)
        .express(true)
        .wait()
        .map_err(|e| format!("cannot publish on the link: {e}"))?;
    let beating = Arc::new(AtomicBool::new(true));
    {
        let hb = session
            .declare_publisher(key(side.outgoing(), true))
            .congestion_control(CongestionControl::Drop)
            .express(true)
            .wait()
            .map_err(|e| format!("cannot publish on the link: {e}"))?;
        let (beating, secret, dir) = (beating.clone(), secret.clone(), side.outgoing());
        std::thread::Builder::new()
            .name("heartbeat".into())
            .spawn(move || {
                let mut n = 0;
                while beating.load(Ordering::Acquire) {
                    n += 1;
                    let _ = hb
                        .put(encode(&Frame::Heartbeat, dir, n, secret.as_ref()))
                        .wait();
                    std::thread::sleep(HEARTBEAT_EVERY);
                }
            })
            .map_err(|e| format!("cannot start the heartbeat: {e}"))?;
    }
    let tx = LinkTx {
        inner: Arc::new(Mutex::new(TxInner {
            publisher: ManuallyDrop::new(publisher),
            seq: 0,
        })),
        dir: side.outgoing(),
        secret,
    };
    let rx = LinkRx {
        side,
        endpoint: endpoint.to_string(),
        frames: frames_rx,
        heard,
        timeout,
        warned: 0,
        _zenoh: ManuallyDrop::new((session, data_sub, heartbeat_sub)),
        beating,
    };
    Ok((tx, rx))
}

/// Zenoh's objects are never dropped: their close waits on the other side, which on a
/// dead link takes seconds; the gateway's process ends with its run instead.
struct TxInner {
    publisher: ManuallyDrop<zenoh::pubsub::Publisher<'static>>,
    seq: u64,
}

/// Sends frames to the other side, in order; shared by the gateway's threads.
#[derive(Clone)]
pub struct LinkTx {
    inner: Arc<Mutex<TxInner>>,
    dir: Dir,
    secret: Option<RunSecret>,
}

impl LinkTx {
    pub fn send(&self, frame: &Frame) -> Result<(), String> {
        let mut inner = self.inner.lock().unwrap_or_else(|e| e.into_inner());
        inner.seq += 1;
        let bytes = encode(frame, self.dir, inner.seq, self.secret.as_ref());
        inner
            .publisher
            .put(bytes)
            .wait()
            .map_err(|e| format!("cannot send {} on the link: {e}", frame.name()))
    }
}

/// Receives the other side's frames; owns the session and the heartbeat.
pub struct LinkRx {
    side: Side,
    endpoint: String,
    frames: mpsc::Receiver<Result<Frame, String>>,
    heard: Arc<Heard>,
    timeout: Duration,
    /// Refused frames already reported.
    warned: u64,
    /// Never dropped (see [`TxInner`]).
    _zenoh: ManuallyDrop<(
        zenoh::Session,
        zenoh::pubsub::Subscriber<()>,
        zenoh::pubsub::Subscriber<()>,
    )>,
    beating: Arc<AtomicBool>,
}

impl LinkRx {
    /// The next frame, waiting until `deadline`: `Ok(None)` if none came. An error once
    /// the other side, heard before, has been silent longer than the link timeout, or for a
    /// frame out of order or malformed.
    pub fn recv(&mut self, deadline: Instant) -> Result<Option<Frame>, String> {
        loop {
            self.report_refused();
            if let Some(silent) = self.heard.silent_for() {
                if silent > self.timeout {
                    return Err(self.lost(silent));
                }
            }
            let now = Instant::now();
            if now >= deadline {
                return Ok(None);
            }
            match self.frames.recv_timeout((deadline - now).min(SLICE)) {
                Ok(frame) => return frame.map(Some),
                Err(mpsc::RecvTimeoutError::Timeout) => {}
                Err(mpsc::RecvTimeoutError::Disconnected) => {
                    return Err(format!("the link at {} closed", self.endpoint))
                }
            }
        }
    }

    /// Whether the other side has been heard at all.
    pub fn heard(&self) -> bool {
        self.heard.silent_for().is_some()
    }

    fn lost(&self, silent: Duration) -> String {
        format!(
            "link to {} lost: nothing heard for {} ms on {} (heartbeats every {} ms; \
             link timeout {} ms)",
            self.side.other(),
            silent.as_millis(),
            self.endpoint,
            HEARTBEAT_EVERY.as_millis(),
            self.timeout.as_millis()
        )
    }

    /// Says once on stderr, then every 100 more, that frames were dropped unsealed.
    fn report_refused(&mut self) {
        let n = self.heard.refused.load(Ordering::Acquire);
        if n > self.warned && (self.warned == 0 || n >= self.warned + 100) {
            self.warned = n;
            let why = self
                .heard
                .why_refused
                .lock()
                .unwrap_or_else(|e| e.into_inner())
                .clone()
                .unwrap_or_default();
            eprintln!(
                "spacehil-gateway: warning: ignored {n} frame(s) on {}: {why}",
                self.endpoint
            );
        }
    }

    /// Why frames were refused, if any were (for a timeout's message).
    pub fn refused(&self) -> Option<String> {
        let why = self.heard.why_refused.lock().ok()?.clone()?;
        Some(format!(
            "{} frame(s) from {} were ignored: {why}",
            self.heard.refused.load(Ordering::Acquire),
            self.side.other()
        ))
    }
}

impl Drop for LinkRx {
    fn drop(&mut self) {
        self.beating.store(false, Ordering::Release);
    }
}
