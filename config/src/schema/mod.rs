//! The scenario file schema (TOML). Every table rejects unknown keys. Units are in the key
//! names; angles in degrees where a person types them, times in integer nanoseconds where
//! the runtime counts them.

use serde::Deserialize;

mod contact;
mod faults;
mod flex;
mod gnc;
mod montecarlo;
mod servicer;
mod target;

pub use contact::*;
pub use faults::*;
pub use flex::*;
pub use gnc::*;
pub use montecarlo::*;
pub use servicer::*;
pub use target::*;

/// A whole scenario, as read from the file (paths not yet resolved).
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ScenarioFile {
    pub run: RunSpec,
    pub orbit: OrbitSpec,
    pub servicer: ServicerSpec,
    pub target: TargetSpec,
    #[serde(default)]
    pub actuators: ActuatorSpec,
    #[serde(default)]
    pub limits: LimitSpec,
    #[serde(default)]
    pub sensors: SensorsSpec,
    #[serde(default)]
    pub disturbances: Vec<DisturbanceSpec>,
    /// Sensors failing on cue.
    #[serde(default)]
    pub faults: Vec<FaultSpec>,
    /// Flexible links (every other link is rigid).
    #[serde(default)]
    pub flex: Vec<FlexSpec>,
    /// Contact between the servicer and the target (none without this table).
    #[serde(default)]
    pub contact: Option<ContactSpec>,
    #[serde(default)]
    pub gnc: GncSpec,
    #[serde(default)]
    pub success: SuccessSpec,
    /// Monte Carlo dispersions (used by `spacehil montecarlo`).
    #[serde(default)]
    pub montecarlo: Option<MonteCarloSpec>,
}

#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RunSpec {
    /// Robot URDF, relative to the scenario file.
    pub robot: String,
    /// Plant integration step [ns].
    pub dt_ns: u64,
    /// Control period [ns], an integer multiple of `dt_ns`.
    pub control_period_ns: u64,
    /// Run duration [s].
    pub duration_s: f64,
    /// Run seed; every random stream derives from it.
    #[serde(default)]
    pub seed: u64,
    /// How the servicer is integrated (default: Dormand-Prince 5(4) with step-size control
    /// when every link is rigid, generalized-alpha when a link is flexible).
    #[serde(default)]
    pub integrator: Option<Integrator>,
    /// The error tolerances of the adaptive integrators (`dormand_prince`,
    /// `bogacki_shampine`).
    #[serde(default)]
    pub tolerance: ToleranceSpec,
    /// With an adaptive integrator: also integrate a reference plant at a tenth of the
    /// tolerance under the same commands, and report the end-effector's distance to it
    /// (the integration error, measured; about 1.6x the integration's cost).
    #[serde(default)]
    pub error_reference: bool,
    /// Generalized-alpha's spectral radius at infinite frequency, in [0, 1]: how much of a
    /// mode far above 1/dt is left after one step (1: none damped, the trapezoidal rule;
    /// default 0.8).
    #[serde(default)]
    pub rho_infinity: Option<f64>,
}

/// The servicer's integrator.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum Integrator {
    /// Classic explicit RK4 at the fixed step `dt_ns` (4th order; stable only while the
    /// stiffest mode has `omega dt < 2.8`).
    Rk4,
    /// Dormand-Prince 5(4) (Dormand and Prince 1980), explicit, with its embedded 4th-order
    /// error estimate controlling the step within `run.tolerance`: steps end on every
    /// control tick, sensor sample and disturbance edge; fixed RK4 steps of `dt_ns` while
    /// contact is near. For rigid robots.
    DormandPrince,
    /// Bogacki-Shampine 3(2) (Bogacki and Shampine 1989), as `dormand_prince` with three
    /// derivatives a step instead of six, and smaller steps for the same tolerance.
    BogackiShampine,
    /// Implicit generalized-alpha (Chung and Hulbert 1993; Arnold and Bruls 2007 on the
    /// rotation group), solved by Newton iterations: 2nd order, unconditionally stable,
    /// damping modes far above 1/dt by `rho_infinity` per step and the slow ones hardly.
    GeneralizedAlpha,
}

impl Integrator {
    /// The name in scenario files.
    pub fn name(&self) -> &'static str {
        match self {
            Integrator::Rk4 => "rk4",
            Integrator::DormandPrince => "dormand_prince",
            Integrator::BogackiShampine => "bogacki_shampine",
            Integrator::GeneralizedAlpha => "generalized_alpha",
        }
    }
}

/// The adaptive integrator's tolerances per state group: a step is accepted when every
/// component's error estimate is within `abs + rel |x|` of its group.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ToleranceSpec {
    /// Positions [m], joint angles [rad] and prismatic joint positions [m], the orbit's
    /// radius [m].
    #[serde(default = "default_tolerance")]
    pub position: Tolerance,
    /// Attitude quaternions' components (about half the angle, in rad), the orbit's
    /// true anomaly [rad].
    #[serde(default = "default_tolerance")]
    pub attitude: Tolerance,
    /// Rates: angular [rad/s], linear [m/s], joint [rad/s or m/s], and the orbit's.
    #[serde(default = "default_tolerance")]
    pub rate: Tolerance,
}

impl Default for ToleranceSpec {
    fn default() -> Self {
        Self {
            position: default_tolerance(),
            attitude: default_tolerance(),
            rate: default_tolerance(),
        }
    }
}

/// One group's tolerance: absolute (in the group's unit) and relative.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Tolerance {
    pub abs: f64,
    pub rel: f64,
}

/// The default tolerance of every group.
pub const DEFAULT_TOLERANCE: Tolerance = Tolerance {
    abs: 1e-9,
    rel: 1e-9,
};

fn default_tolerance() -> Tolerance {
    DEFAULT_TOLERANCE
}

#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct OrbitSpec {
    /// Gravitational parameter [m^3/s^2].
    #[serde(default = "default_mu")]
    pub mu_m3_s2: f64,
    /// Central body radius [m] (perigee altitude is above it).
    #[serde(default = "default_earth_radius")]
    pub body_radius_m: f64,
    /// Perigee altitude of the target's orbit [m].
    pub perigee_altitude_m: f64,
    #[serde(default)]
    pub eccentricity: f64,
    /// True anomaly at t = 0 [deg].
    #[serde(default)]
    pub true_anomaly_deg: f64,
    /// Tidal forces and gravity-gradient torques on (true) or off (free space).
    #[serde(default = "yes")]
    pub dynamics: bool,
    /// The UTC instant of t = 0, `"2030-01-01T00:00:00Z"`: logs stamp their times from it
    /// (without it, from 1970-01-01).
    #[serde(default)]
    pub epoch_utc: Option<String>,
}

fn default_mu() -> f64 {
    3.986004418e14
}

fn default_earth_radius() -> f64 {
    6_378_137.0
}

pub(super) fn yes() -> bool {
    true
}

/// Success criterion (Eq. 7 of *Design of a versatile space manipulator functional engineering simulator for IOS*): end-effector position error below `position_m`
/// and attitude error below `attitude_deg`, held from a settle time no later than
/// `settle_by_s` to the end of the run.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SuccessSpec {
    #[serde(default = "default_success_pos")]
    pub position_m: f64,
    #[serde(default = "default_success_att")]
    pub attitude_deg: f64,
    #[serde(default = "default_settle_by")]
    pub settle_by_s: f64,
    /// With `[gnc.grasp]`: the grasp must hold from when it is made to the end.
    #[serde(default)]
    pub grasp_held: bool,
    /// The stack's angular rate at the end must be below this [deg/s].
    #[serde(default)]
    pub stack_rate_deg_s: Option<f64>,
}

impl Default for SuccessSpec {
    fn default() -> Self {
        Self {
            position_m: default_success_pos(),
            attitude_deg: default_success_att(),
            settle_by_s: default_settle_by(),
            grasp_held: false,
            stack_rate_deg_s: None,
        }
    }
}

fn default_success_pos() -> f64 {
    0.05
}

fn default_success_att() -> f64 {
    5.0
}

fn default_settle_by() -> f64 {
    45.0
}

pub(super) fn one() -> f64 {
    1.0
}
