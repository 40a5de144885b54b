//! The plant behind the bridge: handshake, then per control tick k publish Measurement k and
//! Truth k, take Command k (tick-matched, checked), hold it over the period, step, repeat;
//! finally End. Lockstep waits for every command (a silent peer is a fault after the stall
//! bound, unless it is at work: see [`Progress`]); realtime paces ticks to the wall clock
//! and holds the last command on a miss.

use std::time::{Duration, Instant};

use spacehil_bridge::ipc::silent_peer;
use spacehil_bridge::liveness::Progress;
use spacehil_bridge::ports::PlantPort;
use spacehil_bridge::timing::{TickTiming, NO_RESPONSE};
use spacehil_bridge::BridgeError;
use spacehil_config::Scenario;
use spacehil_interface::check::{check_command, Rejected};
use spacehil_interface::{
    digest_message, layout_hash, name_bytes, write_text, Command, End, EndReason, Event, EventKind,
    Header, Hello, Kind, DIGEST_START, HELLO_RECORDER, MAX_JOINTS,
};

use spacehil_mission::{ContactPairSummary, FailureKind, RunError, RunStats, RunSummary};

use crate::timing::TimingStats;

use crate::failure::run_error;
use spacehil_plant::Plant;

/// What to do with a rejected command.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BadCommandPolicy {
    /// End the run with an error (default).
    Abort,
    /// Keep applying the last good command.
    HoldLast,
    /// Apply zero efforts.
    ZeroTorque,
}

/// How the plant runs behind the bridge.
#[derive(Clone, Debug)]
pub struct NodeOptions {
    pub run_id: String,
    /// Control ticks to run.
    pub ticks: u64,
    pub realtime: bool,
    /// A command computed at tick k is applied at tick k + latency.
    pub command_latency_ticks: u32,
    pub on_bad_command: BadCommandPolicy,
    pub require_recorder: bool,
    /// How long to wait for participants at start.
    pub startup_timeout: Duration,
    /// Longest silence from the flight software before it counts as stalled.
    pub stall_timeout: Duration,
}

impl NodeOptions {
    /// A lockstep run of `s` in this process: no latency, a bad command aborts, no
    /// recorder process (the defaults of `spacehil run --in-process`).
    pub fn in_process(run_id: &str, s: &Scenario) -> NodeOptions {
        NodeOptions {
            run_id: run_id.to_string(),
            ticks: s.control_ticks(),
            realtime: false,
            command_latency_ticks: 0,
            on_bad_command: BadCommandPolicy::Abort,
            require_recorder: false,
            startup_timeout: Duration::from_secs(10),
            stall_timeout: Duration::from_secs(1),
        }
    }
}

const LATENCY_RING: usize = 64;

/// Why a run failed, with the summary up to the failure (whose `error` is the same).
#[derive(Clone, Debug)]
pub struct Failure {
    pub error: RunError,
    pub summary: RunSummary,
}

impl Failure {
    /// The failure `error` of a run that got as far as `summary`.
    pub fn new(error: RunError, mut summary: RunSummary) -> Box<Failure> {
        summary.error = Some(error.clone());
        Box::new(Failure { error, summary })
    }
}

fn end_msg(run_id: &str, n: usize, tick: u64, t_ns: i64, reason: EndReason, text: &str) -> End {
    End {
        header: Header::new(Kind::End, run_id, n, tick, t_ns),
        reason: reason as u32,
        _pad: 0,
        text: name_bytes(text),
    }
}

/// The plant's Hello for a run.
fn hello(plant: &Plant, scenario: &Scenario, opts: &NodeOptions) -> Hello {
    let run = &scenario.spec.run;
    let n = plant.robot().n_joints();
    let mut hello = Hello {
        header: Header::new(Kind::Hello, &opts.run_id, n, 0, 0),
        layout_hash: layout_hash(),
        dt_ns: run.dt_ns,
        control_period_ns: run.control_period_ns,
        ticks: opts.ticks,
        seed: run.seed,
        pid: std::process::id(),
        realtime: opts.realtime as u32,
        command_latency_ticks: opts.command_latency_ticks,
        flags: if opts.require_recorder {
            HELLO_RECORDER
        } else {
            0
        },
        auth: 0,
        joint_names: [[0; 32]; MAX_JOINTS],
    };
    for (i, j) in plant.robot().joints().iter().enumerate() {
        hello.joint_names[i] = name_bytes(&j.name);
    }
    hello
}

/// What the plant's contact model knows beyond the Truth stream (sub-step statistics per
/// pair, impulses), into `s`.
fn contact_details(plant: &Plant, s: &mut RunSummary) {
    let (Some(cs), Some(c)) = (&mut s.contact, plant.contact()) else {
        return;
    };
    cs.begins = c.begins();
    cs.contact_s = c.contact_s();
    cs.pairs = c
        .pair_names()
        .iter()
        .zip(c.stats())
        .map(|((a, b), st)| ContactPairSummary {
            a: a.clone(),
            b: b.clone(),
            begins: st.begins,
            peak_normal_force_n: st.peak_normal_force_n,
            max_penetration_m: st.max_penetration_m,
            contact_s: st.contact_s,
            cores_overlapped: st.cores_overlapped,
        })
        .collect();
    cs.first_contact_s = c
        .stats()
        .iter()
        .filter_map(|s| s.first_contact_s)
        .min_by(f64::total_cmp);
    cs.ticks_cut_in_truth = plant.contact_ticks_cut();
    let (p, l) = plant.contact_impulse();
    cs.impulse_n_s = p.norm();
    cs.angular_impulse_n_m_s = l.norm();
}

/// One run of the loop: the plant, its port and what the run has counted.
struct Run<'a> {
    plant: &'a mut Plant,
    port: &'a mut dyn PlantPort,
    opts: &'a NodeOptions,
    n: usize,
    stats: RunStats,
    stream_digest: u64,
    rejected_commands: u64,
    deadline_misses: u64,
    start: Instant,
    period: Duration,
    last_answer: Instant,
    /// How long the last lockstep wait went without an answer.
    silent_for: Duration,
    zero: Command,
    last_good: Command,
    /// Commands by tick, for the command latency.
    queue: [Command; LATENCY_RING],
    /// A fault event (rejected command, deadline miss) of the current tick.
    fault_event: [Event; 1],
    /// How many of the port's intruders have been told in an event.
    intruders_told: usize,
    timing: TimingStats,
    /// When this tick's Measurement went out, and how long its Command took to come.
    published_at: Instant,
    response: Option<Duration>,
    /// Realtime: how late the clock woke for this tick.
    wake_late: Duration,
}

impl Run<'_> {
    /// The summary now, of a run that `completed` or ended for `end`.
    fn summary(&self, completed: bool, end: String) -> RunSummary {
        let mut s = self.stats.summary(self.plant.truth(), completed);
        s.end = end;
        s.wall_s = self.start.elapsed().as_secs_f64();
        s.stream_digest = self.stream_digest;
        s.rejected_commands = self.rejected_commands;
        s.deadline_misses = self.deadline_misses;
        contact_details(self.plant, &mut s);
        s.integration = self.plant.integration_summary();
        s.intruders = self
            .port
            .intruders()
            .iter()
            .map(|i| i.to_string())
            .collect();
        s.timing = Some(self.timing.summary(self.deadline_misses));
        s
    }

    /// An event for each intruder the port named since the last look (none is the rule:
    /// one comparison per tick).
    fn tell_intruders(&mut self, k: u64) {
        while let Some(&i) = self.port.intruders().get(self.intruders_told) {
            self.intruders_told += 1;
            self.fault_event(k, EventKind::Intruder, "");
            let ev = &mut self.fault_event[0];
            ev.index = i.pid;
            write_text(&mut ev.text, format_args!("intruder: {i}"));
            let _ = self.port.publish_events(&self.fault_event);
        }
    }

    fn fail(&self, e: RunError, end: String) -> Box<Failure> {
        Failure::new(e, self.summary(false, end))
    }

    /// Publishes End for `reason` (to whoever still listens).
    fn end(&mut self, tick: u64, reason: EndReason, text: &str) -> Result<(), BridgeError> {
        let end = end_msg(
            &self.opts.run_id,
            self.n,
            tick,
            self.plant.t_ns(),
            reason,
            text,
        );
        self.port.end(&end)
    }

    /// A lost or silent peer: End (peer lost), then the error.
    fn lost(&mut self, e: BridgeError, k: u64) -> Box<Failure> {
        let _ = self.end(k, EndReason::PeerLost, &format!("plant: {e}"));
        let end = e.to_string();
        self.fail(run_error(&e), end)
    }

    fn fault_event(&mut self, k: u64, kind: EventKind, text: &str) {
        let ev = &mut self.fault_event[0];
        ev.header.tick = k;
        ev.header.t_ns = self.plant.t_ns();
        ev.kind = kind as u32;
        ev.index = 0;
        ev.text = name_bytes(text);
    }

    /// The next command from the port: `Some` if a good one for tick `k` came, `None` on a
    /// deadline (realtime), and the reason if one was rejected.
    fn receive(&mut self, k: u64) -> Result<(Option<Command>, Option<Rejected>), Box<Failure>> {
        let waiting_since = Instant::now();
        let stall = self.opts.stall_timeout;
        let mut deadline = if self.opts.realtime {
            self.start + self.period * (k as u32 + 1)
        } else {
            waiting_since + stall
        };
        // Lockstep bears with a flight software that is at work (slow on a busy machine),
        // up to `liveness::PATIENCE` stall bounds; a sleeping, stopped or dead one is
        // reported.
        let mut progress: Option<Progress> = None;
        loop {
            match self.port.command(deadline) {
                Err(e) => return Err(self.lost(e, k)),
                Ok(None) if !self.opts.realtime => {
                    let gnc = self.port.gnc().map(|p| p.pid).unwrap_or(0);
                    let p = progress.get_or_insert_with(|| Progress::new(gnc));
                    self.silent_for = waiting_since.elapsed();
                    if p.bear_with(self.silent_for, stall) {
                        deadline = Instant::now() + stall;
                        continue;
                    }
                    return Ok((None, None));
                }
                Ok(None) => return Ok((None, None)),
                // Late: already counted as a miss.
                Ok(Some(c)) if self.opts.realtime && c.header.tick < k => continue,
                Ok(Some(c)) => {
                    self.last_answer = Instant::now();
                    self.response = Some(self.last_answer - self.published_at);
                    return Ok(match check_command(&c, k, self.n, &self.opts.run_id) {
                        Ok(()) => (Some(c), None),
                        Err(why) => (None, Some(why)),
                    });
                }
            }
        }
    }

    /// The command to hold over tick `k`: the one received, or what the policy says for a
    /// rejected or missing one.
    fn command_for(&mut self, k: u64) -> Result<Command, Box<Failure>> {
        let (cmd, rejected) = self.receive(k)?;
        let mut fault = false;
        let chosen = match (cmd, rejected) {
            (Some(c), _) => {
                self.last_good = c;
                c
            }
            (None, Some(rejected)) => {
                let why = rejected.to_string();
                self.rejected_commands += 1;
                self.fault_event(k, EventKind::CommandRejected, &why);
                fault = true;
                match self.opts.on_bad_command {
                    BadCommandPolicy::Abort => {
                        let (m, t) = (*self.plant.measurement(), *self.plant.truth());
                        let _ = self.port.publish(&m, &t, &self.fault_event);
                        let text = format!("command rejected at tick {k}: {why}");
                        let _ = self.end(k, EndReason::Fault, &text);
                        let e = RunError::new(
                            FailureKind::BadCommand,
                            Some("gnc"),
                            format!("command rejected: {why} (policy: abort)"),
                        );
                        return Err(self.fail(e, text));
                    }
                    BadCommandPolicy::HoldLast => self.last_good,
                    BadCommandPolicy::ZeroTorque => self.zero,
                }
            }
            (None, None) if self.opts.realtime => {
                self.deadline_misses += 1;
                let text = "no command by the deadline; last command held";
                self.fault_event(k, EventKind::DeadlineMiss, text);
                fault = true;
                if self.last_answer.elapsed() > self.opts.stall_timeout {
                    let peer = self.port.gnc().expect("known after the handshake");
                    let e = silent_peer(&peer, self.last_answer.elapsed());
                    return Err(self.lost(e, k));
                }
                self.last_good
            }
            (None, None) => {
                let mut peer = self.port.gnc().expect("known after the handshake");
                peer.last_tick = k.saturating_sub(1);
                let e = silent_peer(&peer, self.silent_for);
                return Err(self.lost(e, k));
            }
        };
        if fault {
            // Fault events go out right away (limit events go with the next tick).
            let _ = self.port.publish_events(&self.fault_event);
        }
        self.queue[(k as usize) % LATENCY_RING] = chosen;
        let d = self.opts.command_latency_ticks as u64;
        Ok(if k >= d {
            self.queue[((k - d) as usize) % LATENCY_RING]
        } else {
            self.zero
        })
    }

    /// Tick `k`: publish, take the command, step.
    fn tick(&mut self, k: u64) -> Result<(), Box<Failure>> {
        self.stats.observe(self.plant.truth());
        for e in self.plant.events() {
            self.stats.observe_fault(e);
        }
        self.stream_digest = digest_message(self.stream_digest, self.plant.measurement());
        self.stream_digest = digest_message(self.stream_digest, self.plant.truth());
        let published = self.port.publish(
            self.plant.measurement(),
            self.plant.truth(),
            self.plant.events(),
        );
        if let Err(e) = published {
            let end = e.to_string();
            return Err(self.fail(run_error(&e), end));
        }
        self.published_at = Instant::now();
        let applied = self.command_for(k)?;
        self.tell_intruders(k);
        let response = self.response.take();
        if let Some(r) = response {
            self.timing.response.record(r);
        }
        let timing = TickTiming {
            tick: k,
            response_ns: response.map_or(NO_RESPONSE, |r| r.as_nanos() as u64),
            wake_late_ns: self.wake_late.as_nanos() as u64,
        };
        if let Err(e) = self.port.publish_timing(&timing) {
            let end = e.to_string();
            return Err(self.fail(run_error(&e), end));
        }
        self.stream_digest = digest_message(self.stream_digest, &applied);
        self.plant.step(&applied);
        if !self.plant.is_finite() {
            let text = format!(
                "the simulation diverged at t = {:.3} s (tick {}): the state is no longer finite \
                 (a number of the scenario or the robot is out of physical range, or the step \
                 run.dt_ns is too large for its stiffness)",
                self.plant.t_ns() as f64 * 1e-9,
                self.plant.tick()
            );
            let _ = self.end(self.plant.tick(), EndReason::Fault, &text);
            let e = RunError::new(FailureKind::Diverged, Some("plant"), text.clone());
            return Err(self.fail(e, text));
        }
        Ok(())
    }
}

/// Runs `plant` over `port` until the end or a fault. On a fault the End message has been
/// sent (when the transport still works) and the error says why.
pub fn run_node(
    plant: &mut Plant,
    scenario: &Scenario,
    port: &mut dyn PlantPort,
    opts: &NodeOptions,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<RunSummary, Box<Failure>> {
    let n = plant.robot().n_joints();
    let stats = RunStats::new(scenario, opts.ticks, n);
    let unstarted = |end: String| RunSummary {
        end,
        stream_digest: DIGEST_START,
        ..stats.unstarted()
    };
    if opts.command_latency_ticks as usize >= LATENCY_RING {
        let e = RunError::new(
            FailureKind::Input,
            None,
            format!("command latency must be below {LATENCY_RING} ticks"),
        );
        return Err(Failure::new(e, RunSummary::default()));
    }
    plant.set_run_id(&opts.run_id);
    let hello = hello(plant, scenario, opts);
    if let Err(e) = port.handshake(&hello, opts.require_recorder, opts.startup_timeout) {
        // A refused or missing participant still hears why (a flight side that answered
        // Ready waits for its first Measurement and gets this End instead).
        let reason = match e {
            BridgeError::NoPeer { .. } => EndReason::PeerLost,
            _ => EndReason::Fault,
        };
        let text = format!("plant: handshake failed: {e}");
        let _ = port.end(&end_msg(&opts.run_id, n, 0, 0, reason, &text));
        let s = unstarted(e.to_string());
        return Err(Failure::new(run_error(&e), s));
    }
    let zero = Command::zero(0, n);
    let start = Instant::now();
    let period = Duration::from_nanos(scenario.spec.run.control_period_ns);
    let mut run = Run {
        plant,
        port,
        opts,
        n,
        // Moved, not cloned: a clone would drop the error series' preallocated room.
        stats,
        stream_digest: DIGEST_START,
        rejected_commands: 0,
        deadline_misses: 0,
        start,
        period,
        last_answer: start,
        silent_for: Duration::ZERO,
        zero,
        last_good: zero,
        queue: [zero; LATENCY_RING],
        fault_event: [Event {
            header: Header::new(Kind::Event, &opts.run_id, n, 0, 0),
            kind: 0,
            index: 0,
            value: 0.0,
            limit: 0.0,
            text: [0; 96],
        }],
        intruders_told: 0,
        timing: TimingStats::new(opts.realtime),
        published_at: start,
        response: None,
        wake_late: Duration::ZERO,
    };
    run.tell_intruders(0);
    for k in 0..opts.ticks {
        run.tick(k)?;
        progress(k + 1, opts.ticks);
        if opts.realtime {
            let next = start + period * (k as u32 + 1);
            let now = Instant::now();
            if next > now {
                std::thread::sleep(next - now);
            }
            run.wake_late = Instant::now().saturating_duration_since(next);
            if let Some(w) = run.timing.wake.as_mut() {
                w.record(run.wake_late);
            }
        }
    }
    let (m, t, events) = (
        run.plant.measurement(),
        run.plant.truth(),
        run.plant.events(),
    );
    let _ = run.port.publish(m, t, events);
    if let Some(i) = run.plant.integration_summary() {
        let _ = run
            .port
            .publish_events(&i.to_events(&run.plant.truth().header));
    }
    for e in run.plant.events() {
        run.stats.observe_fault(e);
    }
    run.stats.observe_last(run.plant.truth());
    let summary = run.summary(true, "completed".into());
    let tick = run.plant.tick();
    run.end(tick, EndReason::Completed, "completed")
        .map_err(|e| Failure::new(run_error(&e), summary.clone()))?;
    Ok(summary)
}
