//! The scenario file schema (TOML). Every table rejects unknown keys. Units are in the key
//! names; angles in degrees where a person types them, times in integer nanoseconds where
//! the runtime counts them.

use std::collections::BTreeMap;

use serde::Deserialize;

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
    /// How the servicer is integrated (default: RK4 when every link is rigid,
    /// generalized-alpha when a link is flexible).
    #[serde(default)]
    pub integrator: Option<Integrator>,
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
    /// Classic explicit RK4 (4th order; stable only while the stiffest mode has
    /// `omega dt < 2.8`).
    Rk4,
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
            Integrator::GeneralizedAlpha => "generalized_alpha",
        }
    }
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
}

fn default_mu() -> f64 {
    3.986004418e14
}

fn default_earth_radius() -> f64 {
    6_378_137.0
}

fn yes() -> bool {
    true
}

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
    /// The end-effector link (default: `ee_link` if present, else the last link).
    #[serde(default)]
    pub end_effector: Option<String>,
}

#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct TargetSpec {
    pub radius_m: f64,
    pub length_m: f64,
    pub mass_kg: f64,
    /// Principal inertia override [kg m^2] (default: solid cylinder, axis z).
    #[serde(default)]
    pub inertia_kg_m2: Option<[f64; 3]>,
    /// Attitude (target body -> LVLH) as roll, pitch, yaw [deg].
    #[serde(default)]
    pub attitude_lvlh_rpy_deg: [f64; 3],
    /// Angular velocity relative to the inertial frame, in the target body frame [deg/s].
    #[serde(default)]
    pub angular_velocity_body_deg_s: [f64; 3],
    pub capture: CaptureSpec,
    /// Collision features fixed to the target besides its cylinder (capture handle, nozzle).
    #[serde(default)]
    pub features: Vec<FeatureSpec>,
}

/// A collision shape fixed to the target, in the target body frame (massless).
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct FeatureSpec {
    /// Its name, for contact pairs (`"target/<name>"`) and messages.
    pub name: String,
    /// `box` (`size_m`), `cylinder` (`radius_m`, `length_m`, axis z), `sphere` (`radius_m`)
    /// or `mesh` (`mesh`, `scale`: its convex hull).
    pub shape: ShapeKind,
    #[serde(default)]
    pub size_m: Option<[f64; 3]>,
    #[serde(default)]
    pub radius_m: Option<f64>,
    #[serde(default)]
    pub length_m: Option<f64>,
    /// STL or OBJ file, relative to the scenario.
    #[serde(default)]
    pub mesh: Option<String>,
    #[serde(default = "default_scale")]
    pub scale: [f64; 3],
    /// Pose of the shape in the target body frame [m], roll pitch yaw [deg].
    #[serde(default)]
    pub position_m: [f64; 3],
    #[serde(default)]
    pub rpy_deg: [f64; 3],
}

fn default_scale() -> [f64; 3] {
    [1.0; 3]
}

/// Shape of a target feature.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum ShapeKind {
    Box,
    Cylinder,
    Sphere,
    Mesh,
}

/// Contact dynamics (`[contact]`): the geometry is the URDF links' `<collision>` shapes and
/// the target's cylinder and features; the law is Hunt-Crossley normal force with
/// regularised Coulomb friction, per pair of bodies.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ContactSpec {
    /// RK4 sub-steps per plant step while any pair is touching or could touch within the
    /// step (default 20: 50 us at a 1 ms plant step); the rest of the run keeps the plant
    /// step. The sub-step must resolve both the contact stiffness and the friction slope
    /// `2 mu_s N / v_c` against the bodies' effective mass.
    #[serde(default = "default_substeps")]
    pub substeps: u32,
    /// Edge rounding of boxes and cylinders, and dilation of mesh hulls [m] (default 2 mm):
    /// contact is computed between convex cores, so it is smooth and allocation-free.
    #[serde(default = "default_rounding")]
    pub rounding_m: f64,
    /// Check the robot's links against each other too (links joined by a joint, or on
    /// the same rigid body, never are). Default false.
    #[serde(default)]
    pub self_collision: bool,
    /// The law of every pair, unless the pair says otherwise.
    #[serde(default)]
    pub law: ContactLaw,
    /// Pairs of bodies: a robot link name, `"target"` (cylinder and features) or
    /// `"target/<feature>"`. Default: every link with collision geometry against the target.
    #[serde(default)]
    pub pairs: Vec<ContactPairSpec>,
}

fn default_substeps() -> u32 {
    20
}

fn default_rounding() -> f64 {
    0.002
}

/// Hunt-Crossley normal force `f_n = k d^p (1 + alpha d_dot)` (d penetration, d_dot its
/// rate), with `alpha` set at each contact's onset from the approach speed so the impact
/// leaves with `restitution`; friction `mu(v) N` against the sliding velocity, `mu` rising
/// from 0 to `friction_static` at `critical_velocity_m_s` and easing to `friction_dynamic`.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ContactLaw {
    /// k [N / m^p] (default 1e6).
    #[serde(default = "default_contact_stiffness")]
    pub stiffness: f64,
    /// p (default 1.5, Hertz).
    #[serde(default = "default_contact_exponent")]
    pub exponent: f64,
    /// Coefficient of restitution, 0 < e <= 1 (default 0.5).
    #[serde(default = "default_restitution")]
    pub restitution: f64,
    #[serde(default = "default_friction_static")]
    pub friction_static: f64,
    #[serde(default = "default_friction_dynamic")]
    pub friction_dynamic: f64,
    /// Sliding speed at which friction reaches `friction_static` [m/s] (default 1 mm/s).
    #[serde(default = "default_critical_velocity")]
    pub critical_velocity_m_s: f64,
    /// Approach speeds below this set the damping as if they were this [m/s] (default
    /// 1 mm/s): resting contact stays damped.
    #[serde(default = "default_min_impact_velocity")]
    pub min_impact_velocity_m_s: f64,
}

impl Default for ContactLaw {
    fn default() -> Self {
        ContactLaw {
            stiffness: default_contact_stiffness(),
            exponent: default_contact_exponent(),
            restitution: default_restitution(),
            friction_static: default_friction_static(),
            friction_dynamic: default_friction_dynamic(),
            critical_velocity_m_s: default_critical_velocity(),
            min_impact_velocity_m_s: default_min_impact_velocity(),
        }
    }
}

fn default_contact_stiffness() -> f64 {
    1e6
}
fn default_contact_exponent() -> f64 {
    1.5
}
fn default_restitution() -> f64 {
    0.5
}
fn default_friction_static() -> f64 {
    0.3
}
fn default_friction_dynamic() -> f64 {
    0.2
}
fn default_critical_velocity() -> f64 {
    1e-3
}
fn default_min_impact_velocity() -> f64 {
    1e-3
}

/// A pair of bodies that may touch, with its own law where given.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ContactPairSpec {
    pub a: String,
    pub b: String,
    #[serde(default)]
    pub stiffness: Option<f64>,
    #[serde(default)]
    pub exponent: Option<f64>,
    #[serde(default)]
    pub restitution: Option<f64>,
    #[serde(default)]
    pub friction_static: Option<f64>,
    #[serde(default)]
    pub friction_dynamic: Option<f64>,
    #[serde(default)]
    pub critical_velocity_m_s: Option<f64>,
    #[serde(default)]
    pub min_impact_velocity_m_s: Option<f64>,
}

impl ContactPairSpec {
    /// This pair's law: its own values over `default`.
    pub fn law(&self, default: &ContactLaw) -> ContactLaw {
        ContactLaw {
            stiffness: self.stiffness.unwrap_or(default.stiffness),
            exponent: self.exponent.unwrap_or(default.exponent),
            restitution: self.restitution.unwrap_or(default.restitution),
            friction_static: self.friction_static.unwrap_or(default.friction_static),
            friction_dynamic: self.friction_dynamic.unwrap_or(default.friction_dynamic),
            critical_velocity_m_s: self
                .critical_velocity_m_s
                .unwrap_or(default.critical_velocity_m_s),
            min_impact_velocity_m_s: self
                .min_impact_velocity_m_s
                .unwrap_or(default.min_impact_velocity_m_s),
        }
    }
}

#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct CaptureSpec {
    /// Capture frame origin in the target body frame [m].
    pub position_m: [f64; 3],
    /// Capture frame orientation in the target body frame, roll pitch yaw [deg].
    #[serde(default)]
    pub rpy_deg: [f64; 3],
    /// Desired end-effector frame relative to the capture frame: position [m] ...
    #[serde(default = "default_standoff")]
    pub standoff_m: [f64; 3],
    /// ... and orientation, roll pitch yaw [deg] (default: facing the capture point).
    #[serde(default = "default_standoff_rpy")]
    pub standoff_rpy_deg: [f64; 3],
    /// Closing in: from `start_s` the standoff moves in a straight line to `standoff_m`
    /// at `speed_m_s` (default: the standoff stays).
    #[serde(default)]
    pub approach: Option<ApproachSpec>,
}

/// The end-effector's final approach to the capture point (both plant and GNC use it).
#[derive(Clone, Copy, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ApproachSpec {
    pub start_s: f64,
    pub speed_m_s: f64,
    /// The final standoff in the capture frame [m] (e.g. a few mm inside the feature, to
    /// press on it).
    pub standoff_m: [f64; 3],
}

impl TargetSpec {
    /// Principal inertia about the CoM [kg m^2]: `inertia_kg_m2`, else that of a solid
    /// cylinder of the target's radius, length and mass (axis along z).
    pub fn principal_inertia_kg_m2(&self) -> [f64; 3] {
        let (rad, len, m) = (self.radius_m, self.length_m, self.mass_kg);
        self.inertia_kg_m2.unwrap_or([
            m * (3.0 * rad * rad + len * len) / 12.0,
            m * (3.0 * rad * rad + len * len) / 12.0,
            m * rad * rad / 2.0,
        ])
    }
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

impl CaptureSpec {
    /// The standoff in the capture frame at time `t_s` [m].
    pub fn standoff_at(&self, t_s: f64) -> [f64; 3] {
        let Some(a) = &self.approach else {
            return self.standoff_m;
        };
        let d: [f64; 3] = std::array::from_fn(|i| a.standoff_m[i] - self.standoff_m[i]);
        let len = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
        let moved = ((t_s - a.start_s) * a.speed_m_s).max(0.0);
        if len == 0.0 || moved >= len {
            return if moved > 0.0 {
                a.standoff_m
            } else {
                self.standoff_m
            };
        }
        let f = moved / len;
        std::array::from_fn(|i| self.standoff_m[i] + f * d[i])
    }
}

fn default_standoff() -> [f64; 3] {
    [0.0, 0.0, 0.3]
}

fn default_standoff_rpy() -> [f64; 3] {
    [180.0, 0.0, 0.0]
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
}

impl Default for SuccessSpec {
    fn default() -> Self {
        Self {
            position_m: default_success_pos(),
            attitude_deg: default_success_att(),
            settle_by_s: default_settle_by(),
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

/// How the base is controlled.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum BaseMode {
    /// Base wrench actuated: the base holds its initial pose.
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

fn one() -> f64 {
    1.0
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

/// The sensor suite. Units: encoders rad (or m), star tracker rad, gyro rad/s,
/// relative navigation m and m/s, target pose m and rad.
#[derive(Clone, Debug, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SensorsSpec {
    #[serde(default)]
    pub joint_encoders: SensorSpec,
    #[serde(default)]
    pub joint_rates: SensorSpec,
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

/// A flexible link: a uniform beam from the link's frame origin to its child joint,
/// discretised into `elements` rigid segments joined by elastic joints.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct FlexSpec {
    /// URDF link name (it must have exactly one child joint: the beam's tip).
    pub link: String,
    /// Number of beam elements (default 8).
    #[serde(default = "default_elements")]
    pub elements: usize,
    /// Young's modulus E [Pa] (with `tube`).
    #[serde(default)]
    pub youngs_modulus_pa: Option<f64>,
    /// Shear modulus G [Pa]; or give `poisson_ratio` (G = E / (2 (1 + nu))).
    #[serde(default)]
    pub shear_modulus_pa: Option<f64>,
    #[serde(default)]
    pub poisson_ratio: Option<f64>,
    /// Density [kg/m^3] (default: the URDF link mass spread along its length).
    #[serde(default)]
    pub density_kg_m3: Option<f64>,
    /// Circular tube cross-section (inner radius 0 for a solid rod).
    #[serde(default)]
    pub tube: Option<TubeSpec>,
    /// Section stiffnesses given directly, instead of material and tube.
    #[serde(default)]
    pub stiffness: Option<StiffnessSpec>,
    /// Modal damping ratio of the first bending, torsion and extension modes (stiffness-
    /// proportional, so higher modes damp more). Default 0.005.
    #[serde(default)]
    pub damping_ratio: Option<f64>,
    /// Or the Kelvin-Voigt coefficient beta [s]: the damping of every elastic joint is
    /// beta times its stiffness.
    #[serde(default)]
    pub kelvin_voigt_s: Option<f64>,
    /// Also let the beam extend along its axis (default false: inextensible).
    #[serde(default)]
    pub extension: bool,
    /// Rigid masses at the beam's ends (actuator housings): at the link's origin and at
    /// its child joint. Without a density they are taken out of the URDF link's mass.
    #[serde(default)]
    pub root_mass: Option<EndMassSpec>,
    #[serde(default)]
    pub tip_mass: Option<EndMassSpec>,
}

/// A rigid mass at a beam end.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct EndMassSpec {
    pub mass_kg: f64,
    /// Principal inertia about its centre in beam axes (z along the beam) [kg m^2].
    #[serde(default)]
    pub inertia_kg_m2: [f64; 3],
}

fn default_elements() -> usize {
    8
}

#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct TubeSpec {
    pub outer_radius_m: f64,
    #[serde(default)]
    pub inner_radius_m: f64,
}

/// Section stiffnesses in the beam frame (z along the beam from the link origin to its
/// child joint, x the link's x axis made normal to z): bending about x and y, torsion,
/// extension. The mass per length is the URDF link's mass over its length; the rotary
/// inertias follow from the stiffness ratios (`rho I = mu EI / EA`).
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct StiffnessSpec {
    pub ea_n: f64,
    pub ei_x_n_m2: f64,
    pub ei_y_n_m2: f64,
    pub gj_n_m2: f64,
}
