//! `spacehil bench dynamics`: nanoseconds per call of the dynamics algorithms.

use std::hint::black_box;
use std::path::Path;
use std::time::Instant;

use anyhow::Result;
use nalgebra::{DVector, Rotation3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde_json::json;
use spacehil_multibody as mb;

struct Sample {
    q: mb::Configuration,
    u: mb::GenVelocity,
    tau: mb::GenForce,
    udot: mb::GenAcceleration,
}

fn samples(m: &mb::Model, count: usize) -> Vec<Sample> {
    let mut rng = ChaCha8Rng::seed_from_u64(42);
    let n = m.n_joints();
    let mut r = move |a: f64| rng.random_range(-a..a);
    (0..count)
        .map(|_| Sample {
            q: mb::Configuration {
                base_com_inertial: Vector3::new(r(1.0), r(1.0), r(1.0)),
                rot_base_to_inertial: Rotation3::from_euler_angles(r(3.0), r(1.5), r(3.0))
                    .into_inner(),
                joint_positions: DVector::from_fn(n, |_, _| r(2.0)),
            },
            u: mb::GenVelocity::from_vector(DVector::from_fn(6 + n, |_, _| r(1.0))),
            tau: mb::GenForce::from_vector(DVector::from_fn(6 + n, |_, _| r(50.0))),
            udot: mb::GenAcceleration::from_vector(DVector::from_fn(6 + n, |_, _| r(2.0))),
        })
        .collect()
}

/// Median over `repeats` of the mean ns per call of `f` over all samples.
fn time(repeats: usize, samples: &[Sample], f: &mut dyn FnMut(&Sample)) -> f64 {
    let inner = 20_000 / samples.len().max(1);
    for s in samples {
        f(s);
    }
    let mut per_call: Vec<f64> = (0..repeats)
        .map(|_| {
            let t = Instant::now();
            for _ in 0..inner {
                for s in samples {
                    f(s);
                }
            }
            t.elapsed().as_nanos() as f64 / (inner * samples.len()) as f64
        })
        .collect();
    per_call.sort_by(f64::total_cmp);
    per_call[per_call.len() / 2]
}

pub fn dynamics(urdf: &Path, as_json: bool, repeats: usize) -> Result<()> {
    let m = mb::Model::from_urdf_file(urdf)?;
    let mut d = mb::Data::new(&m);
    let ss = samples(&m, 64);
    let zero = mb::GenAcceleration::zeros(&m);
    let repeats = repeats.max(1);
    let fd = time(repeats, &ss, &mut |s| {
        black_box(mb::aba(&m, &mut d, &s.q, &s.u, &s.tau, None));
    });
    let id = time(repeats, &ss, &mut |s| {
        black_box(mb::rnea(&m, &mut d, &s.q, &s.u, &s.udot, None));
    });
    let h = time(repeats, &ss, &mut |s| {
        black_box(mb::crba(&m, &mut d, &s.q));
    });
    let cu = time(repeats, &ss, &mut |s| {
        black_box(mb::bias_forces(&m, &mut d, &s.q, &s.u, &zero));
    });
    if as_json {
        let out = json!({
            "robot": m.name(),
            "n_dof": m.n_dof(),
            "repeats": repeats,
            "fd_ns": fd, "id_ns": id, "h_ns": h, "cu_ns": cu,
        });
        println!("{}", serde_json::to_string_pretty(&out)?);
    } else {
        println!(
            "{} ({} DOF), median of {repeats} repeats, ns per call:",
            m.name(),
            m.n_dof()
        );
        println!("  forward dynamics (ABA)        {fd:>9.1}");
        println!("  inverse dynamics (RNEA)       {id:>9.1}");
        println!("  H (CRBA)                      {h:>9.1}");
        println!("  C u (RNEA, u_dot = 0)         {cu:>9.1}");
    }
    Ok(())
}

pub fn plant(scenario: &Path, as_json: bool, repeats: usize) -> Result<()> {
    let s = spacehil_config::Scenario::from_file(scenario)?;
    let mut plant = spacehil_plant::Plant::new(&s)?;
    let n = plant.robot().n_joints();
    let cmd = spacehil_interface::Command::zero(0, n);
    plant.step(&cmd);
    let steps = 2000;
    let mut per_step: Vec<f64> = (0..repeats.max(1))
        .map(|_| {
            let t = Instant::now();
            for _ in 0..steps {
                plant.substep();
            }
            t.elapsed().as_nanos() as f64 / steps as f64
        })
        .collect();
    per_step.sort_by(f64::total_cmp);
    let step_ns = per_step[per_step.len() / 2];
    let t = Instant::now();
    let periods = 200;
    for _ in 0..periods {
        plant.step(&cmd);
    }
    let period_ns = t.elapsed().as_nanos() as f64 / periods as f64;
    let stats = plant.integrator_stats();
    let iterations_per_step = if stats.steps > 0 {
        stats.iterations as f64 / stats.steps as f64
    } else {
        0.0
    };
    let integrator = plant.integrator().name();
    let elastic = plant.elastic_joints().len();
    // One GNC cycle (navigation, guidance, control) on measurements of a closed-loop run.
    let mut plant = spacehil_plant::Plant::new(&s)?;
    let mut gnc = spacehil_gnc::Gnc::new(&s).map_err(|e| anyhow::anyhow!("gnc: {e}"))?;
    let mut c = cmd;
    let mut cycles: Vec<f64> = Vec::with_capacity(2000);
    let mut closed_loop_ns = 0.0;
    for _ in 0..2000 {
        let m = *plant.measurement();
        let t = Instant::now();
        spacehil_interface::Controller::on_measurement(&mut gnc, &m, &mut c);
        cycles.push(t.elapsed().as_nanos() as f64);
        let t = Instant::now();
        plant.step(&c);
        closed_loop_ns += t.elapsed().as_nanos() as f64;
    }
    // The plant's step under the flight software's commands (the first 20 s of the run).
    let closed_loop_step_ns = closed_loop_ns / (2000 * plant.steps_per_control()) as f64;
    let closed = plant.integrator_stats();
    let closed_iterations = if closed.steps > 0 {
        closed.iterations as f64 / closed.steps as f64
    } else {
        0.0
    };
    cycles.sort_by(f64::total_cmp);
    let gnc_ns = cycles[cycles.len() / 2];
    if as_json {
        let out = json!({
            "robot": plant.model().name(),
            "n_dof": plant.model().n_dof(),
            "elastic_coordinates": elastic,
            "integrator": integrator,
            "newton_iterations_per_step": iterations_per_step,
            "closed_loop_step_ns": closed_loop_step_ns,
            "closed_loop_newton_iterations_per_step": closed_iterations,
            "unconverged_steps": stats.unconverged,
            "dt_ns": s.spec.run.dt_ns,
            "repeats": repeats,
            "step_ns": step_ns,
            "control_period_wall_ns": period_ns,
            "gnc_cycle_ns": gnc_ns,
        });
        println!("{}", serde_json::to_string_pretty(&out)?);
    } else {
        println!(
            "{} ({} DOF, {elastic} of them elastic) + target + orbit, {integrator} at dt = {} ns:",
            plant.model().name(),
            plant.model().n_dof(),
            s.spec.run.dt_ns
        );
        if stats.steps > 0 {
            println!(
                "  Newton iterations per step    {iterations_per_step:>9.2} ({} steps unconverged)",
                stats.unconverged
            );
        }
        println!("  one plant step                {step_ns:>9.0} ns (median of {repeats})");
        println!(
            "  one control period ({} steps, sensors, truth) {period_ns:>9.0} ns",
            plant.steps_per_control()
        );
        println!("  one GNC cycle (navigation, guidance, control) {gnc_ns:>9.0} ns (median)");
        println!(
            "  one plant step in closed loop (20 s of the run) {closed_loop_step_ns:>9.0} ns (mean)"
        );
        if closed.steps > 0 {
            println!(
                "  Newton iterations per step in closed loop {closed_iterations:>9.2} ({} unconverged)",
                closed.unconverged
            );
        }
    }
    Ok(())
}

fn percentile(sorted: &[f64], p: f64) -> f64 {
    sorted[((sorted.len() - 1) as f64 * p).round() as usize]
}

pub fn bridge(scenario: &Path, ticks: u64, as_json: bool, spin_us: u64) -> Result<()> {
    use spacehil_bridge::ipc::WaitPolicy;
    use spacehil_bridge::ports::{InProcessPort, IpcPlantPort, PlantPort};
    use std::time::Duration;
    let s = spacehil_config::Scenario::from_file(scenario)?;
    let mut plant = spacehil_plant::Plant::new(&s)?;
    let model = spacehil_multibody::Model::from_urdf_file(&s.robot_path)?;
    let run_id = spacehil_runtime::fresh_run_id();
    plant.set_run_id(&run_id);
    let policy = WaitPolicy {
        spin: Duration::from_micros(spin_us),
        stall_timeout: Duration::from_secs(2),
    };
    let secret = spacehil_bridge::auth::RunSecret::generate().map_err(anyhow::Error::msg)?;
    let mut port = IpcPlantPort::new(&run_id, policy, None, Some(secret.clone()))?;
    let mut peer_cmd = std::process::Command::new(std::env::current_exe()?);
    spacehil_runtime::supervisor::participant(&mut peer_cmd, &secret);
    let mut peer = peer_cmd
        .args([
            "gnc",
            "--scenario",
            &scenario.display().to_string(),
            "--run-id",
            &run_id,
        ])
        .args(["--spin-us", &spin_us.to_string(), "--echo"])
        .spawn()?;
    let mut hello = spacehil_interface::Hello {
        header: spacehil_interface::Header::new(
            spacehil_interface::Kind::Hello,
            &run_id,
            model.n_joints(),
            0,
            0,
        ),
        layout_hash: spacehil_interface::layout_hash(),
        dt_ns: s.spec.run.dt_ns,
        control_period_ns: s.spec.run.control_period_ns,
        ticks,
        seed: 0,
        pid: std::process::id(),
        realtime: 0,
        command_latency_ticks: 0,
        flags: 0,
        auth: 0,
        joint_names: [[0; 32]; spacehil_interface::MAX_JOINTS],
    };
    for (i, j) in model.joints().iter().enumerate() {
        hello.joint_names[i] = spacehil_interface::name_bytes(&j.name);
    }
    port.handshake(&hello, false, Duration::from_secs(10))?;
    let mut m = *plant.measurement();
    let t = *plant.truth();
    let mut rtt = Vec::with_capacity(ticks as usize);
    for k in 0..ticks {
        m.header.tick = k;
        let t0 = Instant::now();
        port.publish(&m, &t, &[])?;
        let c = port.command(Instant::now() + Duration::from_secs(2))?;
        rtt.push(t0.elapsed().as_nanos() as f64);
        anyhow::ensure!(
            c.is_some_and(|c| c.header.tick == k),
            "echo lost at tick {k}"
        );
    }
    let end = spacehil_interface::End {
        header: spacehil_interface::Header::new(
            spacehil_interface::Kind::End,
            &run_id,
            model.n_joints(),
            ticks,
            0,
        ),
        reason: 0,
        _pad: 0,
        text: [0; 128],
    };
    port.end(&end)?;
    let _ = peer.wait();
    let mut inproc = InProcessPort::new(spacehil_gnc::pd_hold::PdHold::new(&model), &run_id);
    inproc.handshake(&hello, false, Duration::from_secs(1))?;
    let mut rtt_in = Vec::with_capacity(ticks as usize);
    for k in 0..ticks {
        m.header.tick = k;
        let t0 = Instant::now();
        inproc.publish(&m, &t, &[])?;
        black_box(inproc.command(Instant::now())?);
        rtt_in.push(t0.elapsed().as_nanos() as f64);
    }
    rtt.sort_by(f64::total_cmp);
    rtt_in.sort_by(f64::total_cmp);
    let (med, p99) = (percentile(&rtt, 0.5), percentile(&rtt, 0.99));
    let (med_in, p99_in) = (percentile(&rtt_in, 0.5), percentile(&rtt_in, 0.99));
    if as_json {
        let out = json!({"ticks": ticks, "ipc_median_ns": med, "ipc_p99_ns": p99, "inprocess_median_ns": med_in, "inprocess_p99_ns": p99_in});
        println!("{}", serde_json::to_string_pretty(&out)?);
    } else {
        println!("round trip per tick (Measurement + Truth out, Command back), {ticks} ticks:");
        println!(
            "  iceoryx2, two processes     median {:>9.1} us   p99 {:>9.1} us",
            med * 1e-3,
            p99 * 1e-3
        );
        println!(
            "  in-process                  median {:>9.1} us   p99 {:>9.1} us",
            med_in * 1e-3,
            p99_in * 1e-3
        );
    }
    Ok(())
}

/// An in-process run that keeps a copy of everything a recorder would receive.
struct Capture<C: spacehil_interface::Controller> {
    inner: spacehil_bridge::ports::InProcessPort<C>,
    hello: Option<spacehil_interface::Hello>,
    measurements: Vec<spacehil_interface::Measurement>,
    truths: Vec<spacehil_interface::Truth>,
    commands: Vec<spacehil_interface::Command>,
    telemetry: Vec<spacehil_interface::Telemetry>,
}

impl<C: spacehil_interface::Controller> spacehil_bridge::ports::PlantPort for Capture<C> {
    fn handshake(
        &mut self,
        hello: &spacehil_interface::Hello,
        require_recorder: bool,
        timeout: std::time::Duration,
    ) -> Result<(), spacehil_bridge::BridgeError> {
        self.hello = Some(*hello);
        self.inner.handshake(hello, require_recorder, timeout)
    }
    fn publish(
        &mut self,
        m: &spacehil_interface::Measurement,
        t: &spacehil_interface::Truth,
        events: &[spacehil_interface::Event],
    ) -> Result<(), spacehil_bridge::BridgeError> {
        self.measurements.push(*m);
        self.truths.push(*t);
        self.inner.publish(m, t, events)
    }
    fn publish_events(
        &mut self,
        events: &[spacehil_interface::Event],
    ) -> Result<(), spacehil_bridge::BridgeError> {
        self.inner.publish_events(events)
    }
    fn command(
        &mut self,
        deadline: Instant,
    ) -> Result<Option<spacehil_interface::Command>, spacehil_bridge::BridgeError> {
        let c = self.inner.command(deadline)?;
        if let Some(c) = &c {
            self.commands.push(*c);
            if let Some(t) = self.inner.controller.telemetry() {
                self.telemetry.push(*t);
            }
        }
        Ok(c)
    }
    fn end(&mut self, end: &spacehil_interface::End) -> Result<(), spacehil_bridge::BridgeError> {
        self.inner.end(end)
    }
    fn gnc(&self) -> Option<spacehil_bridge::error::Peer> {
        self.inner.gnc()
    }
}

/// `spacehil bench recorder`: the recorder's write path (ordering, CDR, frame transforms,
/// zstd chunks) on the messages of a real in-process run of the scenario.
pub fn recorder(scenario: &Path, as_json: bool, repeats: usize) -> Result<()> {
    use spacehil_interface::Controller;
    let s = spacehil_config::Scenario::from_file(scenario)?;
    let mut plant = spacehil_plant::Plant::new(&s)?;
    let gnc = spacehil_gnc::Gnc::new(&s).map_err(|e| anyhow::anyhow!("gnc: {e}"))?;
    let mut port = Capture {
        inner: spacehil_bridge::ports::InProcessPort::new(gnc, "bench"),
        hello: None,
        measurements: Vec::new(),
        truths: Vec::new(),
        commands: Vec::new(),
        telemetry: Vec::new(),
    };
    let opts = spacehil_runtime::lockstep::NodeOptions {
        run_id: "bench".into(),
        ticks: s.control_ticks(),
        realtime: false,
        command_latency_ticks: 0,
        on_bad_command: spacehil_runtime::lockstep::BadCommandPolicy::Abort,
        require_recorder: true,
        startup_timeout: std::time::Duration::from_secs(1),
        stall_timeout: std::time::Duration::from_secs(1),
    };
    let t = Instant::now();
    spacehil_runtime::lockstep::run_node(&mut plant, &s, &mut port, &opts, &mut |_, _| {})
        .map_err(|b| anyhow::anyhow!("{}", b.0))?;
    let sim_wall = t.elapsed().as_secs_f64();
    let _ = port.inner.controller.telemetry();
    let hello = port.hello.expect("handshake done");
    let dir = std::env::temp_dir().join(format!("spacehil-bench-rec-{}", std::process::id()));
    std::fs::create_dir_all(&dir)?;
    let file = dir.join("bench.mcap");
    let meta = spacehil_recorder::writer::run_metadata(&hello, &s, "bench", &Default::default());
    let mut times = Vec::new();
    let mut last = None;
    for _ in 0..repeats.max(1) {
        let t = Instant::now();
        let mut w = spacehil_recorder::LogWriter::create(
            &file,
            &s,
            &hello,
            &meta,
            spacehil_recorder::LogOptions::default(),
        )
        .map_err(|e| anyhow::anyhow!("{e}"))?;
        for k in 0..port.truths.len() {
            w.push_measurement(port.measurements[k]);
            w.push_truth(port.truths[k]);
            if let Some(c) = port.commands.get(k) {
                w.push_command(*c);
            }
            if let Some(te) = port.telemetry.get(k) {
                w.push_telemetry(*te);
            }
            w.release_below(k as u64)
                .map_err(|e| anyhow::anyhow!("{e}"))?;
        }
        let end = spacehil_interface::End {
            header: spacehil_interface::Header::new(
                spacehil_interface::Kind::End,
                "",
                hello.header.n as usize,
                port.truths.len() as u64 - 1,
                0,
            ),
            reason: 0,
            _pad: 0,
            text: spacehil_interface::name_bytes("completed"),
        };
        last = Some(w.finish(&end).map_err(|e| anyhow::anyhow!("{e}"))?);
        times.push(t.elapsed().as_secs_f64());
    }
    times.sort_by(f64::total_cmp);
    let secs = times[times.len() / 2];
    let summary = last.expect("one repeat");
    let file_bytes = std::fs::metadata(&file)?.len();
    let _ = std::fs::remove_dir_all(&dir);
    let ticks = port.truths.len() as f64;
    let out = json!({
        "scenario": scenario.display().to_string(),
        "ticks": port.truths.len(),
        "messages": summary.messages,
        "payload_bytes": summary.payload_bytes,
        "file_bytes": file_bytes,
        "write_s": secs,
        "messages_per_s": summary.messages as f64 / secs,
        "payload_mb_per_s": summary.payload_bytes as f64 / secs / 1e6,
        "us_per_tick": secs / ticks * 1e6,
        "in_process_run_s": sim_wall,
        "recorder_over_run": secs / sim_wall,
    });
    if as_json {
        println!("{}", serde_json::to_string_pretty(&out)?);
    } else {
        println!(
            "recorder write path on {} ticks of {} (median of {repeats}):",
            port.truths.len(),
            scenario.display()
        );
        println!(
            "  {} messages, {:.1} MB of payload -> {:.1} MB file, in {:.3} s",
            summary.messages,
            summary.payload_bytes as f64 / 1e6,
            file_bytes as f64 / 1e6,
            secs
        );
        println!(
            "  {:.0} messages/s, {:.1} MB/s of payload, {:.1} us per tick",
            summary.messages as f64 / secs,
            summary.payload_bytes as f64 / secs / 1e6,
            secs / ticks * 1e6
        );
        println!(
            "  the in-process run itself took {sim_wall:.3} s: recording costs {:.2} x its CPU time (on another core)",
            secs / sim_wall
        );
    }
    Ok(())
}

/// The scenario's text without its `[contact]` table (and `[[contact.pairs]]`).
fn without_contact(text: &str) -> String {
    let mut out = String::new();
    let mut skipping = false;
    for line in text.lines() {
        let t = line.trim_start();
        if t.starts_with('[') {
            skipping = t.starts_with("[contact") || t.starts_with("[[contact");
        }
        if !skipping {
            out.push_str(line);
            out.push('\n');
        }
    }
    out
}

/// Per plant step [ns] of a closed-loop run of `s` (in-process, GNC included but not
/// timed), over `[from_s, to_s)`, split by whether a contact touches during the period:
/// (without contact, touching).
fn closed_loop_steps(
    s: &spacehil_config::Scenario,
    from_s: f64,
    to_s: f64,
) -> Result<(Vec<f64>, Vec<f64>)> {
    let mut plant = spacehil_plant::Plant::new(s)?;
    let mut gnc = spacehil_gnc::Gnc::new(s).map_err(|e| anyhow::anyhow!("gnc: {e}"))?;
    let mut c = spacehil_interface::Command::zero(0, plant.robot().n_joints());
    let (mut free, mut touching) = (Vec::new(), Vec::new());
    let steps = plant.steps_per_control() as f64;
    while (plant.t_ns() as f64) < to_s * 1e9 {
        let m = *plant.measurement();
        spacehil_interface::Controller::on_measurement(&mut gnc, &m, &mut c);
        let before = plant.truth().n_contacts;
        let t = Instant::now();
        plant.step(&c);
        let ns = t.elapsed().as_nanos() as f64 / steps;
        if plant.t_ns() as f64 > from_s * 1e9 {
            if before > 0 && plant.truth().n_contacts > 0 {
                touching.push(ns);
            } else if before == 0 && plant.truth().n_contacts == 0 && !plant.contact_near() {
                free.push(ns);
            }
        }
    }
    Ok((free, touching))
}

fn median(mut v: Vec<f64>) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Plant step cost with contact: the capture scenario closing in early (approach from
/// 14 s at 5 cm/s, touching from ~17 s), in closed loop, against the same scenario
/// without `[contact]`.
pub fn contact(scenario: &Path, as_json: bool) -> Result<()> {
    let base = spacehil_config::Scenario::from_file(scenario)?;
    let substeps = match &base.spec.contact {
        Some(c) => c.substeps,
        None => anyhow::bail!(
            "{}: has no [contact] table to benchmark",
            scenario.display()
        ),
    };
    let mut overrides = std::collections::BTreeMap::new();
    if base.spec.target.capture.approach.is_some() {
        use spacehil_config::Override::Float;
        overrides.insert("target.capture.approach.start_s".to_string(), Float(14.0));
        overrides.insert("target.capture.approach.speed_m_s".to_string(), Float(0.05));
    }
    let with = base.with_overrides(&overrides)?;
    let n_pairs = spacehil_plant::Plant::new(&with)?
        .contact()
        .map_or(0, |c| c.n_shape_pairs());
    let without = spacehil_config::Scenario::from_str_at(&without_contact(&with.text), &with.path)?;
    // Touching from ~17 s; the free phase is 10 s .. 14 s, the same arm motion for both.
    let (free_with, touching) = closed_loop_steps(&with, 10.0, 22.0)?;
    let (free_without, _) = closed_loop_steps(&without, 10.0, 14.0)?;
    let periods = touching.len();
    let (a, b, c) = (median(free_without), median(free_with), median(touching));
    if as_json {
        let out = json!({
            "substeps": substeps,
            "shape_pairs": n_pairs,
            "step_ns_no_contact_model": a,
            "step_ns_contact_model_apart": b,
            "step_ns_touching": c,
            "rk4_step_ns_touching": c / substeps as f64,
            "touching_periods": periods,
        });
        println!("{}", serde_json::to_string_pretty(&out)?);
    } else {
        println!(
            "plant step in closed loop, {} ({n_pairs} shape pairs checked, {substeps} RK4 sub-steps while touching), median ns:",
            scenario.display()
        );
        println!("  without a contact model            {a:>9.0}");
        println!(
            "  with it, bodies apart              {b:>9.0}   ({:.2} x)",
            b / a
        );
        println!(
            "  touching ({} control periods)      {c:>9.0}   ({:.2} x; per RK4 sub-step {:.0} ns, {:.2} x)",
            periods,
            c / a,
            c / substeps as f64,
            c / substeps as f64 / a
        );
    }
    Ok(())
}
