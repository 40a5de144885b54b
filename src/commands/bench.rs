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
    let n = plant.model().n_joints();
    let cmd = spacehil_bridge::msg::Command::zero(0, n);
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
    if as_json {
        let out = json!({
            "robot": plant.model().name(),
            "n_dof": plant.model().n_dof(),
            "dt_ns": s.spec.run.dt_ns,
            "repeats": repeats,
            "step_ns": step_ns,
            "control_period_wall_ns": period_ns,
        });
        println!("{}", serde_json::to_string_pretty(&out)?);
    } else {
        println!(
            "{} ({} DOF) + target + orbit, RK4 at dt = {} ns:",
            plant.model().name(),
            plant.model().n_dof(),
            s.spec.run.dt_ns
        );
        println!("  one plant step                {step_ns:>9.0} ns (median of {repeats})");
        println!(
            "  one control period ({} steps, sensors, truth) {period_ns:>9.0} ns",
            plant.steps_per_control()
        );
    }
    Ok(())
}
