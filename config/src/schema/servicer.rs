//! `[servicer]`, `[actuators]`, `[limits]`, `[sensors]` and `[[disturbances]]`.

use std::collections::BTreeMap;

use serde::Deserialize;

use super::yes;

#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ServicerSpec {
    /// Base CoM relative to the target CoM, in LVLH [m].
    pub position_lvlh_m: [f64; 3],
    /// Base CoM velocity relative to the target, in LVLH, as seen rotating with LVLH [m/s].
    #[serde(default)]
    pub velocity_lvlh_m_s: [f64; 3],
    /// Base attitude (B -> LVLH) as roll, pitch, yaw about fixed x, y, z [deg].
    #[serde(default)]
    pub attitude_lvlh_rpy_deg: [f64; 3],
    /// Base angular velocity relative to the inertial frame, in B [deg/s].
    #[serde(default)]
    pub angular_velocity_body_deg_s: [f64; 3],
    /// Joint positions by joint name [deg for revolute, m for prismatic]; missing = 0.
    #[serde(default)]
    pub joint_positions: BTreeMap<String, f64>,
    /// Joint rates by joint name [deg/s or m/s]; missing = 0.
    #[serde(default)]
    pub joint_rates: BTreeMap<String, f64>,
    /// Joint armature (reflected rotor inertia) by joint name [kg m^2, kg for a prismatic
    /// joint], over the URDF's `<dynamics armature>`: the plant's robot and the flight
    /// software's model both get it.
    #[serde(default)]
    pub armature: BTreeMap<String, f64>,
    /// The end-effector link (default: `ee_link` if present, else the last link).
    #[serde(default)]
    pub end_effector: Option<String>,
}

impl ActuatorSpec {
    /// The effort limit of joint `name` [N m or N]: its own entry, else the common one,
    /// else the URDF's `urdf_effort`.
    pub fn joint_effort_limit(&self, name: &str, urdf_effort: f64) -> f64 {
        self.joint_effort_max_by_joint
            .get(name)
            .copied()
            .or(self.joint_effort_max)
            .unwrap_or(urdf_effort)
    }
}

#[derive(Clone, Debug, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ActuatorSpec {
    /// Joint torque limit for every joint [N m or N] (default: the URDF effort).
    #[serde(default)]
    pub joint_effort_max: Option<f64>,
    /// Per-joint override by name.
    #[serde(default)]
    pub joint_effort_max_by_joint: BTreeMap<String, f64>,
    /// Base force limit per body axis [N] (default: unlimited).
    #[serde(default)]
    pub base_force_max_n: Option<f64>,
    /// Base torque limit per body axis [N m] (default: unlimited).
    #[serde(default)]
    pub base_torque_max_nm: Option<f64>,
}

#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct LimitSpec {
    /// Enforce the URDF joint position limits with a stiff one-sided spring-damper.
    #[serde(default = "yes")]
    pub joint_position: bool,
    /// Spring stiffness beyond a position limit [N m/rad].
    #[serde(default = "default_limit_k")]
    pub position_stiffness: f64,
    /// Damping beyond a position limit [N m s/rad].
    #[serde(default = "default_limit_c")]
    pub position_damping: f64,
    /// Enforce the URDF joint velocity limits with a viscous brake.
    #[serde(default = "yes")]
    pub joint_velocity: bool,
    /// Brake damping above the velocity limit [N m s/rad].
    #[serde(default = "default_brake")]
    pub velocity_damping: f64,
}

impl Default for LimitSpec {
    fn default() -> Self {
        Self {
            joint_position: true,
            position_stiffness: default_limit_k(),
            position_damping: default_limit_c(),
            joint_velocity: true,
            velocity_damping: default_brake(),
        }
    }
}

fn default_limit_k() -> f64 {
    1.0e4
}

fn default_limit_c() -> f64 {
    5.0
}

fn default_brake() -> f64 {
    5.0
}

/// The error model of one sensor. All zero = perfect; `rate_hz` 0 = every control tick.
#[derive(Clone, Debug, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SensorSpec {
    /// White noise standard deviation (per axis), in the sensor's unit.
    #[serde(default)]
    pub noise_std: f64,
    /// Constant bias (per axis).
    #[serde(default)]
    pub bias: f64,
    /// Bias random walk [unit / sqrt(s)].
    #[serde(default)]
    pub bias_random_walk: f64,
    /// Quantization step (0 = none).
    #[serde(default)]
    pub quantization: f64,
    /// Sample rate [Hz] (0 = every control tick).
    #[serde(default)]
    pub rate_hz: f64,
    /// Latency from sampling to availability [ns].
    #[serde(default)]
    pub delay_ns: u64,
}

/// The sensor suite. Units: encoders rad (or m), joint torques N m (or N), star tracker
/// rad, gyro rad/s, relative navigation m and m/s, target pose m and rad.
#[derive(Clone, Debug, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SensorsSpec {
    #[serde(default)]
    pub joint_encoders: SensorSpec,
    #[serde(default)]
    pub joint_rates: SensorSpec,
    #[serde(default)]
    pub joint_torques: SensorSpec,
    #[serde(default)]
    pub star_tracker: SensorSpec,
    #[serde(default)]
    pub gyro: SensorSpec,
    #[serde(default)]
    pub base_position: SensorSpec,
    #[serde(default)]
    pub base_velocity: SensorSpec,
    #[serde(default)]
    pub target_position: SensorSpec,
    #[serde(default)]
    pub target_attitude: SensorSpec,
}

impl SensorsSpec {
    /// Every sensor's performance model with its key under `[sensors]`.
    pub fn each(&self) -> [(&'static str, &SensorSpec); 9] {
        [
            ("joint_encoders", &self.joint_encoders),
            ("joint_rates", &self.joint_rates),
            ("joint_torques", &self.joint_torques),
            ("star_tracker", &self.star_tracker),
            ("gyro", &self.gyro),
            ("base_position", &self.base_position),
            ("base_velocity", &self.base_velocity),
            ("target_position", &self.target_position),
            ("target_attitude", &self.target_attitude),
        ]
    }

    /// The performance model of the sensor `name`.
    pub fn get(&self, name: &str) -> Option<&SensorSpec> {
        self.each()
            .into_iter()
            .find(|(n, _)| *n == name)
            .map(|(_, s)| s)
    }
}

/// Frame of a disturbance wrench.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum WrenchFrame {
    /// The simulation frame O (inertial axes).
    Inertial,
    /// The link's own URDF frame (rotates with it).
    Body,
}

#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct DisturbanceSpec {
    /// Link name (the base link for a base wrench).
    pub link: String,
    pub frame: WrenchFrame,
    #[serde(default)]
    pub force_n: [f64; 3],
    /// Torque about the link CoM [N m].
    #[serde(default)]
    pub torque_nm: [f64; 3],
    #[serde(default)]
    pub start_s: f64,
    /// End time [s] (default: never).
    #[serde(default)]
    pub end_s: Option<f64>,
}
