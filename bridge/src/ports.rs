//! The two sides of the lockstep protocol behind one interface, over iceoryx2
//! ([`IpcPlantPort`], [`IpcGncPort`] in `gnc_port.rs`) or in memory ([`InProcessPort`]).

pub use crate::gnc_port::{GncOutcome, IpcGncPort, Next};
pub use crate::session::{
    check_hello_auth, waiting_line, CMD_BUFFER, RECORDER_BUFFER, TICK_BUFFER, WAITING_SAID_AFTER,
    WAITING_SAID_EVERY,
};

use std::time::{Duration, Instant};

use crate::auth::{seal, verify, RunSecret};
use crate::error::{BridgeError, Intruder, Intrusion, Peer};
use crate::ipc::{wait_until, Participant, Rx, Tx, WaitPolicy};
use crate::timing::TickTiming;
use spacehil_interface::check::{check_header, check_layout};
use spacehil_interface::{
    name_str, Command, Controller, End, Event, Header, Hello, Kind, Measurement, Ready, Role,
    Truth, HELLO_AUTHENTICATED,
};

/// The plant's side of a run.
pub trait PlantPort {
    /// Publishes `hello` until every required participant answered Ready (or `timeout`).
    fn handshake(
        &mut self,
        hello: &Hello,
        require_recorder: bool,
        timeout: Duration,
    ) -> Result<(), BridgeError>;
    fn publish(&mut self, m: &Measurement, t: &Truth, events: &[Event]) -> Result<(), BridgeError>;
    fn publish_events(&mut self, events: &[Event]) -> Result<(), BridgeError>;
    /// Tick `t.tick`'s timing, for a recorder that logs it (see [`IpcPlantPort::log_timing`]).
    fn publish_timing(&mut self, _t: &TickTiming) -> Result<(), BridgeError> {
        Ok(())
    }
    /// The next command received, waiting until `deadline`; `Ok(None)` if none came.
    fn command(&mut self, deadline: Instant) -> Result<Option<Command>, BridgeError>;
    fn end(&mut self, end: &End) -> Result<(), BridgeError>;
    /// The flight software peer, once known.
    fn gnc(&self) -> Option<Peer>;
    /// The processes that tried to take part without the right to (ignored), in order.
    fn intruders(&self) -> &[Intruder] {
        &[]
    }
}

/// The most intruders a run names (the rest are ignored as well, unnamed).
pub const MAX_INTRUDERS: usize = 16;

/// Longest the plant waits after End for its peers to exit.
const END_LINGER: Duration = Duration::from_millis(300);

/// Lossless copies of every tick's messages for the recorder, under `rec/<topic>`. None
/// wakes the recorder: it polls in batches (no wake-up syscall per tick on the plant's
/// path); the flight software sends `rec/telemetry` itself, before each command.
pub struct RecorderPorts {
    pub measurement: Tx<Measurement>,
    pub truth: Tx<Truth>,
    pub command: Tx<Command>,
    pub event: Tx<Event>,
    pub end: Tx<End>,
    /// Only when the log keeps the run's timing.
    pub timing: Option<Tx<TickTiming>>,
}

impl RecorderPorts {
    fn new(part: &Participant, timeout: Duration) -> Result<Self, BridgeError> {
        Ok(Self {
            measurement: part
                .lossless_sender("rec/measurement", RECORDER_BUFFER, timeout)?
                .quiet(),
            truth: part
                .lossless_sender("rec/truth", RECORDER_BUFFER, timeout)?
                .quiet(),
            command: part
                .lossless_sender("rec/command", RECORDER_BUFFER, timeout)?
                .quiet(),
            event: part
                .lossless_sender("rec/event", RECORDER_BUFFER, timeout)?
                .quiet(),
            end: part
                .lossless_sender("rec/end", RECORDER_BUFFER, timeout)?
                .quiet(),
            timing: None,
        })
    }

    fn connect(&self) -> Result<(), BridgeError> {
        self.measurement.connect()?;
        self.truth.connect()?;
        self.command.connect()?;
        self.event.connect()?;
        if let Some(t) = &self.timing {
            t.connect()?;
        }
        self.end.connect()
    }
}

/// The plant's ports on iceoryx2.
pub struct IpcPlantPort {
    part: Participant,
    policy: WaitPolicy,
    hello: Tx<Hello>,
    ready: Rx<Ready>,
    measurement: Tx<Measurement>,
    truth: Tx<Truth>,
    event: Tx<Event>,
    end: Tx<End>,
    command: Rx<Command>,
    gnc: Option<Peer>,
    recorder: Option<RecorderPorts>,
    recorder_peer: Option<Peer>,
    recorder_checked: Instant,
    secret: Option<RunSecret>,
    /// The publisher the joined flight software sends its commands from.
    command_origin: Option<u128>,
    /// Say on stderr, every few seconds, who the handshake still waits for.
    announce_waiting: bool,
    /// Allocated once (up to [`MAX_INTRUDERS`]): naming one costs no allocation mid-run.
    intruders: Vec<Intruder>,
}

impl IpcPlantPort {
    /// The plant's ports; with `recorder_timeout`, also lossless ports for a recorder
    /// (which then must join the handshake) with that backpressure time limit. With a
    /// `secret`, only participants holding it may join (see [`crate::auth`]).
    pub fn new(
        run_id: &str,
        policy: WaitPolicy,
        recorder_timeout: Option<Duration>,
        secret: Option<RunSecret>,
    ) -> Result<Self, BridgeError> {
        let part = Participant::new("plant", run_id)?;
        let recorder = match recorder_timeout {
            Some(t) => Some(RecorderPorts::new(&part, t)?),
            None => None,
        };
        Ok(Self {
            recorder,
            recorder_peer: None,
            recorder_checked: Instant::now(),
            hello: part.sender("hello", 1, 1)?,
            ready: part.receiver("ready", CMD_BUFFER, 0)?,
            measurement: part.sender("measurement", TICK_BUFFER, 0)?,
            // Nobody blocks on truth: observers poll, the recorder reads rec/truth.
            truth: part.sender("truth", TICK_BUFFER, 0)?.quiet(),
            event: part.sender("event", 64, 0)?,
            end: part.sender("end", 1, 1)?,
            command: part.receiver("command", CMD_BUFFER, 0)?,
            part,
            policy,
            gnc: None,
            secret,
            command_origin: None,
            announce_waiting: false,
            intruders: Vec::with_capacity(MAX_INTRUDERS),
        })
    }

    /// Makes the handshake say on stderr, every few seconds, who it still waits for.
    pub fn announce_waiting(mut self) -> Self {
        self.announce_waiting = true;
        self
    }

    /// Sends the recorder each tick's timing (`rec/timing`, see [`PlantPort::publish_timing`]),
    /// which it then logs; without a recorder, nothing.
    pub fn log_timing(mut self, timeout: Duration) -> Result<Self, BridgeError> {
        if let Some(rec) = self.recorder.as_mut() {
            rec.timing = Some(
                self.part
                    .lossless_sender("rec/timing", RECORDER_BUFFER, timeout)?
                    .quiet(),
            );
        }
        Ok(self)
    }

    /// Whether `origin`, the publisher of a command, belongs to the flight software that
    /// joined (learnt from the first command: the topic admits one publisher); a command
    /// from anyone else is named as an intruder's.
    fn command_from_gnc(&mut self, origin: u128) -> bool {
        if self.command_origin == Some(origin) {
            return true;
        }
        let gnc_pid = self.gnc.as_ref().map(|p| p.pid).unwrap_or(0);
        let sender = self.command.publisher_pid(origin);
        if self.command_origin.is_none() && sender == Some(gnc_pid) {
            self.command_origin = Some(origin);
            return true;
        }
        self.note_intruder(Intruder {
            pid: sender.unwrap_or(0),
            what: Intrusion::ForeignCommand,
        });
        false
    }

    /// Names an intruder once (without allocating: the list has its room).
    fn note_intruder(&mut self, i: Intruder) {
        if !self.intruders.contains(&i) && self.intruders.len() < MAX_INTRUDERS {
            self.intruders.push(i);
        }
    }
}

impl IpcPlantPort {
    /// Checks a Ready sealed with this run's secret: this run, this interface and layout.
    fn check_ready(&self, r: &Ready, run_id: &str) -> Result<(), BridgeError> {
        check_header(&r.header, Kind::Ready, run_id).map_err(BridgeError::Rejected)?;
        check_layout(r.layout_hash).map_err(BridgeError::Rejected)
    }
}

impl PlantPort for IpcPlantPort {
    fn handshake(
        &mut self,
        hello: &Hello,
        require_recorder: bool,
        timeout: Duration,
    ) -> Result<(), BridgeError> {
        let start = Instant::now();
        let run_id = self.part.run_id().to_string();
        let mut hello = *hello;
        if self.secret.is_some() {
            hello.flags |= HELLO_AUTHENTICATED;
        }
        seal(self.secret.as_ref(), &mut hello);
        let hello = &hello;
        let mut gnc: Option<Peer> = None;
        let mut recorder = !require_recorder;
        let mut last_hello = Instant::now() - Duration::from_secs(1);
        let mut next_said = start + WAITING_SAID_AFTER;
        while gnc.is_none() || !recorder {
            if self.announce_waiting && Instant::now() >= next_said {
                next_said += WAITING_SAID_EVERY;
                let whom = if gnc.is_none() {
                    "the flight software (gnc)"
                } else {
                    "the recorder"
                };
                let left = (start + timeout).saturating_duration_since(Instant::now());
                eprintln!("{}", waiting_line("plant", whom, &run_id, left));
            }
            if last_hello.elapsed() > Duration::from_millis(100) {
                self.hello.send(hello)?;
                last_hello = Instant::now();
            }
            let deadline = (Instant::now() + Duration::from_millis(100)).min(start + timeout);
            let got = wait_until(&self.ready, &self.policy, deadline, None, || {
                self.ready.try_recv_from()
            })?;
            // A Ready without this run's secret is a local process's that was not invited:
            // named, and the handshake goes on for the flight software that holds it.
            let got = match got {
                Some((r, origin)) if !verify(self.secret.as_ref(), &r) => {
                    let role = Role::from_u32(r.role).map(|r| r.as_str()).unwrap_or("?");
                    let pid = self.ready.publisher_pid(origin).unwrap_or(r.pid);
                    self.note_intruder(Intruder {
                        pid,
                        what: Intrusion::UnsealedReady(role),
                    });
                    if self.announce_waiting {
                        eprintln!(
                            "plant: intruder: process {pid} answered as {role} without this \
                             run's secret ({}): ignored",
                            crate::auth::SECRET_ENV
                        );
                    }
                    None
                }
                got => got.map(|(r, _)| r),
            };
            if let Some(r) = got {
                if let Err(e) = self.check_ready(&r, &run_id) {
                    // Refused: the End that follows lingers until this process has read it.
                    self.gnc = Some(Peer {
                        role: "gnc",
                        pid: r.pid,
                        last_tick: 0,
                    });
                    return Err(e);
                }
                match Role::from_u32(r.role) {
                    Some(Role::Gnc) => {
                        gnc = Some(Peer {
                            role: "gnc",
                            pid: r.pid,
                            last_tick: 0,
                        })
                    }
                    Some(Role::Recorder) => {
                        recorder = true;
                        self.recorder_peer = Some(Peer {
                            role: "recorder",
                            pid: r.pid,
                            last_tick: 0,
                        });
                    }
                    _ => {}
                }
            }
            if start.elapsed() >= timeout {
                let role = if gnc.is_none() { "gnc" } else { "recorder" };
                return Err(BridgeError::NoPeer {
                    role,
                    waited_ms: timeout.as_millis() as u64,
                });
            }
        }
        self.gnc = gnc;
        if require_recorder && self.recorder.is_none() {
            return Err(BridgeError::Ipc(
                "a recorder is required but the plant has no recorder ports".into(),
            ));
        }
        if let Some(rec) = &self.recorder {
            rec.connect()?;
        }
        Ok(())
    }

    fn publish(&mut self, m: &Measurement, t: &Truth, events: &[Event]) -> Result<(), BridgeError> {
        self.publish_events(events)?;
        if let Some(rec) = &self.recorder {
            if self.recorder_checked.elapsed() > Duration::from_millis(10) {
                self.recorder_checked = Instant::now();
                if let Some(p) = &mut self.recorder_peer {
                    p.last_tick = t.header.tick;
                    if !crate::ipc::pid_alive(p.pid) {
                        return Err(BridgeError::PeerDied(p.clone()));
                    }
                }
            }
            // Truth last: once the recorder has Truth k, everything before it is queued.
            rec.measurement.send(m)?;
            rec.truth.send(t)?;
        }
        self.truth.send(t)?;
        self.measurement.send(m)
    }

    fn publish_events(&mut self, events: &[Event]) -> Result<(), BridgeError> {
        for e in events {
            self.event.send(e)?;
            if let Some(rec) = &self.recorder {
                rec.event.send(e)?;
            }
        }
        Ok(())
    }

    fn publish_timing(&mut self, t: &TickTiming) -> Result<(), BridgeError> {
        match self.recorder.as_ref().and_then(|r| r.timing.as_ref()) {
            Some(tx) => tx.send(t),
            None => Ok(()),
        }
    }

    fn command(&mut self, deadline: Instant) -> Result<Option<Command>, BridgeError> {
        let peer = self.gnc.clone();
        let got = loop {
            let got = wait_until(&self.command, &self.policy, deadline, peer.as_ref(), || {
                self.command.try_recv_from()
            })?;
            match got {
                Some((c, origin)) if self.command_from_gnc(origin) => break Some(c),
                Some(_) => {}
                None => break None,
            }
        };
        if let (Some(c), Some(p)) = (&got, self.gnc.as_mut()) {
            p.last_tick = c.header.tick;
        }
        if let (Some(c), Some(rec)) = (&got, &self.recorder) {
            rec.command.send(c)?;
        }
        Ok(got)
    }

    fn end(&mut self, end: &End) -> Result<(), BridgeError> {
        if let Some(rec) = &self.recorder {
            // The recorder closes its log on End; a dead one must not keep the End from the rest.
            let _ = rec.end.send(end);
        }
        self.end.send(end)?;
        // Samples live in the sender's shared memory: linger (bounded) until the peers,
        // having read End, are gone, so that none misses it.
        let deadline = Instant::now() + END_LINGER;
        let peers = [self.gnc.as_ref(), self.recorder_peer.as_ref()];
        while Instant::now() < deadline
            && peers
                .iter()
                .flatten()
                .any(|p| crate::ipc::pid_alive(p.pid) && p.pid != std::process::id())
        {
            std::thread::sleep(Duration::from_millis(1));
        }
        Ok(())
    }

    fn gnc(&self) -> Option<Peer> {
        self.gnc.clone()
    }

    fn intruders(&self) -> &[Intruder] {
        &self.intruders
    }
}

/// Plant and flight software in one process: messages pass by function call.
pub struct InProcessPort<C: Controller> {
    pub controller: C,
    last: Option<Measurement>,
    cmd: Command,
    run_id: String,
}

impl<C: Controller> InProcessPort<C> {
    pub fn new(controller: C, run_id: &str) -> Self {
        Self {
            controller,
            last: None,
            cmd: Command::zero(0, 0),
            run_id: run_id.to_string(),
        }
    }
}

impl<C: Controller> PlantPort for InProcessPort<C> {
    fn handshake(
        &mut self,
        hello: &Hello,
        _require_recorder: bool,
        _timeout: Duration,
    ) -> Result<(), BridgeError> {
        self.controller
            .on_hello(hello)
            .map_err(|r| BridgeError::Mismatch(r.0))
    }

    fn publish(
        &mut self,
        m: &Measurement,
        _t: &Truth,
        _events: &[Event],
    ) -> Result<(), BridgeError> {
        self.last = Some(*m);
        Ok(())
    }

    fn publish_events(&mut self, _events: &[Event]) -> Result<(), BridgeError> {
        Ok(())
    }

    fn command(&mut self, _deadline: Instant) -> Result<Option<Command>, BridgeError> {
        let Some(m) = self.last.take() else {
            return Ok(None);
        };
        self.cmd.header = Header::new(
            Kind::Command,
            &self.run_id,
            m.header.n as usize,
            m.header.tick,
            m.header.t_ns,
        );
        self.controller.on_measurement(&m, &mut self.cmd);
        Ok(Some(self.cmd))
    }

    fn end(&mut self, _end: &End) -> Result<(), BridgeError> {
        Ok(())
    }

    fn gnc(&self) -> Option<Peer> {
        Some(Peer {
            role: "gnc (in-process)",
            pid: std::process::id(),
            last_tick: 0,
        })
    }
}

/// The text of an End message.
pub fn end_text(e: &End) -> String {
    name_str(&e.text)
}
