//! The plant behind the bridge: handshake, then per control tick k publish Measurement k and
//! Truth k, take Command k (tick-matched, checked), hold it over the period, step, repeat;
//! finally End. Lockstep waits for every command (a silent peer is a fault after the stall
//! bound); realtime paces ticks to the wall clock and holds the last command on a miss.

use std::time::{Duration, Instant};

use spacehil_bridge::ipc::silent_peer;
use spacehil_bridge::ports::PlantPort;
use spacehil_bridge::BridgeError;
use spacehil_config::Scenario;
use spacehil_interface::check::check_command;
use spacehil_interface::{
    digest_message, layout_hash, name_bytes, Command, End, EndReason, Event, EventKind, Header,
    Hello, Kind, DIGEST_START, HELLO_RECORDER, MAX_JOINTS,
};

use crate::Plant;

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

/// What happened in a run.
#[derive(Clone, Debug, Default)]
pub struct RunSummary {
    pub ticks_done: u64,
    pub ticks_total: u64,
    pub sim_s: f64,
    pub wall_s: f64,
    pub deadline_misses: u64,
    pub rejected_commands: u64,
    pub limit_events: u64,
    pub ee_position_o: [f64; 3],
    /// Why it ended, for people.
    pub end: String,
    pub completed: bool,
    /// True end-effector errors at the end: axial, normal [m], attitude [rad].
    pub final_error: [f64; 3],
    /// Settle time of the true errors [s] (None: not within tolerance at the end).
    pub settle_time_s: Option<f64>,
    /// Eq. 7 of the paper on the true errors: settled by `success.settle_by_s` and within
    /// tolerance to the end.
    pub success: bool,
    /// FNV-1a over the bytes of every Measurement, Truth and applied Command, in order:
    /// equal digests mean identical tick streams.
    pub stream_digest: u64,
    /// The true errors over time, every [`SERIES_PERIOD_NS`] of simulated time and at the
    /// end: `[t_s, axial_m, normal_m, attitude_deg]`.
    pub error_series: Vec<[f64; 4]>,
    /// Largest applied effort of each joint [N m or N] (abs), and of the base force [N] and
    /// torque [N m] (largest component).
    pub peak_joint_effort: Vec<f64>,
    pub peak_base_force_n: f64,
    pub peak_base_torque_nm: f64,
    /// Flexible links, in scenario order (empty when every link is rigid).
    pub flex: Vec<FlexSummary>,
    /// How far flexibility moved the end-effector (true pose against the rigid arm at the
    /// same joint positions): largest and root-mean-square over the ticks [m], largest
    /// angle [rad].
    pub peak_ee_flex_offset_m: f64,
    pub rms_ee_flex_offset_m: f64,
    pub peak_ee_flex_offset_rad: f64,
    /// Sum of the squared offsets over the ticks tracked so far.
    ee_flex_offset_sq_sum: f64,
    /// Contact over the run (None without `[contact]`).
    pub contact: Option<ContactSummary>,
}

/// Contact over a run.
#[derive(Clone, Debug, Default)]
pub struct ContactSummary {
    /// Per declared pair, in scenario order.
    pub pairs: Vec<ContactPairSummary>,
    pub begins: u64,
    /// Largest normal force of any contact [N], time with any pair touching [s], first
    /// touch [s].
    pub peak_normal_force_n: f64,
    pub contact_s: f64,
    pub first_contact_s: Option<f64>,
    /// The disturbance to the servicer: the impulse contact gave it [N s] and the
    /// angular impulse about the base CoM [N m s] (norms of the sums over the run), and
    /// the largest change of the base's angular rate from its value at the first touch
    /// [rad/s] (what the flight software let through).
    pub impulse_n_s: f64,
    pub angular_impulse_n_m_s: f64,
    pub base_rate_change_rad_s: f64,
    /// The target CoM's speed in O at the end [m/s] (what contact gave it).
    pub target_speed_m_s: f64,
    /// Base rate at the first touch.
    base_rate_at_contact: Option<[f64; 3]>,
}

/// One declared pair over a run.
#[derive(Clone, Debug, Default)]
pub struct ContactPairSummary {
    pub a: String,
    pub b: String,
    pub begins: u64,
    pub peak_normal_force_n: f64,
    pub max_penetration_m: f64,
    pub contact_s: f64,
    /// Observations with the shapes' cores overlapping (see `PairStats`).
    pub cores_overlapped: u64,
}

/// One flexible link over a run.
#[derive(Clone, Debug, Default)]
pub struct FlexSummary {
    pub link: String,
    /// Largest tip displacement from the rigid tip [m] and tip rotation [rad].
    pub peak_tip_deflection_m: f64,
    pub peak_tip_rotation_rad: f64,
    pub peak_elastic_energy_j: f64,
}

/// Sampling period of [`RunSummary::error_series`].
pub const SERIES_PERIOD_NS: u64 = 100_000_000;

const LATENCY_RING: usize = 64;

fn end_msg(run_id: &str, n: usize, tick: u64, t_ns: i64, reason: EndReason, text: &str) -> End {
    End {
        header: Header::new(Kind::End, run_id, n, tick, t_ns),
        reason: reason as u32,
        _pad: 0,
        text: name_bytes(text),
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
) -> Result<RunSummary, Box<(BridgeError, RunSummary)>> {
    let n = plant.robot().n_joints();
    let run = &scenario.spec.run;
    if opts.command_latency_ticks as usize >= LATENCY_RING {
        let e = BridgeError::BadCommand(format!(
            "command latency must be below {LATENCY_RING} ticks"
        ));
        return Err(Box::new((e, RunSummary::default())));
    }
    plant.set_run_id(&opts.run_id);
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
    let series_every = (SERIES_PERIOD_NS / run.control_period_ns).max(1);
    let mut summary = RunSummary {
        ticks_total: opts.ticks,
        stream_digest: DIGEST_START,
        // Allocated here, once: the loop below only writes into them.
        error_series: Vec::with_capacity((opts.ticks / series_every + 2) as usize),
        peak_joint_effort: vec![0.0; n],
        flex: plant
            .flex_links()
            .iter()
            .map(|l| FlexSummary {
                link: l.name.clone(),
                ..Default::default()
            })
            .collect(),
        contact: plant.contact().map(|_| ContactSummary::default()),
        ..Default::default()
    };
    if let Err(e) = port.handshake(&hello, opts.require_recorder, opts.startup_timeout) {
        summary.end = e.to_string();
        return Err(Box::new((e, summary)));
    }
    let period = Duration::from_nanos(run.control_period_ns);
    let start = Instant::now();
    let zero = Command::zero(0, n);
    let mut last_good = zero;
    let mut queue = [zero; LATENCY_RING];
    let mut fault_events = [Event {
        header: Header::new(Kind::Event, &opts.run_id, n, 0, 0),
        kind: 0,
        index: 0,
        value: 0.0,
        limit: 0.0,
        text: [0; 96],
    }; 1];
    let mut last_answer = Instant::now();
    let sp = &scenario.spec.success;
    let mut settle =
        spacehil_mission::SettleTracker::new(sp.position_m, sp.attitude_deg.to_radians());
    let period_s = run.control_period_ns as f64 * 1e-9;
    let finish = |summary: &mut RunSummary, plant: &Plant, start: Instant| {
        let e = plant.ee_error();
        summary.final_error = [e.axial, e.normal, e.angle];
        summary.ticks_done = plant.tick();
        summary.sim_s = plant.t_ns() as f64 * 1e-9;
        summary.wall_s = start.elapsed().as_secs_f64();
        summary.limit_events = plant.event_count();
        summary.ee_position_o = plant.truth().ee_position_o;
        // Every tick up to the current one has been tracked.
        summary.rms_ee_flex_offset_m =
            (summary.ee_flex_offset_sq_sum / (plant.tick() + 1) as f64).sqrt();
        if let (Some(cs), Some(c)) = (&mut summary.contact, plant.contact()) {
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
            let (p, l) = plant.contact_impulse();
            cs.impulse_n_s = p.norm();
            cs.angular_impulse_n_m_s = l.norm();
            let v = plant.truth().target_velocity_o;
            cs.target_speed_m_s = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        }
    };
    // A lost or silent peer: End (peer lost) to whoever still listens, then the error.
    let lost = |port: &mut dyn PlantPort,
                plant: &Plant,
                summary: &mut RunSummary,
                e: BridgeError,
                k: u64| {
        let text = format!("plant: {e}");
        let _ = port.end(&end_msg(
            &opts.run_id,
            n,
            k,
            plant.t_ns(),
            EndReason::PeerLost,
            &text,
        ));
        finish(summary, plant, start);
        summary.end = e.to_string();
        Err(Box::new((e, summary.clone())))
    };
    let track = |summary: &mut RunSummary, plant: &Plant, sample: bool| {
        let t = plant.truth();
        for (p, e) in summary
            .peak_joint_effort
            .iter_mut()
            .zip(&t.joint_effort_applied)
        {
            *p = p.max(e.abs());
        }
        for i in 0..3 {
            summary.peak_base_force_n = summary
                .peak_base_force_n
                .max(t.base_force_applied_b[i].abs());
            summary.peak_base_torque_nm = summary
                .peak_base_torque_nm
                .max(t.base_torque_applied_b[i].abs());
        }
        for (f, fs) in summary.flex.iter_mut().enumerate() {
            let norm = |v: &[f64]| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
            let d = norm(&t.flex_tip_deflection_m[3 * f..3 * f + 3]);
            let r = norm(&t.flex_tip_rotation_rad[3 * f..3 * f + 3]);
            fs.peak_tip_deflection_m = fs.peak_tip_deflection_m.max(d);
            fs.peak_tip_rotation_rad = fs.peak_tip_rotation_rad.max(r);
            fs.peak_elastic_energy_j = fs.peak_elastic_energy_j.max(t.flex_elastic_energy_j[f]);
        }
        summary.peak_ee_flex_offset_m = summary.peak_ee_flex_offset_m.max(t.ee_flex_offset_m);
        summary.peak_ee_flex_offset_rad = summary.peak_ee_flex_offset_rad.max(t.ee_flex_offset_rad);
        summary.ee_flex_offset_sq_sum += t.ee_flex_offset_m * t.ee_flex_offset_m;
        if let Some(cs) = &mut summary.contact {
            cs.peak_normal_force_n = cs.peak_normal_force_n.max(t.contact_peak_normal_force_n);
            if t.contact_begins > 0 {
                let w0 = *cs.base_rate_at_contact.get_or_insert(t.base_rate_b);
                let w = t.base_rate_b;
                let d = ((w[0] - w0[0]).powi(2) + (w[1] - w0[1]).powi(2) + (w[2] - w0[2]).powi(2))
                    .sqrt();
                cs.base_rate_change_rad_s = cs.base_rate_change_rad_s.max(d);
            }
        }
        if sample {
            let e = plant.ee_error();
            summary.error_series.push([
                plant.t_ns() as f64 * 1e-9,
                e.axial,
                e.normal,
                e.angle.to_degrees(),
            ]);
        }
    };
    for k in 0..opts.ticks {
        settle.update(plant.t_ns() as f64 * 1e-9, plant.ee_error());
        track(&mut summary, plant, k % series_every == 0);
        summary.stream_digest = digest_message(summary.stream_digest, plant.measurement());
        summary.stream_digest = digest_message(summary.stream_digest, plant.truth());
        let published = port.publish(plant.measurement(), plant.truth(), plant.events());
        if let Err(e) = published {
            finish(&mut summary, plant, start);
            summary.end = e.to_string();
            return Err(Box::new((e, summary)));
        }
        // The command for tick k.
        let deadline = if opts.realtime {
            start + period * (k as u32 + 1)
        } else {
            Instant::now() + opts.stall_timeout
        };
        let mut rejected: Option<String> = None;
        let cmd = loop {
            match port.command(deadline) {
                Err(e) => return lost(port, plant, &mut summary, e, k),
                Ok(None) => break None,
                Ok(Some(c)) if opts.realtime && c.header.tick < k => continue, // late: already a miss
                Ok(Some(c)) => {
                    last_answer = Instant::now();
                    match check_command(&c, k, n, &opts.run_id) {
                        Ok(()) => break Some(c),
                        Err(why) => {
                            rejected = Some(why);
                            break None;
                        }
                    }
                }
            }
        };
        let t_ns = plant.t_ns();
        let mut extra: &[Event] = &[];
        let chosen = match (cmd, &rejected) {
            (Some(c), _) => {
                last_good = c;
                c
            }
            (None, Some(why)) => {
                summary.rejected_commands += 1;
                fault_events[0].header.tick = k;
                fault_events[0].header.t_ns = t_ns;
                fault_events[0].kind = EventKind::CommandRejected as u32;
                fault_events[0].text = name_bytes(why);
                extra = &fault_events;
                match opts.on_bad_command {
                    BadCommandPolicy::Abort => {
                        let _ = port.publish(plant.measurement(), plant.truth(), extra);
                        let text = format!("command rejected at tick {k}: {why}");
                        let _ =
                            port.end(&end_msg(&opts.run_id, n, k, t_ns, EndReason::Fault, &text));
                        finish(&mut summary, plant, start);
                        summary.end = text.clone();
                        let e = BridgeError::BadCommand(format!("{why} (policy: abort)"));
                        return Err(Box::new((e, summary)));
                    }
                    BadCommandPolicy::HoldLast => last_good,
                    BadCommandPolicy::ZeroTorque => zero,
                }
            }
            (None, None) if opts.realtime => {
                summary.deadline_misses += 1;
                fault_events[0].header.tick = k;
                fault_events[0].header.t_ns = t_ns;
                fault_events[0].kind = EventKind::DeadlineMiss as u32;
                fault_events[0].text = name_bytes("no command by the deadline; last command held");
                extra = &fault_events;
                if last_answer.elapsed() > opts.stall_timeout {
                    let peer = port.gnc().expect("known after the handshake");
                    let e = silent_peer(&peer, last_answer.elapsed());
                    return lost(port, plant, &mut summary, e, k);
                }
                last_good
            }
            (None, None) => {
                let mut peer = port.gnc().expect("known after the handshake");
                peer.last_tick = k.saturating_sub(1);
                let e = silent_peer(&peer, opts.stall_timeout);
                return lost(port, plant, &mut summary, e, k);
            }
        };
        if !extra.is_empty() {
            // Fault events go out right away (limit events go with the next tick).
            let _ = port.publish_events(extra);
        }
        queue[(k as usize) % LATENCY_RING] = chosen;
        let d = opts.command_latency_ticks as u64;
        let applied = if k >= d {
            queue[((k - d) as usize) % LATENCY_RING]
        } else {
            zero
        };
        summary.stream_digest = digest_message(summary.stream_digest, &applied);
        plant.step(&applied);
        if !plant.is_finite() {
            let text = format!(
                "the simulation diverged at t = {:.3} s (tick {}): the state is no longer finite \
                 (a number of the scenario or the robot is out of physical range, or the step \
                 run.dt_ns is too large for its stiffness)",
                plant.t_ns() as f64 * 1e-9,
                plant.tick()
            );
            let _ = port.end(&end_msg(
                &opts.run_id,
                n,
                plant.tick(),
                plant.t_ns(),
                EndReason::Fault,
                &text,
            ));
            finish(&mut summary, plant, start);
            summary.end = text.clone();
            return Err(Box::new((BridgeError::Diverged(text), summary)));
        }
        progress(k + 1, opts.ticks);
        if opts.realtime {
            let next = start + period * (k as u32 + 1);
            let now = Instant::now();
            if next > now {
                std::thread::sleep(next - now);
            }
        }
    }
    let _ = port.publish(plant.measurement(), plant.truth(), plant.events());
    settle.update(plant.t_ns() as f64 * 1e-9, plant.ee_error());
    track(&mut summary, plant, true);
    finish(&mut summary, plant, start);
    summary.settle_time_s = settle.settle_time(period_s);
    summary.success = summary.settle_time_s.is_some_and(|t| t <= sp.settle_by_s);
    summary.completed = true;
    summary.end = "completed".into();
    let end = end_msg(
        &opts.run_id,
        n,
        plant.tick(),
        plant.t_ns(),
        EndReason::Completed,
        "completed",
    );
    port.end(&end).map_err(|e| Box::new((e, summary.clone())))?;
    Ok(summary)
}
