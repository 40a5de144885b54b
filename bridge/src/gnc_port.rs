//! The flight software's side of a run over iceoryx2: the handshake, then each tick the
//! next Measurement (or End) and the Command, step by step or with a [`Controller`].

use std::time::{Duration, Instant};

use crate::auth::{seal, RunSecret};
use crate::error::{BridgeError, Peer};
use crate::ipc::{silent_peer, wait_until, Participant, Rx, Tx, WaitPolicy};
use crate::liveness::Progress;
use crate::session::{
    check_hello_auth, waiting_line, CMD_BUFFER, RECORDER_BUFFER, TICK_BUFFER, WAITING_SAID_AFTER,
    WAITING_SAID_EVERY,
};
use spacehil_interface::check::{check_header, check_layout};
use spacehil_interface::Refusal;
use spacehil_interface::{
    layout_hash, Command, Controller, End, Header, Hello, Kind, Measurement, Ready, Role,
    Telemetry, HELLO_RECORDER,
};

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
    /// Say on stderr, every few seconds, that the handshake still waits for the plant.
    announce_waiting: bool,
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
            announce_waiting: false,
        })
    }

    /// Makes the handshake say on stderr, every few seconds, that it waits for the plant.
    pub fn announce_waiting(mut self) -> Self {
        self.announce_waiting = true;
        self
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
        accept: &mut dyn FnMut(&Hello) -> Result<(), Refusal>,
    ) -> Result<Hello, BridgeError> {
        let run_id = self.part.run_id().to_string();
        let start = Instant::now();
        let deadline = start + startup;
        let mut said = start + WAITING_SAID_AFTER;
        let hello = loop {
            let until = if self.announce_waiting {
                said.min(deadline)
            } else {
                deadline
            };
            let got = wait_until(&self.hello, &self.policy, until, None, || {
                self.hello.try_recv()
            })?;
            if let Some(h) = got {
                break h;
            }
            if Instant::now() >= deadline {
                return Err(BridgeError::NoPeer {
                    role: "plant",
                    waited_ms: startup.as_millis() as u64,
                });
            }
            if self.announce_waiting && Instant::now() >= said {
                said += WAITING_SAID_EVERY;
                let left = deadline.saturating_duration_since(Instant::now());
                eprintln!("{}", waiting_line("gnc", "the plant", &run_id, left));
            }
        };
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
            return Err(BridgeError::Rejected(m));
        }
        check_hello_auth(self.secret.as_ref(), &hello)?;
        accept(&hello).map_err(|r| BridgeError::Mismatch(r.0))?;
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

    /// Connects now to the plant's publishers and subscribers (iceoryx2 would on the first
    /// receive or send): opening their shared memory is what takes a deep stack, so the SDK
    /// does it with the handshake, on its own thread.
    pub fn connect_now(&self) -> Result<(), BridgeError> {
        self.measurement.connect()?;
        self.end.connect()?;
        self.command.connect()?;
        self.telemetry.connect()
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
            check_header(&m.header, Kind::Measurement, run_id).map_err(BridgeError::Rejected)?;
            session.plant.last_tick = m.header.tick;
            session.last = m.header;
            session.ticks += 1;
        }
        Ok(got)
    }

    /// The next Measurement or End within the protocol's bound ([`Self::tick_bound`]); in
    /// lockstep it bears with a plant that is at work (slow on a busy machine, see
    /// [`Progress`]). The error names a plant that died, stopped or went silent.
    pub fn next_within_bound(&mut self, startup: Duration) -> Result<Next, BridgeError> {
        let bound = self.tick_bound(startup);
        let since = Instant::now();
        let mut deadline = since + bound;
        let mut progress: Option<Progress> = None;
        loop {
            if let Some(next) = self.next(deadline)? {
                return Ok(next);
            }
            let (realtime, pid) = self
                .session
                .as_ref()
                .map_or((false, 0), |s| (s.hello.realtime != 0, s.plant.pid));
            let p = progress.get_or_insert_with(|| Progress::new(pid));
            if realtime || !p.bear_with(since.elapsed(), bound) {
                return Err(self.silent_plant(since.elapsed()));
            }
            deadline = Instant::now() + bound;
        }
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
    /// `startup`), answers Ready, then one command per measurement but the final one.
    pub fn serve(
        &mut self,
        controller: &mut dyn Controller,
        startup: Duration,
    ) -> Result<GncOutcome, BridgeError> {
        let hello = self.handshake(startup, &mut |h| controller.on_hello(h))?;
        let mut cmd = Command::zero(0, hello.header.n as usize);
        let mut ticks = 0;
        loop {
            match self.next_within_bound(startup)? {
                Next::End(end) => return Ok(GncOutcome { ticks, end }),
                Next::Measurement(m) => {
                    cmd.header = self.command_header(&m.header);
                    controller.on_measurement(&m, &mut cmd);
                    if let Some(t) = controller.telemetry() {
                        self.telemetry_to_recorder(t)?;
                    }
                    // The final Measurement (tick == Hello.ticks) is the end state: the
                    // plant reads no command for it.
                    if m.header.tick < hello.ticks {
                        self.command.send(&cmd)?;
                        ticks += 1;
                    }
                    if let Some(t) = controller.telemetry() {
                        self.telemetry.send(t)?;
                    }
                }
            }
        }
    }
}
