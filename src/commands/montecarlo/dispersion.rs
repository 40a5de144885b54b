//! Drawing one run of a campaign: its seed and its dispersed values, as scenario overrides.
//! Every dispersion has its own random stream, derived from the campaign seed, the run
//! index and the dispersion's name, so adding one leaves the others' draws unchanged.

use std::collections::BTreeMap;

use nalgebra::{Rotation3, Unit, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde_json::{json, Value};
use spacehil_config::{Distribution, Override, Scenario};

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

/// Draws run `index` of the campaign on `s` (whose robot has `joints`, in order).
pub fn draw_run(s: &Scenario, joints: &[String], campaign_seed: u64, index: u64) -> Draw {
    let mut o: BTreeMap<String, Override> = BTreeMap::new();
    let mut drawn: BTreeMap<String, Value> = BTreeMap::new();
    let seed = run_seed(campaign_seed, index);
    o.insert("run.seed".into(), Override::Integer(seed as i64 & i64::MAX));
    let seed = seed & i64::MAX as u64;
    let spec = &s.spec;
    let Some(mc) = &spec.montecarlo else {
        return Draw {
            index,
            seed,
            overrides: o,
            drawn,
        };
    };
    let d = &mc.dispersions;
    if let Some(dist) = &d.joint_positions_deg {
        let mut rng = stream(campaign_seed, index, "joint_positions_deg");
        let mut offsets = Vec::new();
        for j in joints {
            let dx = draw(dist, &mut rng);
            let base = spec.servicer.joint_positions.get(j).copied().unwrap_or(0.0);
            o.insert(
                format!("servicer.joint_positions.{j}"),
                Override::Float(base + dx),
            );
            offsets.push(dx);
        }
        drawn.insert("joint_positions_deg".into(), json!(offsets));
    }
    let mut vec3 = |name: &str, key: &str, base: [f64; 3], dist: &Distribution| {
        let mut rng = stream(campaign_seed, index, name);
        let dx = [
            draw(dist, &mut rng),
            draw(dist, &mut rng),
            draw(dist, &mut rng),
        ];
        o.insert(
            key.into(),
            Override::Floats(vec![base[0] + dx[0], base[1] + dx[1], base[2] + dx[2]]),
        );
        drawn.insert(name.into(), json!(dx));
    };
    if let Some(dist) = &d.base_attitude_deg {
        vec3(
            "base_attitude_deg",
            "servicer.attitude_lvlh_rpy_deg",
            spec.servicer.attitude_lvlh_rpy_deg,
            dist,
        );
    }
    if let Some(dist) = &d.base_position_m {
        vec3(
            "base_position_m",
            "servicer.position_lvlh_m",
            spec.servicer.position_lvlh_m,
            dist,
        );
    }
    if d.target_rate_scale.is_some() || d.target_axis_deg.is_some() {
        let mut w = Vector3::from(spec.target.angular_velocity_body_deg_s);
        if let Some(dist) = &d.target_axis_deg {
            let mut rng = stream(campaign_seed, index, "target_axis_deg");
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
            drawn.insert("target_axis_deg".into(), json!(tilt));
            drawn.insert("target_axis_azimuth_rad".into(), json!(azimuth));
        }
        if let Some(dist) = &d.target_rate_scale {
            let mut rng = stream(campaign_seed, index, "target_rate_scale");
            let k = draw(dist, &mut rng);
            w *= k;
            drawn.insert("target_rate_scale".into(), json!(k));
        }
        o.insert(
            "target.angular_velocity_body_deg_s".into(),
            Override::Floats(vec![w.x, w.y, w.z]),
        );
    }
    if let Some(dist) = &d.sensor_noise_scale {
        let mut rng = stream(campaign_seed, index, "sensor_noise_scale");
        let k = draw(dist, &mut rng);
        let ss = &spec.sensors;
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
                o.insert(
                    format!("sensors.{name}.noise_std"),
                    Override::Float(sensor.noise_std * k),
                );
            }
        }
        drawn.insert("sensor_noise_scale".into(), json!(k));
    }
    for (name, key, dist) in [
        ("gnc_mass_scale", "gnc.mass_scale", &d.gnc_mass_scale),
        (
            "gnc_inertia_scale",
            "gnc.inertia_scale",
            &d.gnc_inertia_scale,
        ),
    ] {
        if let Some(dist) = dist {
            let mut rng = stream(campaign_seed, index, name);
            let k = draw(dist, &mut rng);
            o.insert(key.into(), Override::Float(k));
            drawn.insert(name.into(), json!(k));
        }
    }
    if let Some(dist) = &d.flex_stiffness_scale {
        let mut rng = stream(campaign_seed, index, "flex_stiffness_scale");
        let k = draw(dist, &mut rng);
        for (i, f) in spec.flex.iter().enumerate() {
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
        drawn.insert("flex_stiffness_scale".into(), json!(k));
    }
    if let Some(dist) = &d.flex_damping_scale {
        let mut rng = stream(campaign_seed, index, "flex_damping_scale");
        let k = draw(dist, &mut rng);
        for (i, f) in spec.flex.iter().enumerate() {
            let (key, v) = match (f.kelvin_voigt_s, f.damping_ratio) {
                (Some(beta), _) => ("kelvin_voigt_s", beta),
                (None, ratio) => (
                    "damping_ratio",
                    ratio.unwrap_or(spacehil_plant::flex::DEFAULT_DAMPING_RATIO),
                ),
            };
            o.insert(format!("flex[{i}].{key}"), Override::Float(v * k));
        }
        drawn.insert("flex_damping_scale".into(), json!(k));
    }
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
            let mut rng = stream(campaign_seed, index, l.name);
            let k = draw(dist, &mut rng);
            // A scale multiplies each value; a drawn value replaces it.
            let value = |v: f64| if l.scales { v * k } else { k };
            for &(key, v, own) in l.keys {
                o.insert(format!("contact.law.{key}"), Override::Float(value(v)));
                for (i, p) in c.pairs.iter().enumerate() {
                    if let Some(v) = own(p) {
                        o.insert(
                            format!("contact.pairs[{i}].{key}"),
                            Override::Float(value(v)),
                        );
                    }
                }
            }
            drawn.insert(l.name.into(), json!(k));
        }
    }
    Draw {
        index,
        seed,
        overrides: o,
        drawn,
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
