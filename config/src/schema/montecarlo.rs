//! `[montecarlo]`: what a campaign disperses, and how.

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
    #[serde(default)]
    pub dispersions: DispersionsSpec,
}

/// What varies; each entry is drawn independently per run (per axis or per joint where it
/// names several values). Absent entries do not vary.
#[derive(Clone, Debug, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct DispersionsSpec {
    /// Added to every initial joint position [deg, or m for prismatic joints].
    #[serde(default)]
    pub joint_positions_deg: Option<Distribution>,
    /// Added to each of the base's initial roll, pitch, yaw [deg].
    #[serde(default)]
    pub base_attitude_deg: Option<Distribution>,
    /// Added to each axis of the base's initial position [m].
    #[serde(default)]
    pub base_position_m: Option<Distribution>,
    /// Scales the magnitude of the target's body rate.
    #[serde(default)]
    pub target_rate_scale: Option<Distribution>,
    /// Tilts the target's body-rate axis by this angle [deg], about a random axis normal to it.
    #[serde(default)]
    pub target_axis_deg: Option<Distribution>,
    /// Scales every sensor's `noise_std`.
    #[serde(default)]
    pub sensor_noise_scale: Option<Distribution>,
    /// The GNC model's `gnc.mass_scale` and `gnc.inertia_scale` (model mismatch).
    #[serde(default)]
    pub gnc_mass_scale: Option<Distribution>,
    #[serde(default)]
    pub gnc_inertia_scale: Option<Distribution>,
    /// Scales the section stiffness (E and G, or `stiffness`) of every `[[flex]]` link.
    #[serde(default)]
    pub flex_stiffness_scale: Option<Distribution>,
    /// Scales the damping (`damping_ratio`, its default, or `kelvin_voigt_s`) of every
    /// `[[flex]]` link.
    #[serde(default)]
    pub flex_damping_scale: Option<Distribution>,
    /// Scales the contact stiffness `k` of `[contact]` (its law and every pair's own).
    #[serde(default)]
    pub contact_stiffness_scale: Option<Distribution>,
    /// Scales both friction coefficients of `[contact]` (its law and every pair's own).
    #[serde(default)]
    pub contact_friction_scale: Option<Distribution>,
    /// Draws the coefficient of restitution of `[contact]` (its law and every pair's own;
    /// clip it into (0, 1]).
    #[serde(default)]
    pub contact_restitution: Option<Distribution>,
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
