//! `spacehil bench dynamics` and `bench plant`: nanoseconds per call of the dynamics
//! algorithms, and per plant step.

use super::*;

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
    let (clean_ns, faulted_ns) = periods_with_and_without_faults(&s, repeats)?;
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
            "control_period_clean_ns": clean_ns,
            "control_period_ten_faults_ns": faulted_ns,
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
        let (fixed, period_steps) = match plant.adaptive_name() {
            Some(name) => (" of RK4 (its fixed path)", format!("{name}'s steps")),
            None => ("", format!("{} steps", plant.steps_per_control())),
        };
        println!("  one plant step{fixed}   {step_ns:>9.0} ns (median of {repeats})");
        println!("  one control period ({period_steps}, sensors, truth) {period_ns:>9.0} ns");
        println!(
            "  one control period, with ten sensor faults active {faulted_ns:>9.0} ns against {clean_ns:.0} ns without ({:.3}x, medians, alternated)",
            faulted_ns / clean_ns
        );
        println!("  one GNC cycle (navigation, guidance, control) {gnc_ns:>9.0} ns (median)");
        println!(
            "  per dt of simulated time in closed loop (20 s of the run) {closed_loop_step_ns:>9.0} ns (mean)"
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

/// Ten sensor faults of every kind, active from tick 0 to the end.
fn ten_faults() -> Vec<spacehil_config::FaultSpec> {
    use spacehil_config::{FaultKind as K, FaultSpec};
    let f = |target, kind| FaultSpec::starting_at(target, kind, 0);
    vec![
        f("gyro", K::Stuck),
        f("joint_encoders[2]", K::Off),
        f("joint_rates", K::Garbage),
        FaultSpec {
            value: Some(0.1),
            ..f("base_position", K::Bias)
        },
        FaultSpec {
            factor: Some(2.0),
            ..f("joint_torques", K::Scale)
        },
        FaultSpec {
            std: Some(0.01),
            ..f("base_velocity", K::Noise)
        },
        FaultSpec {
            rate_hz: Some(2.0),
            ..f("star_tracker", K::Slow)
        },
        FaultSpec {
            ticks: Some(7),
            ..f("target_position", K::Delayed)
        },
        FaultSpec {
            probability: Some(0.3),
            ..f("target_attitude", K::Intermittent)
        },
        FaultSpec {
            value: Some(0.01),
            ..f("joint_encoders[5]", K::Bias)
        },
    ]
}

/// The median wall time of a control period [ns] of the scenario as it is and with
/// [`ten_faults`] in place of its own, the two timed in alternation.
fn periods_with_and_without_faults(
    s: &spacehil_config::Scenario,
    repeats: usize,
) -> Result<(f64, f64)> {
    let mut faulted = s.clone();
    faulted.spec.faults = ten_faults();
    let mut clean = s.clone();
    clean.spec.faults.clear();
    let mut plants = [
        spacehil_plant::Plant::new(&clean)?,
        spacehil_plant::Plant::new(&faulted)?,
    ];
    let cmd = spacehil_interface::Command::zero(0, plants[0].robot().n_joints());
    let mut times = [Vec::new(), Vec::new()];
    for _ in 0..repeats.max(1) {
        for (p, t) in plants.iter_mut().zip(&mut times) {
            let start = Instant::now();
            for _ in 0..20 {
                p.step(&cmd);
            }
            t.push(start.elapsed().as_nanos() as f64 / 20.0);
        }
    }
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    Ok((median(&mut times[0]), median(&mut times[1])))
}
