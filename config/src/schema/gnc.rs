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
    /// The capture phase after synchronization (`[gnc.grasp]`): close the fingers, detect
    /// the grasp, detumble the stack. None: synchronize only.
    #[serde(default)]
    pub grasp: Option<GraspSpec>,
}

/// The capture phase: once the approach has ended and the estimated end-effector error
/// stays within `close_within_m` and `close_within_deg` for `close_dwell_s`, the fingers
/// close at `close_speed_m_s` with at most `force_n` each; the grasp is detected when every
/// finger has stopped (encoder rate below `detect_speed_m_s`) short of `min_position_m`
/// with its effort (joint torque sensor) at `detect_effort_fraction` of `force_n` or more,
/// for `detect_dwell_s` (a finger closing below `min_position_m`, before or after, misses
/// or loses the grasp: the fingers open). Then the arm holds its joints compliantly (joint PD without the
/// model, which knows nothing of the target now attached) and the base damps the stack's
/// rotation and translation within `detumble_torque_nm` and `detumble_force_n`, its gain
/// from the combined inertia the flight software estimates (its own model plus the
/// target's nominal mass and inertia where it sees the target).
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct GraspSpec {
    /// The finger joints: prismatic, closing as their position decreases.
    pub fingers: Vec<String>,
    /// Finger position held open until closing [m].
    pub open_m: f64,
    #[serde(default = "default_close_speed")]
    pub close_speed_m_s: f64,
    /// Squeeze force limit of each finger [N].
    pub force_n: f64,
    /// Finger position loop bandwidth [Hz] (gains from each finger's mass in the model).
    #[serde(default = "default_finger_bw")]
    pub finger_bandwidth_hz: f64,
    #[serde(default = "default_close_within_m")]
    pub close_within_m: f64,
    #[serde(default = "default_close_within_deg")]
    pub close_within_deg: f64,
    #[serde(default = "one")]
    pub close_dwell_s: f64,
    #[serde(default = "default_detect_speed")]
    pub detect_speed_m_s: f64,
    #[serde(default = "default_detect_dwell")]
    pub detect_dwell_s: f64,
    #[serde(default = "default_detect_fraction")]
    pub detect_effort_fraction: f64,
    /// A finger closing below this found nothing: the grasp is missed, the fingers open.
    #[serde(default = "default_min_position")]
    pub min_position_m: f64,
    /// Arm joints after the grasp: stiffness [N m/rad] about the joint positions at the
    /// grasp and damping [N m s/rad], within `hold_torque_nm`: the relative motion of
    /// target and servicer at the grasp is braked with at most this torque per joint, below
    /// what the grasp can carry.
    #[serde(default)]
    pub hold_stiffness_nm_rad: f64,
    #[serde(default = "default_hold_damping")]
    pub hold_damping_nm_s_rad: f64,
    #[serde(default = "default_hold_torque")]
    pub hold_torque_nm: f64,
    /// Detumble: the stack's rate damped at this bandwidth [Hz], within these limits.
    #[serde(default = "default_detumble_bw")]
    pub detumble_bandwidth_hz: f64,
    #[serde(default = "default_detumble_torque")]
    pub detumble_torque_nm: f64,
    #[serde(default = "default_detumble_force")]
    pub detumble_force_n: f64,
}

fn default_close_speed() -> f64 {
    0.01
}

fn default_finger_bw() -> f64 {
    5.0
}

fn default_close_within_m() -> f64 {
    0.01
}

fn default_close_within_deg() -> f64 {
    1.0
}

fn default_detect_speed() -> f64 {
    0.002
}

fn default_detect_dwell() -> f64 {
    0.3
}

fn default_detect_fraction() -> f64 {
    0.8
}

fn default_min_position() -> f64 {
    0.002
}

fn default_hold_torque() -> f64 {
    2.0
}

fn default_hold_damping() -> f64 {
    100.0
}

fn default_detumble_bw() -> f64 {
    0.05
}

fn default_detumble_torque() -> f64 {
    5.0
}

fn default_detumble_force() -> f64 {
    20.0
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
