//! Message layouts. Frames: O is the simulation frame (centred on the target CoM, axes
//! fixed in inertial space, parallel to LVLH at t = 0); B the servicer base frame (base
//! CoM, the base link's inertial axes); T the target body frame. Quaternions are Hamilton
//! `[x, y, z, w]` rotating the named body frame into its parent (`q_b_to_o` maps B vectors
//! into O). Joint arrays are in the robot's joint order, the first `n_joints` entries used.

/// Most joints a robot may have on this interface.
pub const MAX_JOINTS: usize = 16;

/// A command from the flight software, held by the plant for one control period.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C)]
pub struct Command {
    /// Control tick this command answers.
    pub tick: u64,
    pub n_joints: u32,
    pub _pad: u32,
    /// Joint torques [N m] or forces [N].
    pub joint_effort: [f64; MAX_JOINTS],
    /// Base force, in B [N].
    pub base_force_b: [f64; 3],
    /// Base torque about the base CoM, in B [N m].
    pub base_torque_b: [f64; 3],
}

impl Command {
    /// A zero command for `n_joints` joints.
    pub fn zero(tick: u64, n_joints: usize) -> Self {
        Self {
            tick,
            n_joints: n_joints as u32,
            _pad: 0,
            joint_effort: [0.0; MAX_JOINTS],
            base_force_b: [0.0; 3],
            base_torque_b: [0.0; 3],
        }
    }
}

/// What the sensors report at a control tick (after noise, quantization, rate and delay).
/// Each `*_t_ns` is the time the value was sampled; -1 means no sample yet.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C)]
pub struct Measurement {
    pub tick: u64,
    /// Simulation time of this tick [ns].
    pub t_ns: i64,
    pub n_joints: u32,
    pub _pad: u32,
    /// Joint encoders [rad or m].
    pub joint_position: [f64; MAX_JOINTS],
    pub joint_position_t_ns: i64,
    /// Joint rate sensors [rad/s or m/s].
    pub joint_rate: [f64; MAX_JOINTS],
    pub joint_rate_t_ns: i64,
    /// Star tracker: base attitude B -> O, `[x, y, z, w]`.
    pub base_q_b_to_o: [f64; 4],
    pub base_q_t_ns: i64,
    /// Gyro: base angular velocity w.r.t. inertial space, in B [rad/s].
    pub base_rate_b: [f64; 3],
    pub base_rate_t_ns: i64,
    /// Relative navigation: base CoM position relative to the target CoM, in O [m].
    pub base_position_o: [f64; 3],
    pub base_position_t_ns: i64,
    /// Relative navigation: base CoM velocity relative to the target CoM, in O [m/s].
    pub base_velocity_o: [f64; 3],
    pub base_velocity_t_ns: i64,
    /// Camera/lidar: target CoM relative to the base CoM, in B [m].
    pub target_position_b: [f64; 3],
    pub target_position_t_ns: i64,
    /// Camera/lidar: target attitude T -> B, `[x, y, z, w]`.
    pub target_q_t_to_b: [f64; 4],
    pub target_q_t_ns: i64,
}

/// The true state at a control tick, for logging and analysis only (never for the GNC).
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C)]
pub struct Truth {
    pub tick: u64,
    pub t_ns: i64,
    pub n_joints: u32,
    pub _pad: u32,
    /// Base attitude B -> O, `[x, y, z, w]`.
    pub base_q_b_to_o: [f64; 4],
    /// Base CoM position in O [m].
    pub base_position_o: [f64; 3],
    /// Base angular velocity (inertial) in B [rad/s].
    pub base_rate_b: [f64; 3],
    /// Base CoM velocity in O [m/s].
    pub base_velocity_o: [f64; 3],
    pub joint_position: [f64; MAX_JOINTS],
    pub joint_rate: [f64; MAX_JOINTS],
    /// Efforts applied over the last period (after saturation, plus limit reactions).
    pub joint_effort_applied: [f64; MAX_JOINTS],
    pub base_force_applied_b: [f64; 3],
    pub base_torque_applied_b: [f64; 3],
    /// Target attitude T -> O, `[x, y, z, w]`.
    pub target_q_t_to_o: [f64; 4],
    /// Target angular velocity (inertial) in T [rad/s].
    pub target_rate_t: [f64; 3],
    /// End-effector (last link) frame origin in O [m] and attitude -> O `[x, y, z, w]`.
    pub ee_position_o: [f64; 3],
    pub ee_q_to_o: [f64; 4],
    /// Reference orbit: radius [m], radial rate [m/s], argument of latitude from perigee
    /// [rad] and its rate [rad/s].
    pub orbit_radius_m: f64,
    pub orbit_radius_rate_m_s: f64,
    pub orbit_theta_rad: f64,
    pub orbit_theta_rate_rad_s: f64,
    /// Servicer kinetic energy [J], linear and angular momentum (about O's origin) in O.
    pub kinetic_energy: f64,
    pub linear_momentum_o: [f64; 3],
    pub angular_momentum_o: [f64; 3],
    /// Limit hits counted since the start (see `EventKind`).
    pub limit_events: u64,
}

/// Kinds of plant events (limit hits).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u32)]
pub enum EventKind {
    JointEffortSaturated = 1,
    BaseForceSaturated = 2,
    BaseTorqueSaturated = 3,
    JointPositionLimit = 4,
    JointVelocityLimit = 5,
}

/// One event: what, which joint or axis, at which tick.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C)]
pub struct Event {
    pub tick: u64,
    pub kind: u32,
    /// Joint index, or base axis 0..3.
    pub index: u32,
    /// The value that hit the limit (commanded effort, position, rate).
    pub value: f64,
    /// The limit.
    pub limit: f64,
}
