//! Drawing one run of a campaign: its seed and its dispersed values, as scenario overrides.
//! Every dispersion has its own random stream, derived from the campaign seed, the run
//! index and the dispersion's name, so adding one leaves the others' draws unchanged.

use std::collections::BTreeMap;

use nalgebra::{Rotation3, Unit, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde_json::{json, Value};
use spacehil_config::{DispersionsSpec, Distribution, Override, Scenario, ScenarioFile};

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

/// What a dispersion draws from: the scenario, its `[montecarlo.dispersions]`, the robot's
/// joints, and the run.
struct Ctx<'a> {
    spec: &'a ScenarioFile,
    d: &'a DispersionsSpec,
    joints: &'a [String],
    campaign_seed: u64,
    index: u64,
}

impl Ctx<'_> {
    /// The random stream of dispersion `name` in this run.
    fn rng(&self, name: &str) -> ChaCha8Rng {
        stream(self.campaign_seed, self.index, name)
    }
}

/// A dispersion: writes its overrides and what it drew into the draw (nothing when the
/// scenario does not ask for it).
type Apply = fn(&Ctx, &mut Draw);

/// Every dispersion, one entry each; a new one is one entry here and its function.
const DISPERSIONS: &[(&str, Apply)] = &[
    ("joint_positions_deg", joint_positions),
    ("base_attitude_deg", base_attitude),
    ("base_position_m", base_position),
    ("target_axis_deg + target_rate_scale", target_rate),
    ("sensor_noise_scale", sensor_noise),
    ("gnc_mass_scale, gnc_inertia_scale", gnc_model),
    ("flex_stiffness_scale", flex_stiffness),
    ("flex_damping_scale", flex_damping),
    ("contact_*", contact_law),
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
    let ctx = Ctx {
        spec,
        d: &mc.dispersions,
        joints,
        campaign_seed,
        index,
    };
    for (_, apply) in DISPERSIONS {
        apply(&ctx, &mut out);
    }
    out
}

/// Offsets of every joint's initial position [deg].
fn joint_positions(c: &Ctx, out: &mut Draw) {
    let Some(dist) = &c.d.joint_positions_deg else {
        return;
    };
    let mut rng = c.rng("joint_positions_deg");
    let mut offsets = Vec::new();
    for j in c.joints {
        let dx = draw(dist, &mut rng);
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
fn vec3(c: &Ctx, out: &mut Draw, name: &str, key: &str, base: [f64; 3], dist: &Distribution) {
    let mut rng = c.rng(name);
    let dx = [
        draw(dist, &mut rng),
        draw(dist, &mut rng),
        draw(dist, &mut rng),
    ];
    out.overrides.insert(
        key.into(),
        Override::Floats(vec![base[0] + dx[0], base[1] + dx[1], base[2] + dx[2]]),
    );
    out.drawn.insert(name.into(), json!(dx));
}

fn base_attitude(c: &Ctx, out: &mut Draw) {
    if let Some(dist) = &c.d.base_attitude_deg {
        let base = c.spec.servicer.attitude_lvlh_rpy_deg;
        vec3(
            c,
            out,
            "base_attitude_deg",
            "servicer.attitude_lvlh_rpy_deg",
            base,
            dist,
        );
    }
}

fn base_position(c: &Ctx, out: &mut Draw) {
    if let Some(dist) = &c.d.base_position_m {
        let base = c.spec.servicer.position_lvlh_m;
        vec3(
            c,
            out,
            "base_position_m",
            "servicer.position_lvlh_m",
            base,
            dist,
        );
    }
}

/// The target's rate: its axis tilted (at a uniform azimuth), then its magnitude scaled.
fn target_rate(c: &Ctx, out: &mut Draw) {
    let d = c.d;
    if d.target_rate_scale.is_none() && d.target_axis_deg.is_none() {
        return;
    }
    let mut w = Vector3::from(c.spec.target.angular_velocity_body_deg_s);
    if let Some(dist) = &d.target_axis_deg {
        let mut rng = c.rng("target_axis_deg");
        let tilt = draw(dist, &mut rng);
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
    }
    if let Some(dist) = &d.target_rate_scale {
        let mut rng = c.rng("target_rate_scale");
        let k = draw(dist, &mut rng);
        w *= k;
        out.drawn.insert("target_rate_scale".into(), json!(k));
    }
    out.overrides.insert(
        "target.angular_velocity_body_deg_s".into(),
        Override::Floats(vec![w.x, w.y, w.z]),
    );
}

/// Every sensor's noise scaled by one draw.
fn sensor_noise(c: &Ctx, out: &mut Draw) {
    let Some(dist) = &c.d.sensor_noise_scale else {
        return;
    };
    let mut rng = c.rng("sensor_noise_scale");
    let k = draw(dist, &mut rng);
    let ss = &c.spec.sensors;
    for (name, sensor) in [
        ("joint_encoders", &ss.joint_encoders),
        ("joint_rates", &ss.joint_rates),
        ("star_tracker", &ss.star_tracker),
        ("gyro", &ss.gyro),
        ("base_position", &ss.base_position),
        ("base_velocity", &ss.base_velocity),
        ("target_position", &ss.target_position),
        ("target_attitude", &ss.target_attitude),
    ] {
        if sensor.noise_std != 0.0 {
            out.overrides.insert(
                format!("sensors.{name}.noise_std"),
                Override::Float(sensor.noise_std * k),
            );
        }
    }
    out.drawn.insert("sensor_noise_scale".into(), json!(k));
}

/// The flight software's model mismatch: its masses and inertias scaled.
fn gnc_model(c: &Ctx, out: &mut Draw) {
    let d = c.d;
    for (name, key, dist) in [
        ("gnc_mass_scale", "gnc.mass_scale", &d.gnc_mass_scale),
        (
            "gnc_inertia_scale",
            "gnc.inertia_scale",
            &d.gnc_inertia_scale,
        ),
    ] {
        if let Some(dist) = dist {
            let mut rng = c.rng(name);
            let k = draw(dist, &mut rng);
            out.overrides.insert(key.into(), Override::Float(k));
            out.drawn.insert(name.into(), json!(k));
        }
    }
}

/// Every flexible link's stiffness scaled by one draw.
fn flex_stiffness(c: &Ctx, out: &mut Draw) {
    let Some(dist) = &c.d.flex_stiffness_scale else {
        return;
    };
    let mut rng = c.rng("flex_stiffness_scale");
    let k = draw(dist, &mut rng);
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

/// Every flexible link's damping scaled by one draw.
fn flex_damping(c: &Ctx, out: &mut Draw) {
    let Some(dist) = &c.d.flex_damping_scale else {
        return;
    };
    let mut rng = c.rng("flex_damping_scale");
    let k = draw(dist, &mut rng);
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

/// The contact law's stiffness and friction scaled, its restitution drawn (the
/// `[contact] law` and every pair's own value).
fn contact_law(ctx: &Ctx, out: &mut Draw) {
    let (d, spec) = (ctx.d, ctx.spec);
    if let Some(c) = &spec.contact {
        let law = &c.law;
        let laws = [
            LawDispersion {
                name: "contact_stiffness_scale",
                dist: &d.contact_stiffness_scale,
                keys: &[("stiffness", law.stiffness, |p| p.stiffness)],
                scales: true,
            },
            LawDispersion {
                name: "contact_friction_scale",
                dist: &d.contact_friction_scale,
                keys: &[
                    ("friction_static", law.friction_static, |p| {
                        p.friction_static
                    }),
                    ("friction_dynamic", law.friction_dynamic, |p| {
                        p.friction_dynamic
                    }),
                ],
                scales: true,
            },
            LawDispersion {
                name: "contact_restitution",
                dist: &d.contact_restitution,
                keys: &[("restitution", law.restitution, |p| p.restitution)],
                scales: false,
            },
        ];
        for l in laws {
            let Some(dist) = l.dist else { continue };
            let mut rng = ctx.rng(l.name);
            let k = draw(dist, &mut rng);
            // A scale multiplies each value; a drawn value replaces it.
            let value = |v: f64| if l.scales { v * k } else { k };
            for &(key, v, own) in l.keys {
                out.overrides
                    .insert(format!("contact.law.{key}"), Override::Float(value(v)));
                for (i, p) in c.pairs.iter().enumerate() {
                    if let Some(v) = own(p) {
                        out.overrides.insert(
                            format!("contact.pairs[{i}].{key}"),
                            Override::Float(value(v)),
                        );
                    }
                }
            }
            out.drawn.insert(l.name.into(), json!(k));
        }
    }
}

/// A dispersion of the contact law: the keys it sets (`[contact] law` value, and a
/// pair's own value), scaled (`scales`) or replaced by the draw.
struct LawDispersion<'a> {
    name: &'static str,
    dist: &'a Option<spacehil_config::Distribution>,
    keys: &'a [(&'static str, f64, PairValue)],
    scales: bool,
}

/// A pair's own value of a law key.
type PairValue = fn(&spacehil_config::ContactPairSpec) -> Option<f64>;
