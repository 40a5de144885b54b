//! `[montecarlo]`: what a campaign disperses, and how.

use std::collections::BTreeMap;

use serde::Deserialize;

/// A campaign: how many runs by default, and what varies from run to run.
#[derive(Clone, Debug, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct MonteCarloSpec {
    /// Runs when `--runs` is not given.
    #[serde(default)]
    pub runs: Option<u64>,
    /// Campaign seed when `--seed` is not given (default: `run.seed`).
    #[serde(default)]
    pub seed: Option<u64>,
    /// What varies, by dispersion name (the campaign's table lists them and what each
    /// varies); each is drawn independently per run, from its own random stream.
    #[serde(default)]
    pub dispersions: BTreeMap<String, Distribution>,
}

/// A distribution: `{ uniform = [lo, hi] }` or `{ normal = [mean, std] }`, optionally
/// `clip = [lo, hi]`.
#[derive(Clone, Debug, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Distribution {
    #[serde(default)]
    pub uniform: Option<[f64; 2]>,
    #[serde(default)]
    pub normal: Option<[f64; 2]>,
    #[serde(default)]
    pub clip: Option<[f64; 2]>,
}

/// A dispersion a campaign can apply: its name in `[montecarlo.dispersions]` and what it
/// varies. The campaign applies each (a test checks it knows every one).
#[derive(Clone, Copy, Debug)]
pub struct DispersionKind {
    pub name: &'static str,
    pub varies: &'static str,
}

/// Every dispersion, in the order a campaign applies them.
pub const DISPERSIONS: &[DispersionKind] = &[
    DispersionKind {
        name: "joint_positions_deg",
        varies: "added to every initial joint position [deg, or m for prismatic joints]",
    },
    DispersionKind {
        name: "base_attitude_deg",
        varies: "added to each of the base's initial roll, pitch, yaw [deg]",
    },
    DispersionKind {
        name: "base_position_m",
        varies: "added to each axis of the base's initial position [m]",
    },
    DispersionKind {
        name: "target_axis_deg",
        varies: "tilts the target's body-rate axis by this angle [deg], about a random axis normal to it",
    },
    DispersionKind {
        name: "target_rate_scale",
        varies: "scales the magnitude of the target's body rate",
    },
    DispersionKind {
        name: "target_inertia_scale",
        varies: "scales the target's principal inertia (inertia_kg_m2, or its cylinder's)",
    },
    DispersionKind {
        name: "orbit_eccentricity",
        varies: "the reference orbit's eccentricity (clip it into [0, 1))",
    },
    DispersionKind {
        name: "sensor_noise_scale",
        varies: "scales every sensor's noise_std",
    },
    DispersionKind {
        name: "gnc_mass_scale",
        varies: "the flight software model's gnc.mass_scale (model mismatch)",
    },
    DispersionKind {
        name: "gnc_inertia_scale",
        varies: "the flight software model's gnc.inertia_scale (model mismatch)",
    },
    DispersionKind {
        name: "flex_stiffness_scale",
        varies: "scales the section stiffness (E and G, or stiffness) of every [[flex]] link",
    },
    DispersionKind {
        name: "flex_damping_scale",
        varies: "scales the damping (damping_ratio, its default, or kelvin_voigt_s) of every [[flex]] link",
    },
    DispersionKind {
        name: "contact_stiffness_scale",
        varies: "scales the contact stiffness k of [contact] (its law and every pair's own)",
    },
    DispersionKind {
        name: "contact_friction_scale",
        varies: "scales both friction coefficients of [contact] (its law and every pair's own)",
    },
    DispersionKind {
        name: "contact_restitution",
        varies: "draws the coefficient of restitution of [contact] (its law and every pair's own; clip it into (0, 1])",
    },
];
