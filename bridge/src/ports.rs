//! The two sides of the lockstep protocol behind one interface, over iceoryx2
//! ([`IpcPlantPort`], [`IpcGncPort`]) or in memory ([`InProcessPort`]).

use std::time::{Duration, Instant};

use crate::auth::{seal, verify, RunSecret};
use crate::error::{BridgeError, Peer};
use crate::ipc::{silent_peer, wait_until, Participant, Rx, Tx, WaitPolicy};
use spacehil_interface::check::{check_header, check_layout};
use spacehil_interface::{
    layout_hash, name_str, Command, Controller, End, Event, Header, Hello, Kind, Measurement,
    Ready, Role, Telemetry, Truth, HELLO_AUTHENTICATED, HELLO_RECORDER,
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
    /// The next command received, waiting until `deadline`; `Ok(None)` if none came.
    fn command(&mut self, deadline: Instant) -> Result<Option<Command>, BridgeError>;
    fn end(&mut self, end: &End) -> Result<(), BridgeError>;
    /// The flight software peer, once known.
    fn gnc(&self) -> Option<Peer>;
}

/// Longest the plant waits after End for its peers to exit.
const END_LINGER: Duration = Duration::from_millis(300);

/// Buffer sizes: commands and measurements are one per tick; Hello is kept for late joiners.
const CMD_BUFFER: usize = 16;
const TICK_BUFFER: usize = 16;

/// Lossless copies of every tick's messages for the recorder, under `rec/<topic>`. None
/// wakes the recorder: it polls in batches (no wake-up syscall per tick on the plant's
/// path); the flight software sends `rec/telemetry` itself, before each command.
pub struct RecorderPorts {
    pub measurement: Tx<Measurement>,
    pub truth: Tx<Truth>,
    pub command: Tx<Command>,
    pub event: Tx<Event>,
    pub end: Tx<End>,
}

/// Subscriber buffer of the recorder's topics.
pub const RECORDER_BUFFER: usize = 64;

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
        })
    }

    fn connect(&self) -> Result<(), BridgeError> {
        self.measurement.connect()?;
        self.truth.connect()?;
        self.command.connect()?;
        self.event.connect()?;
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
        })
    }

    /// Checks that `origin`, the publisher of a command, belongs to the flight software
    /// that joined (learnt from the first command: the topic admits one publisher).
    fn check_command_origin(&mut self, origin: u128) -> Result<(), BridgeError> {
        if self.command_origin == Some(origin) {
            return Ok(());
        }
        let gnc_pid = self.gnc.as_ref().map(|p| p.pid).unwrap_or(0);
        let sender = self
            .command
            .publishers()
            .into_iter()
            .find(|(id, _)| *id == origin)
            .map(|(_, pid)| pid);
        match (self.command_origin, sender) {
            (None, Some(pid)) if pid == gnc_pid => {
                self.command_origin = Some(origin);
                Ok(())
            }
            (_, pid) => Err(BridgeError::Intruder(format!(
                "a command from {}, not from the flight software that joined (pid {gnc_pid})",
                pid.map(|p| format!("process {p}"))
                    .unwrap_or_else(|| "a publisher that is gone".into())
            ))),
        }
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
        while gnc.is_none() || !recorder {
            if last_hello.elapsed() > Duration::from_millis(100) {
                self.hello.send(hello)?;
                last_hello = Instant::now();
            }
            let deadline = (Instant::now() + Duration::from_millis(100)).min(start + timeout);
            let got = wait_until(&self.ready, &self.policy, deadline, None, || {
                self.ready.try_recv()
            })?;
            if let Some(r) = got {
                check_header(&r.header, Kind::Ready, &run_id).map_err(BridgeError::Mismatch)?;
                check_layout(r.layout_hash).map_err(BridgeError::Mismatch)?;
                if !verify(self.secret.as_ref(), &r) {
                    let role = Role::from_u32(r.role).map(|r| r.as_str()).unwrap_or("?");
                    return Err(BridgeError::Intruder(format!(
                        "process {} answered as {role} without this run's secret \
                         ({}; the launcher hands it to the processes it starts)",
                        r.pid,
                        crate::auth::SECRET_ENV
                    )));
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

    fn command(&mut self, deadline: Instant) -> Result<Option<Command>, BridgeError> {
        let peer = self.gnc.clone();
        let got = wait_until(&self.command, &self.policy, deadline, peer.as_ref(), || {
            self.command.try_recv_from()
        })?;
        let got = match got {
            Some((c, origin)) => {
                self.check_command_origin(origin)?;
                Some(c)
            }
            None => None,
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
            .map_err(BridgeError::Mismatch)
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

/// The flight software's ports on iceoryx2, used step by step ([`IpcGncPort::handshake`],
/// then [`IpcGncPort::next`] and [`IpcGncPort::send_command`] each tick) or all at once
/// with a [`Controller`] ([`IpcGncPort::serve`]).
pub struct IpcGncPort {
    part: Participant,
    policy: WaitPolicy,
    hello: Rx<Hello>,
    ready: Tx<Ready>,
    measurement: Rx<Measurement>,
    end: Rx<End>,
    command: Tx<Command>,
    telemetry: Tx<Telemetry>,
    secret: Option<RunSecret>,
    session: Option<Session>,
}

/// A run after the handshake.
struct Session {
    hello: Hello,
    plant: Peer,
    /// Measurements received.
    ticks: u64,
    /// The header of the last measurement (a command answers it).
    last: Header,
    /// With a recorder: telemetry to it, losslessly, before each command.
    rec_telemetry: Option<Tx<Telemetry>>,
    rec_connected: bool,
}

/// How a flight-software run ended.
#[derive(Clone, Debug, PartialEq)]
pub struct GncOutcome {
    pub ticks: u64,
    pub end: End,
}

/// What the plant sent next.
// On the stack: boxing the larger variant would allocate every cycle.
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Copy, Debug)]
pub enum Next {
    Measurement(Measurement),
    End(End),
}

impl IpcGncPort {
    /// The flight software's ports; with a `secret`, it answers only a plant holding it.
    pub fn new(
        run_id: &str,
        policy: WaitPolicy,
        secret: Option<RunSecret>,
    ) -> Result<Self, BridgeError> {
        let part = Participant::new("gnc", run_id)?;
        Ok(Self {
            hello: part.receiver("hello", 1, 1)?,
            ready: part.sender("ready", CMD_BUFFER, 0)?,
            measurement: part.receiver("measurement", TICK_BUFFER, 0)?,
            end: part.receiver("end", 1, 1)?,
            command: part.sender("command", CMD_BUFFER, 0)?,
            telemetry: part.sender("telemetry", TICK_BUFFER, 0)?.quiet(),
            part,
            policy,
            secret,
            session: None,
        })
    }

    pub fn run_id(&self) -> &str {
        self.part.run_id()
    }

    /// The plant's Hello, once the handshake is done.
    pub fn hello(&self) -> Option<&Hello> {
        self.session.as_ref().map(|s| &s.hello)
    }

    /// Waits for the plant's Hello (up to `startup`), checks it (version, layout, run id,
    /// the run's secret), lets `accept` refuse it, and answers Ready. Every port exists
    /// before Ready is sent, so nothing of tick 0 is missed.
    pub fn handshake(
        &mut self,
        startup: Duration,
        accept: &mut dyn FnMut(&Hello) -> Result<(), String>,
    ) -> Result<Hello, BridgeError> {
        let run_id = self.part.run_id().to_string();
        let deadline = Instant::now() + startup;
        let hello = wait_until(&self.hello, &self.policy, deadline, None, || {
            self.hello.try_recv()
        })?
        .ok_or(BridgeError::NoPeer {
            role: "plant",
            waited_ms: startup.as_millis() as u64,
        })?;
        let mut ready = Ready {
            header: Header::new(Kind::Ready, &run_id, hello.header.n as usize, 0, 0),
            layout_hash: layout_hash(),
            role: Role::Gnc as u32,
            pid: std::process::id(),
            auth: 0,
        };
        seal(self.secret.as_ref(), &mut ready);
        let mismatch = check_header(&hello.header, Kind::Hello, &run_id)
            .and_then(|_| check_layout(hello.layout_hash));
        if let Err(m) = mismatch {
            // Answer anyway so that the plant names the mismatch too.
            self.ready.send(&ready)?;
            return Err(BridgeError::Mismatch(m));
        }
        check_hello_auth(self.secret.as_ref(), &hello)?;
        accept(&hello).map_err(BridgeError::Mismatch)?;
        // With a recorder, telemetry also goes to it losslessly, before each command (so
        // that it is queued before the plant forwards that command).
        let rec_telemetry = if hello.flags & HELLO_RECORDER != 0 {
            Some(
                self.part
                    .lossless_sender::<Telemetry>(
                        "rec/telemetry",
                        RECORDER_BUFFER,
                        self.policy.stall_timeout,
                    )?
                    .quiet(),
            )
        } else {
            None
        };
        self.ready.send(&ready)?;
        self.session = Some(Session {
            hello,
            plant: Peer {
                role: "plant",
                pid: hello.pid,
                last_tick: 0,
            },
            ticks: 0,
            last: hello.header,
            rec_telemetry,
            rec_connected: false,
        });
        Ok(hello)
    }

    /// The longest wait for the next message before the plant counts as silent: the
    /// startup bound before the first measurement (the plant may still wait for the
    /// recorder), then the stall bound plus a control period (realtime runs pace ticks).
    pub fn tick_bound(&self, startup: Duration) -> Duration {
        match &self.session {
            Some(s) if s.ticks > 0 => {
                self.policy.stall_timeout + Duration::from_nanos(s.hello.control_period_ns)
            }
            _ => startup,
        }
    }

    /// The next Measurement or End, waiting until `deadline`; `Ok(None)` if neither came
    /// and the plant is alive. A dead plant, or a measurement of another run or version,
    /// is an error.
    pub fn next(&mut self, deadline: Instant) -> Result<Option<Next>, BridgeError> {
        let run_id = self.part.run_id();
        let Some(session) = self.session.as_mut() else {
            return Err(BridgeError::Mismatch(
                "next() before the handshake: call handshake() first".into(),
            ));
        };
        let (measurement, end) = (&self.measurement, &self.end);
        let got = wait_until(
            measurement,
            &self.policy,
            deadline,
            Some(&session.plant),
            || {
                if let Some(e) = end.try_recv()? {
                    return Ok(Some(Next::End(e)));
                }
                Ok(measurement.try_recv()?.map(Next::Measurement))
            },
        )?;
        if let Some(Next::Measurement(m)) = &got {
            check_header(&m.header, Kind::Measurement, run_id).map_err(BridgeError::Mismatch)?;
            session.plant.last_tick = m.header.tick;
            session.last = m.header;
            session.ticks += 1;
        }
        Ok(got)
    }

    /// The error for a plant silent for `waited`.
    pub fn silent_plant(&self, waited: Duration) -> BridgeError {
        let plant = self.session.as_ref().map_or(
            Peer {
                role: "plant",
                pid: 0,
                last_tick: 0,
            },
            |s| s.plant.clone(),
        );
        silent_peer(&plant, waited)
    }

    /// Sends the command for the last measurement; its header (kind, run id, joint count,
    /// tick, time) is stamped here.
    pub fn send_command(&mut self, cmd: &Command) -> Result<(), BridgeError> {
        let Some(s) = &self.session else {
            return Err(BridgeError::Mismatch(
                "send_command() before the handshake".into(),
            ));
        };
        let mut c = *cmd;
        c.header = self.command_header(&s.last);
        self.command.send(&c)
    }

    fn command_header(&self, m: &Header) -> Header {
        Header::new(
            Kind::Command,
            self.part.run_id(),
            m.n as usize,
            m.tick,
            m.t_ns,
        )
    }

    /// Sends telemetry of the last measurement's tick: to the recorder (losslessly, when
    /// the run has one) and to the telemetry topic. Send it before that tick's command.
    pub fn send_telemetry(&mut self, t: &Telemetry) -> Result<(), BridgeError> {
        self.telemetry_to_recorder(t)?;
        self.telemetry.send(t)
    }

    fn telemetry_to_recorder(&mut self, t: &Telemetry) -> Result<(), BridgeError> {
        if let Some(s) = self.session.as_mut() {
            if let Some(tx) = &s.rec_telemetry {
                // The recorder is ready by the first measurement.
                if !s.rec_connected {
                    tx.connect()?;
                    s.rec_connected = true;
                }
                tx.send(t)?;
            }
        }
        Ok(())
    }

    /// Runs `controller` until the plant ends the run: waits for Hello (up to
    /// `startup`), answers Ready, then one command per measurement.
    pub fn serve(
        &mut self,
        controller: &mut dyn Controller,
        startup: Duration,
    ) -> Result<GncOutcome, BridgeError> {
        let hello = self.handshake(startup, &mut |h| controller.on_hello(h))?;
        let mut cmd = Command::zero(0, hello.header.n as usize);
        let mut ticks = 0;
        loop {
            let wait = self.tick_bound(startup);
            match self.next(Instant::now() + wait)? {
                None => return Err(self.silent_plant(wait)),
                Some(Next::End(end)) => return Ok(GncOutcome { ticks, end }),
                Some(Next::Measurement(m)) => {
                    cmd.header = self.command_header(&m.header);
                    controller.on_measurement(&m, &mut cmd);
                    if let Some(t) = controller.telemetry() {
                        self.telemetry_to_recorder(t)?;
                    }
                    self.command.send(&cmd)?;
                    if let Some(t) = controller.telemetry() {
                        self.telemetry.send(t)?;
                    }
                    ticks += 1;
                }
            }
        }
    }
}

/// Whether a Hello comes from a plant of this run: sealed with the secret this side holds,
/// or, without a secret, from an unauthenticated run.
pub fn check_hello_auth(secret: Option<&RunSecret>, hello: &Hello) -> Result<(), BridgeError> {
    match secret {
        None if hello.flags & HELLO_AUTHENTICATED != 0 => Err(BridgeError::Mismatch(format!(
            "the plant (pid {}) runs an authenticated run: this side needs the run's secret in \
             {} (the launcher sets it for --gnc-cmd; for a plant started by hand, export the \
             same value to both)",
            hello.pid,
            crate::auth::SECRET_ENV
        ))),
        Some(_) if !verify(secret, hello) => Err(BridgeError::Intruder(format!(
            "a Hello claiming to be the plant (pid {}) without this run's secret",
            hello.pid
        ))),
        _ => Ok(()),
    }
}

/// The text of an End message.
pub fn end_text(e: &End) -> String {
    name_str(&e.text)
}
