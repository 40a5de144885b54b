//! `spacehil bench`: the dynamics, the plant step, the lockstep loop, the recorder and
//! contact, each reported as ratios side by side in one run. Shared helpers here.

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

mod algorithms;
mod contact;
mod lockstep;
mod recorder;

pub use algorithms::{dynamics, plant};
pub use contact::contact;
pub use lockstep::bridge;
pub use recorder::recorder;

fn percentile(sorted: &[f64], p: f64) -> f64 {
    sorted[((sorted.len() - 1) as f64 * p).round() as usize]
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

/// `text` with its `[contact]` table set to the point model (one point per pair).
fn with_point_model(text: &str) -> String {
    let mut out = String::new();
    let mut in_contact = false;
    for line in text.lines() {
        let t = line.trim_start();
        if t.starts_with('[') {
            in_contact = t.starts_with("[contact]");
        }
        if in_contact && t.starts_with("model") {
            continue;
        }
        out.push_str(line);
        out.push('\n');
        if t.starts_with("[contact]") {
            out.push_str("model = \"point\"\n");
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
