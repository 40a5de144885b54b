//! Drawing one run of a campaign: its seed and its dispersed values, as scenario overrides.
//! Every dispersion has its own random stream, derived from the campaign seed, the run
//! index and the dispersion's name, so adding one leaves the others' draws unchanged.

use std::collections::BTreeMap;

use nalgebra::{Rotation3, Unit, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde_json::{json, Value};
use spacehil_config::{
    ContactLaw, ContactPairSpec, Distribution, Override, Scenario, ScenarioFile,
};

use spacehil_plant::rng::splitmix64 as mix;

fn stream(campaign_seed: u64, index: u64, name: &str) -> ChaCha8Rng {
    let mut h = mix(campaign_seed ^ mix(index));
    for b in name.bytes() {
        h = mix(h ^ b as u64);
    }
    ChaCha8Rng::seed_from_u64(h)
}

/// The seed of run `index` of a campaign.
pub fn run_seed(campaign_seed: u64, index: u64) -> u64 {
    mix(mix(campaign_seed) ^ index.wrapping_mul(0xD6E8_FEB8_6659_FD93))
}

fn draw(d: &Distribution, rng: &mut ChaCha8Rng) -> f64 {
    let x = match (d.uniform, d.normal) {
        (Some([lo, hi]), _) => lo + (hi - lo) * rng.random::<f64>(),
        (None, Some([mean, std])) => {
            // Box-Muller, from two uniforms in (0, 1].
            let u1 = 1.0 - rng.random::<f64>();
            let u2 = rng.random::<f64>();
            mean + std * (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
        }
        _ => 0.0, // refused when the scenario was read
    };
    match d.clip {
        Some([lo, hi]) => x.clamp(lo, hi),
        None => x,
    }
}

/// One run's draw: the overrides that make its scenario, and what was drawn.
pub struct Draw {
    pub index: u64,
    pub seed: u64,
    pub overrides: BTreeMap<String, Override>,
    pub drawn: BTreeMap<String, Value>,
}

impl Draw {
    pub fn to_json(&self) -> Value {
        json!({"index": self.index, "seed": self.seed, "overrides": self.overrides, "drawn": self.drawn})
    }
}

/// What a dispersion draws from: the scenario, the robot's joints, and the run.
struct Ctx<'a> {
    spec: &'a ScenarioFile,
    joints: &'a [String],
}

/// How a dispersion applies a draw (`dist` is its distribution, `rng` its stream).
type Apply = fn(c: &Ctx, dist: &Distribution, rng: &mut ChaCha8Rng, out: &mut Draw);

/// How each dispersion of `spacehil_config::DISPERSIONS` (the names and what they vary)
/// applies, in the order they are applied; a new one is an entry there, one here and its
/// function.
const APPLY: &[(&str, Apply)] = &[
    ("joint_positions_deg", joint_positions),
    ("base_attitude_deg", base_attitude),
    ("base_position_m", base_position),
    ("target_axis_deg", target_axis),
    ("target_rate_scale", target_rate_scale),
    ("target_inertia_scale", target_inertia_scale),
    ("orbit_eccentricity", orbit_eccentricity),
    ("sensor_noise_scale", sensor_noise),
    ("gnc_mass_scale", gnc_mass_scale),
    ("gnc_inertia_scale", gnc_inertia_scale),
    ("flex_stiffness_scale", flex_stiffness),
    ("flex_damping_scale", flex_damping),
    ("contact_stiffness_scale", contact_stiffness),
    ("contact_friction_scale", contact_friction),
    ("contact_restitution", contact_restitution),
];

/// Draws run `index` of the campaign on `s` (whose robot has `joints`, in order).
pub fn draw_run(s: &Scenario, joints: &[String], campaign_seed: u64, index: u64) -> Draw {
    let seed = run_seed(campaign_seed, index);
    let mut out = Draw {
        index,
        seed: seed & i64::MAX as u64,
        overrides: BTreeMap::new(),
        drawn: BTreeMap::new(),
    };
    out.overrides
        .insert("run.seed".into(), Override::Integer(seed as i64 & i64::MAX));
    let spec = &s.spec;
    let Some(mc) = &spec.montecarlo else {
        return out;
    };
    let ctx = Ctx { spec, joints };
    for (name, apply) in APPLY {
        if let Some(dist) = mc.dispersions.get(*name) {
            let mut rng = stream(campaign_seed, index, name);
            apply(&ctx, dist, &mut rng, &mut out);
        }
    }
    out
}

/// The value at override `key` so far (a dispersion earlier in the table may have set it),
/// else `base`.
fn current3(out: &Draw, key: &str, base: [f64; 3]) -> [f64; 3] {
    match out.overrides.get(key) {
        Some(Override::Floats(v)) if v.len() == 3 => [v[0], v[1], v[2]],
        _ => base,
    }
}

fn joint_positions(c: &Ctx, dist: &Distribution, rng: &mut ChaCha8Rng, out: &mut Draw) {
    let mut offsets = Vec::new();
    for j in c.joints {
        let dx = draw(dist, rng);
        let base = c
            .spec
            .servicer
            .joint_positions
            .get(j)
            .copied()
            .unwrap_or(0.0);
        out.overrides.insert(
            format!("servicer.joint_positions.{j}"),
            Override::Float(base + dx),
        );
        offsets.push(dx);
    }
    out.drawn
        .insert("joint_positions_deg".into(), json!(offsets));
}

/// Offsets of a 3-vector at `key`, one draw per component.
fn vec3(
    rng: &mut ChaCha8Rng,
    out: &mut Draw,
    name: &str,
    key: &str,
    base: [f64; 3],
    dist: &Distribution,
) {
    let dx = [draw(dist, rng), draw(dist, rng), draw(dist, rng)];
    out.overrides.insert(
        key.into(),
        Override::Floats(vec![base[0] + dx[0], base[1] + dx[1], base[2] + dx[2]]),
    );
    out.drawn.insert(name.into(), json!(dx));
}

fn base_attitude(c: &Ctx, dist: &Distribution, rng: &mut ChaCha8Rng, out: &mut Draw) {
    let base = c.spec.servicer.attitude_lvlh_rpy_deg;
    vec3(
        rng,
        out,
        "base_attitude_deg",
        "servicer.attitude_lvlh_rpy_deg",
        base,
        dist,
    );
}

fn base_position(c: &Ctx, dist: &Distribution, rng: &mut ChaCha8Rng, out: &mut Draw) {
    let base = c.spec.servicer.position_lvlh_m;
    vec3(
        rng,
        out,
        "base_position_m",
        "servicer.position_lvlh_m",
        base,
        dist,
    );
}

const TARGET_RATE: &str = "target.angular_velocity_body_deg_s";

/// The target's rate axis tilted by the draw, at a uniform azimuth about it.
fn target_axis(c: &Ctx, dist: &Distribution, rng: &mut ChaCha8Rng, out: &mut Draw) {
    let mut w = Vector3::from(current3(
        out,
        TARGET_RATE,
        c.spec.target.angular_velocity_body_deg_s,
    ));
    let tilt = draw(dist, rng);
    let azimuth = std::f64::consts::TAU * rng.random::<f64>();
    if w.norm() > 0.0 {
        // A unit axis normal to w, at `azimuth` around it.
        let a = w.normalize();
        let helper = if a.x.abs() < 0.9 {
            Vector3::x()
        } else {
            Vector3::y()
        };
        let e1 = a.cross(&helper).normalize();
        let e2 = a.cross(&e1);
        let axis = Unit::new_normalize(e1 * azimuth.cos() + e2 * azimuth.sin());
        w = Rotation3::from_axis_angle(&axis, tilt.to_radians()) * w;
    }
    out.drawn.insert("target_axis_deg".into(), json!(tilt));
    out.drawn
        .insert("target_axis_azimuth_rad".into(), json!(azimuth));
    out.overrides
        .insert(TARGET_RATE.into(), Override::Floats(vec![w.x, w.y, w.z]));
}

/// The target's rate (after any tilt) scaled by the draw.
fn target_rate_scale(c: &Ctx, dist: &Distribution, rng: &mut ChaCha8Rng, out: &mut Draw) {
    let mut w = Vector3::from(current3(
        out,
        TARGET_RATE,
        c.spec.target.angular_velocity_body_deg_s,
    ));
    let k = draw(dist, rng);
    w *= k;
    out.drawn.insert("target_rate_scale".into(), json!(k));
    out.overrides
        .insert(TARGET_RATE.into(), Override::Floats(vec![w.x, w.y, w.z]));
}

fn target_inertia_scale(c: &Ctx, dist: &Distribution, rng: &mut ChaCha8Rng, out: &mut Draw) {
    let k = draw(dist, rng);
    let i = c.spec.target.principal_inertia_kg_m2();
    out.overrides.insert(
        "target.inertia_kg_m2".into(),
        Override::Floats(vec![i[0] * k, i[1] * k, i[2] * k]),
    );
    out.drawn.insert("target_inertia_scale".into(), json!(k));
}

fn orbit_eccentricity(_: &Ctx, dist: &Distribution, rng: &mut ChaCha8Rng, out: &mut Draw) {
    let e = draw(dist, rng);
    out.overrides
        .insert("orbit.eccentricity".into(), Override::Float(e));
    out.drawn.insert("orbit_eccentricity".into(), json!(e));
}

fn sensor_noise(c: &Ctx, dist: &Distribution, rng: &mut ChaCha8Rng, out: &mut Draw) {
    let k = draw(dist, rng);
    let ss = &c.spec.sensors;
    for (name, sensor) in ss.each() {
        if sensor.noise_std != 0.0 {
            out.overrides.insert(
                format!("sensors.{name}.noise_std"),
                Override::Float(sensor.noise_std * k),
            );
        }
    }
    out.drawn.insert("sensor_noise_scale".into(), json!(k));
}

fn gnc_mass_scale(_: &Ctx, dist: &Distribution, rng: &mut ChaCha8Rng, out: &mut Draw) {
    let k = draw(dist, rng);
    out.overrides
        .insert("gnc.mass_scale".into(), Override::Float(k));
    out.drawn.insert("gnc_mass_scale".into(), json!(k));
}

fn gnc_inertia_scale(_: &Ctx, dist: &Distribution, rng: &mut ChaCha8Rng, out: &mut Draw) {
    let k = draw(dist, rng);
    out.overrides
        .insert("gnc.inertia_scale".into(), Override::Float(k));
    out.drawn.insert("gnc_inertia_scale".into(), json!(k));
}

fn flex_stiffness(c: &Ctx, dist: &Distribution, rng: &mut ChaCha8Rng, out: &mut Draw) {
    let k = draw(dist, rng);
    let o = &mut out.overrides;
    for (i, f) in c.spec.flex.iter().enumerate() {
        let mut scale = |key: &str, v: f64| {
            o.insert(format!("flex[{i}].{key}"), Override::Float(v * k));
        };
        match &f.stiffness {
            Some(st) => {
                scale("stiffness.ea_n", st.ea_n);
                scale("stiffness.ei_x_n_m2", st.ei_x_n_m2);
                scale("stiffness.ei_y_n_m2", st.ei_y_n_m2);
                scale("stiffness.gj_n_m2", st.gj_n_m2);
            }
            None => {
                // With a Poisson ratio, G follows E.
                if let Some(e) = f.youngs_modulus_pa {
                    scale("youngs_modulus_pa", e);
                }
                if let Some(g) = f.shear_modulus_pa {
                    scale("shear_modulus_pa", g);
                }
            }
        }
    }
    out.drawn.insert("flex_stiffness_scale".into(), json!(k));
}

fn flex_damping(c: &Ctx, dist: &Distribution, rng: &mut ChaCha8Rng, out: &mut Draw) {
    let k = draw(dist, rng);
    for (i, f) in c.spec.flex.iter().enumerate() {
        let (key, v) = match (f.kelvin_voigt_s, f.damping_ratio) {
            (Some(beta), _) => ("kelvin_voigt_s", beta),
            (None, ratio) => (
                "damping_ratio",
                ratio.unwrap_or(spacehil_plant::flex::DEFAULT_DAMPING_RATIO),
            ),
        };
        out.overrides
            .insert(format!("flex[{i}].{key}"), Override::Float(v * k));
    }
    out.drawn.insert("flex_damping_scale".into(), json!(k));
}

/// A pair's own value of a contact-law key.
type PairValue = fn(&ContactPairSpec) -> Option<f64>;

/// A contact-law key: its name, its `[contact] law` value and a pair's own value.
type LawKey = (&'static str, fn(&ContactLaw) -> f64, PairValue);

/// The contact law's `keys` (`[contact] law` values, and each pair's own), scaled by the
/// draw (`scales`) or replaced by it.
fn contact_keys(
    c: &Ctx,
    name: &str,
    keys: &[LawKey],
    scales: bool,
    dist: &Distribution,
    rng: &mut ChaCha8Rng,
    out: &mut Draw,
) {
    let Some(contact) = &c.spec.contact else {
        return;
    };
    let k = draw(dist, rng);
    let value = |v: f64| if scales { v * k } else { k };
    for &(key, law, own) in keys {
        out.overrides.insert(
            format!("contact.law.{key}"),
            Override::Float(value(law(&contact.law))),
        );
        for (i, p) in contact.pairs.iter().enumerate() {
            if let Some(v) = own(p) {
                out.overrides.insert(
                    format!("contact.pairs[{i}].{key}"),
                    Override::Float(value(v)),
                );
            }
        }
    }
    out.drawn.insert(name.into(), json!(k));
}

fn contact_stiffness(c: &Ctx, dist: &Distribution, rng: &mut ChaCha8Rng, out: &mut Draw) {
    let keys: &[LawKey] = &[("stiffness", |l| l.stiffness, |p| p.stiffness)];
    contact_keys(c, "contact_stiffness_scale", keys, true, dist, rng, out);
}

fn contact_friction(c: &Ctx, dist: &Distribution, rng: &mut ChaCha8Rng, out: &mut Draw) {
    let keys: &[LawKey] = &[
        (
            "friction_static",
            |l| l.friction_static,
            |p| p.friction_static,
        ),
        (
            "friction_dynamic",
            |l| l.friction_dynamic,
            |p| p.friction_dynamic,
        ),
    ];
    contact_keys(c, "contact_friction_scale", keys, true, dist, rng, out);
}

fn contact_restitution(c: &Ctx, dist: &Distribution, rng: &mut ChaCha8Rng, out: &mut Draw) {
    let keys: &[LawKey] = &[("restitution", |l| l.restitution, |p| p.restitution)];
    contact_keys(c, "contact_restitution", keys, false, dist, rng, out);
}

#[cfg(test)]
mod tests {
    use super::APPLY;

    /// Every dispersion the scenario may name is applied, and nothing else is.
    #[test]
    fn every_dispersion_config_knows_is_applied_in_its_order() {
        let names: Vec<&str> = spacehil_config::DISPERSIONS
            .iter()
            .map(|d| d.name)
            .collect();
        let applied: Vec<&str> = APPLY.iter().map(|(n, _)| *n).collect();
        assert_eq!(names, applied);
    }
}
