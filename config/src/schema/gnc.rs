//! `[gnc]`: our flight software's modes, gains and model mismatch.

use std::collections::BTreeMap;

use serde::Deserialize;

use super::one;

/// How the base is controlled.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum BaseMode {
    /// Base wrench actuated: the base holds its initial attitude and follows the capture
    /// point's translation (the arm's reach stays what it was when tracking began).
    #[default]
    Flying,
    /// No base actuation; the arm moves through the generalized Jacobian.
    FreeFloating,
}

/// What the flight software tracks.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum TaskMode {
    /// Motion synchronization with the capture point (the mission).
    #[default]
    MotionSync,
    /// Hold `joint_target` in joint space (for checks of the control law).
    Joint,
}

/// The flight software's parameters.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct GncSpec {
    /// The flight software's own robot model (default: the plant's), relative to the scenario.
    #[serde(default)]
    pub robot: Option<String>,
    /// Model mismatch: scale of every link mass and of every link inertia in that model.
    #[serde(default = "one")]
    pub mass_scale: f64,
    #[serde(default = "one")]
    pub inertia_scale: f64,
    #[serde(default)]
    pub base: BaseMode,
    #[serde(default)]
    pub task: TaskMode,
    /// Task-space (end-effector) bandwidth [Hz] and damping ratio.
    #[serde(default = "default_task_bw")]
    pub task_bandwidth_hz: f64,
    #[serde(default = "one")]
    pub damping_ratio: f64,
    /// Base pose hold bandwidth [Hz] (flying base).
    #[serde(default = "default_base_bw")]
    pub base_bandwidth_hz: f64,
    /// Null-space posture bandwidth [Hz].
    #[serde(default = "default_null_bw")]
    pub null_bandwidth_hz: f64,
    /// Joint-space bandwidth [Hz] (task = "joint").
    #[serde(default = "default_task_bw")]
    pub joint_bandwidth_hz: f64,
    /// Damped least squares damping [m or rad].
    #[serde(default = "default_dls")]
    pub dls_damping: f64,
    /// Approach: the position and attitude errors fed to the task law are clipped to
    /// these, which bounds approach speed and effort.
    #[serde(default = "default_max_pos")]
    pub max_position_error_m: f64,
    #[serde(default = "default_max_att")]
    pub max_attitude_error_deg: f64,
    /// The task acceleration fades in over this time once the target is tracked [s].
    #[serde(default = "default_ramp")]
    pub approach_ramp_s: f64,
    /// Joint targets by name [deg or m] (task = "joint"); missing joints hold.
    #[serde(default)]
    pub joint_target: BTreeMap<String, f64>,
    /// Target attitude filter: measurement noise [rad] and rate random walk [rad/s^1.5].
    #[serde(default = "default_kf_meas")]
    pub target_attitude_noise_rad: f64,
    #[serde(default = "default_kf_q")]
    pub target_rate_process_noise: f64,
}

impl Default for GncSpec {
    fn default() -> Self {
        toml::from_str("").expect("all fields have defaults")
    }
}

fn default_task_bw() -> f64 {
    0.5
}

fn default_base_bw() -> f64 {
    0.2
}

fn default_null_bw() -> f64 {
    0.5
}

fn default_dls() -> f64 {
    0.02
}

fn default_max_pos() -> f64 {
    0.05
}

fn default_max_att() -> f64 {
    4.0
}

fn default_ramp() -> f64 {
    5.0
}

fn default_kf_meas() -> f64 {
    2e-3
}

fn default_kf_q() -> f64 {
    1e-4
}
