//! The messages of the flight-computer interface, each declared once (the C header
//! `include/spacehil.h` is generated from these declarations).
//!
//! Every message is `#[repr(C)]`, fixed size, pointer-free and starts with a [`Header`].
//! Frames: O is the simulation frame (its origin in free fall on the target's reference
//! orbit, where the target's CoM starts and stays unless contact pushes it; axes fixed in
//! inertial space, parallel to LVLH at t = 0); B the servicer base frame (base CoM, the base link's
//! inertial axes); T the target body frame. Quaternions are Hamilton `[x, y, z, w]`
//! rotating the named body frame into its parent (`q_b_to_o` maps B vectors into O).
//! Joint arrays are in the robot's joint order; the first `header.n` entries are used.

use crate::{interface_enum, message, CEnum, Elem, Prim};

/// Most joints a robot may have on this interface.
pub const MAX_JOINTS: usize = 16;
/// Flexible links the truth stream carries.
pub const MAX_FLEX_LINKS: usize = 4;
/// Elastic coordinates the truth stream carries (all flexible links together).
pub const MAX_ELASTIC: usize = 128;
/// Contacts the truth stream carries at a tick.
pub const MAX_CONTACTS: usize = 8;
/// The contact body index of the target (robot links are their URDF link index).
pub const CONTACT_BODY_TARGET: u32 = u32::MAX;
/// `"SHIL"` in little-endian.
pub const MAGIC: u32 = 0x4C49_4853;
/// Bumped on any change of meaning or layout.
pub const INTERFACE_VERSION: u32 = 7;
/// Length of names (run id, joint names, texts are longer), NUL-padded UTF-8.
pub const NAME_LEN: usize = 32;
/// Sensors of the Measurement ([`SensorId`]).
pub const SENSOR_COUNT: usize = 9;
/// Most `[[faults]]` a scenario may have (one bit each in [`Truth::faults_active`]).
pub const MAX_FAULTS: usize = 64;

/// Every enum of the interface, in the order the generated C header and Python module
/// declare them.
pub const ENUMS: [CEnum; 6] = [
    Kind::C,
    Role::C,
    EndReason::C,
    EventKind::C,
    GncPhase::C,
    SensorId::C,
];

interface_enum! {
    /// A sensor of the Measurement: the index of its entry in [`Measurement::stale`].
    pub enum SensorId (c "spacehil_sensor", "SPACEHIL_SENSOR_") {
        JointEncoders = 0,
        JointRates = 1,
        JointTorques = 2,
        StarTracker = 3,
        Gyro = 4,
        BasePosition = 5,
        BaseVelocity = 6,
        TargetPosition = 7,
        TargetAttitude = 8,
    }
}

interface_enum! {
    /// What a message is.
    pub enum Kind (c "spacehil_kind", "SPACEHIL_") {
        Hello = 1,
        Ready = 2,
        Measurement = 3,
        Truth = 4,
        Command = 5,
        Event = 6,
        End = 7,
        Telemetry = 8,
    }
}

interface_enum! {
    /// Who a participant is.
    pub enum Role (c "spacehil_role", "SPACEHIL_ROLE_") {
        Plant = 1,
        Gnc = 2,
        Recorder = 3,
    }
}

impl Role {
    pub fn as_str(&self) -> &'static str {
        match self {
            Role::Plant => "plant",
            Role::Gnc => "gnc",
            Role::Recorder => "recorder",
        }
    }
}

message! {
    /// The first field of every message.
    pub struct Header ("spacehil_Header") {
        /// [`MAGIC`].
        pub magic: u32,
        /// [`INTERFACE_VERSION`] of the sender.
        pub interface_version: u32,
        /// [`Kind`].
        pub kind: u32,
        /// Number of joints used in the joint arrays.
        pub n: u32,
        /// Run id, NUL-padded.
        pub run_id: [u8; NAME_LEN],
        /// Control tick the message belongs to.
        pub tick: u64,
        /// Simulation time of that tick [ns] (`tick * control_period_ns`).
        pub t_ns: i64,
    }
}

impl Header {
    pub fn new(kind: Kind, run_id: &str, n: usize, tick: u64, t_ns: i64) -> Self {
        Self {
            magic: MAGIC,
            interface_version: INTERFACE_VERSION,
            kind: kind as u32,
            n: n as u32,
            run_id: name_bytes(run_id),
            tick,
            t_ns,
        }
    }
}

/// `s` as a NUL-padded fixed array (truncated at a char boundary if too long).
pub fn name_bytes<const N: usize>(s: &str) -> [u8; N] {
    let mut out = [0u8; N];
    let mut end = s.len().min(N - 1);
    while !s.is_char_boundary(end) {
        end -= 1;
    }
    out[..end].copy_from_slice(&s.as_bytes()[..end]);
    out
}

/// Formats `args` into `out` as NUL-padded text, truncated at a char boundary (one byte is
/// kept for the NUL). Allocates nothing: for the plant step and the GNC cycle.
pub fn write_text(out: &mut [u8], args: std::fmt::Arguments) {
    struct Fixed<'a> {
        out: &'a mut [u8],
        len: usize,
    }
    impl std::fmt::Write for Fixed<'_> {
        fn write_str(&mut self, s: &str) -> std::fmt::Result {
            let room = self.out.len().saturating_sub(1) - self.len;
            let mut take = s.len().min(room);
            while !s.is_char_boundary(take) {
                take -= 1;
            }
            self.out[self.len..self.len + take].copy_from_slice(&s.as_bytes()[..take]);
            self.len += take;
            Ok(())
        }
    }
    out.fill(0);
    if out.is_empty() {
        return;
    }
    let mut w = Fixed { out, len: 0 };
    let _ = std::fmt::Write::write_fmt(&mut w, args);
}

/// A NUL-padded fixed array as a string.
pub fn name_str(b: &[u8]) -> String {
    let end = b.iter().position(|&c| c == 0).unwrap_or(b.len());
    String::from_utf8_lossy(&b[..end]).to_string()
}

/// [`Hello::flags`]: a recorder is required.
pub const HELLO_RECORDER: u32 = 1;
/// [`Hello::flags`]: only participants holding the run's secret may join.
pub const HELLO_AUTHENTICATED: u32 = 2;

message! {
    /// Published by the plant until every required participant is ready.
    pub struct Hello ("spacehil_Hello") log ("/hello", "The plant's Hello: timing, seed and joint names (16 x 32 bytes, NUL-padded).") {
        pub header: Header,
        /// [`layout_hash`] of the sender.
        pub layout_hash: u64,
        /// Plant step [ns].
        pub dt_ns: u64,
        /// Control period [ns].
        pub control_period_ns: u64,
        /// Control ticks in the run.
        pub ticks: u64,
        pub seed: u64,
        /// Plant process id.
        pub pid: u32,
        /// 0 lockstep, 1 realtime.
        pub realtime: u32,
        /// Ticks between a command's tick and the tick it is applied at.
        pub command_latency_ticks: u32,
        /// Bit 0: a recorder is required. Bit 1: the run is authenticated (see `auth`).
        pub flags: u32,
        /// Keyed BLAKE2b-64 of this message with `auth` = 0, keyed by the run's secret
        /// (`SPACEHIL_RUN_SECRET`); 0 in an unauthenticated run and in logs.
        pub auth: u64,
        /// Joint names in joint order.
        pub joint_names: [[u8; NAME_LEN]; MAX_JOINTS],
    }
}

message! {
    /// A participant's answer to [`Hello`].
    pub struct Ready ("spacehil_Ready") {
        pub header: Header,
        pub layout_hash: u64,
        /// [`Role`].
        pub role: u32,
        pub pid: u32,
        /// Keyed BLAKE2b-64 of this message with `auth` = 0 (as in [`Hello`]).
        pub auth: u64,
    }
}

message! {
    /// A command from the flight software for `header.tick`, held for one control period.
    pub struct Command ("spacehil_Command") log ("/command", "Every command the plant received, as sent by the flight software.") {
        pub header: Header,
        /// Joint torques [N m] or forces [N].
        pub joint_effort: [f64; MAX_JOINTS],
        /// Base force, in B [N].
        pub base_force_b: [f64; 3],
        /// Base torque about the base CoM, in B [N m].
        pub base_torque_b: [f64; 3],
    }
}

impl Command {
    /// A zero command for `n_joints` joints (run id left empty).
    pub fn zero(tick: u64, n_joints: usize) -> Self {
        Self {
            header: Header::new(Kind::Command, "", n_joints, tick, 0),
            joint_effort: [0.0; MAX_JOINTS],
            base_force_b: [0.0; 3],
            base_torque_b: [0.0; 3],
        }
    }
}

message! {
    /// What the sensors report at a control tick (after noise, quantization, rate and delay).
    /// Each `*_t_ns` is the time the value was sampled; -1 means no sample yet.
    pub struct Measurement ("spacehil_Measurement") log ("/measurement", "What the sensors reported at a control tick (see bridge/README.md).") {
        pub header: Header,
        /// Joint encoders [rad or m].
        pub joint_position: [f64; MAX_JOINTS],
        pub joint_position_t_ns: i64,
        /// Joint rate sensors [rad/s or m/s].
        pub joint_rate: [f64; MAX_JOINTS],
        pub joint_rate_t_ns: i64,
        /// Joint torque sensors: the effort each joint applies [N m or N].
        pub joint_effort: [f64; MAX_JOINTS],
        pub joint_effort_t_ns: i64,
        /// Star tracker: base attitude B -> O, `[x, y, z, w]`.
        pub base_q_b_to_o: [f64; 4],
        pub base_q_t_ns: i64,
        /// Gyro: base angular velocity w.r.t. inertial space, in B [rad/s].
        pub base_rate_b: [f64; 3],
        pub base_rate_t_ns: i64,
        /// Relative navigation: base CoM position in O [m] (O's origin is where the target
        /// CoM starts; it stays there unless contact pushes the target).
        pub base_position_o: [f64; 3],
        pub base_position_t_ns: i64,
        /// Relative navigation: base CoM velocity in O [m/s].
        pub base_velocity_o: [f64; 3],
        pub base_velocity_t_ns: i64,
        /// Camera/lidar: target CoM relative to the base CoM, in B [m].
        pub target_position_b: [f64; 3],
        pub target_position_t_ns: i64,
        /// Camera/lidar: target attitude T -> B, `[x, y, z, w]`.
        pub target_q_t_to_b: [f64; 4],
        pub target_q_t_ns: i64,
        /// Per sensor ([`SensorId`]): bit i set when channel i gave no new sample (a sensor
        /// off, a sample dropped or slowed by a fault), its value the last it gave; a whole
        /// sensor so also shows in its `*_t_ns` not advancing.
        pub stale: [u32; SENSOR_COUNT],
        pub _pad: u32,
    }
}

impl Measurement {
    /// The measurement before any sensor sampled: no samples (`*_t_ns` = -1), identity
    /// attitudes, every other number zero.
    pub fn empty(n_joints: usize) -> Self {
        Self {
            header: Header::new(Kind::Measurement, "", n_joints, 0, 0),
            joint_position_t_ns: -1,
            joint_rate_t_ns: -1,
            base_q_b_to_o: [0.0, 0.0, 0.0, 1.0],
            base_q_t_ns: -1,
            base_rate_t_ns: -1,
            base_position_t_ns: -1,
            base_velocity_t_ns: -1,
            target_position_t_ns: -1,
            target_q_t_to_b: [0.0, 0.0, 0.0, 1.0],
            target_q_t_ns: -1,
            ..bytemuck::Zeroable::zeroed()
        }
    }
}

message! {
    /// The true state at a control tick, for logging and analysis only (never for the GNC).
    pub struct Truth ("spacehil_Truth") log ("/truth", "The true state at a control tick, with the true end-effector errors.") {
        pub header: Header,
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
        /// Efforts applied at this tick (held command after saturation, plus limit reactions).
        pub joint_effort_applied: [f64; MAX_JOINTS],
        pub base_force_applied_b: [f64; 3],
        pub base_torque_applied_b: [f64; 3],
        /// Target attitude T -> O, `[x, y, z, w]`.
        pub target_q_t_to_o: [f64; 4],
        /// Target angular velocity (inertial) in T [rad/s].
        pub target_rate_t: [f64; 3],
        /// End-effector frame origin in O [m] and its attitude -> O `[x, y, z, w]`.
        pub ee_position_o: [f64; 3],
        pub ee_q_to_o: [f64; 4],
        /// Reference orbit: radius [m], radial rate [m/s], angle from perigee [rad], its rate.
        pub orbit_radius_m: f64,
        pub orbit_radius_rate_m_s: f64,
        pub orbit_theta_rad: f64,
        pub orbit_theta_rate_rad_s: f64,
        /// Servicer kinetic energy [J], linear and angular momentum (about O's origin) in O.
        pub kinetic_energy: f64,
        pub linear_momentum_o: [f64; 3],
        pub angular_momentum_o: [f64; 3],
        /// Limit hits counted since the start.
        pub limit_events: u64,
        /// True end-effector error against the desired pose (capture frame + standoff): along
        /// the capture axis [m], normal to it [m], attitude angle [rad].
        pub ee_error_axial_m: f64,
        pub ee_error_normal_m: f64,
        pub ee_error_attitude_rad: f64,
        /// The desired end-effector pose in O.
        pub ee_desired_position_o: [f64; 3],
        pub ee_desired_q_to_o: [f64; 4],
        /// Flexible links (in scenario order), 3 numbers each: the tip's displacement from
        /// the rigid link's tip [m] and its rotation vector [rad] (z = twist), in the beam axes
        /// of the link's root (z along the beam).
        pub flex_tip_deflection_m: [f64; 3 * MAX_FLEX_LINKS],
        pub flex_tip_rotation_rad: [f64; 3 * MAX_FLEX_LINKS],
        /// Elastic energy of each flexible link [J].
        pub flex_elastic_energy_j: [f64; MAX_FLEX_LINKS],
        /// How far flexibility moves the end-effector: true pose against the rigid arm at the
        /// same joint positions [m], [rad].
        pub ee_flex_offset_m: f64,
        pub ee_flex_offset_rad: f64,
        /// Number of flexible links and of elastic coordinates in the arrays.
        pub n_flex_links: u32,
        pub n_elastic: u32,
        /// Elastic coordinates (beam joint angles [rad], stretches [m]) and their rates.
        pub elastic_position: [f64; MAX_ELASTIC],
        pub elastic_rate: [f64; MAX_ELASTIC],
        /// Target CoM position and velocity in O [m], [m/s] (zero unless contact pushed it).
        pub target_position_o: [f64; 3],
        pub target_velocity_o: [f64; 3],
        /// Contacts touching at this tick (the first `n_contacts` entries), and contact
        /// begins counted since the start.
        pub n_contacts: u32,
        pub _pad_contacts: u32,
        pub contact_begins: u64,
        /// The two bodies of each contact: robot link index, or [`CONTACT_BODY_TARGET`].
        pub contact_body_a: [u32; MAX_CONTACTS],
        pub contact_body_b: [u32; MAX_CONTACTS],
        /// Contact point (midway between the surfaces) in O [m], normal from a to b, and
        /// penetration depth [m].
        pub contact_point_o: [f64; 3 * MAX_CONTACTS],
        pub contact_normal_o: [f64; 3 * MAX_CONTACTS],
        pub contact_penetration_m: [f64; MAX_CONTACTS],
        /// Contact force on body b in O [N] (normal plus friction; a feels the opposite).
        pub contact_force_o: [f64; 3 * MAX_CONTACTS],
        /// The largest normal force of any contact since the previous tick [N] (a short
        /// impact between two ticks shows here).
        pub contact_peak_normal_force_n: f64,
        /// The faults active at this tick: bit i = the scenario's `[[faults]]` entry i.
        pub faults_active: u64,
    }
}

impl Truth {
    /// The truth before the first tick: every number zero.
    pub fn empty(n_joints: usize) -> Self {
        Self {
            header: Header::new(Kind::Truth, "", n_joints, 0, 0),
            ..bytemuck::Zeroable::zeroed()
        }
    }
}

message! {
    /// Flight-software telemetry, with every command: its own (estimated) view of the errors.
    pub struct Telemetry ("spacehil_Telemetry") log ("/telemetry", "The flight software's own (estimated) view, with every command.") {
        pub header: Header,
        /// Estimated end-effector error: along the capture axis [m], normal [m], attitude [rad].
        pub ee_error_axial_m: f64,
        pub ee_error_normal_m: f64,
        pub ee_error_attitude_rad: f64,
        /// Settle time per the success criterion [s], -1 while not settled.
        pub settle_time_s: f64,
        /// 1 while the errors have stayed within tolerance since the settle time.
        pub within_tolerance: u32,
        /// Where the flight software is in its task: a [`GncPhase`] (0 when it does not say).
        pub phase: u32,
        /// Estimated target attitude T -> O and rate in T [rad/s].
        pub target_q_t_to_o: [f64; 4],
        pub target_rate_t: [f64; 3],
        /// Desired end-effector pose in O.
        pub ee_desired_position_o: [f64; 3],
        pub ee_desired_q_to_o: [f64; 4],
    }
}

interface_enum! {
    /// Phases of the flight software's task, in [`Telemetry`]`.phase`; the recorder tells
    /// each change in the log's story. A controller that does not report them leaves 0.
    pub enum GncPhase (c "spacehil_gnc_phase", "SPACEHIL_PHASE_") {
        Unknown = 0,
        /// Navigation converging (the target's attitude filter not yet initialised): the
        /// arm holds its posture.
        Initialising = 1,
        /// Motion synchronization: tracking the capture frame at the standoff.
        Synchronizing = 2,
        /// Closing in: the standoff shrinking toward its approach value.
        Approaching = 3,
        /// The fingers closing on the handle.
        Closing = 4,
        /// The grasp detected (fingers stopped, squeezing): holding and detumbling the stack.
        Grasped = 5,
        /// A finger closed on nothing: the fingers open again, synchronizing.
        GraspMissed = 6,
        /// A joint-space task (`[gnc] task = "joint"`).
        JointControl = 7,
    }
}

impl GncPhase {
    /// What the phase means, for people.
    pub fn describe(&self) -> &'static str {
        match self {
            GncPhase::Unknown => "phase not reported",
            GncPhase::Initialising => "initialising: navigation converging, the arm holds",
            GncPhase::Synchronizing => "synchronizing: tracking the capture frame at the standoff",
            GncPhase::Approaching => "approaching: closing the standoff",
            GncPhase::Closing => "closing the fingers",
            GncPhase::Grasped => "grasp detected: holding and detumbling",
            GncPhase::GraspMissed => "grasp missed: fingers open, synchronizing",
            GncPhase::JointControl => "joint control",
        }
    }
}

interface_enum! {
    /// Kinds of [`Event`].
    pub enum EventKind (c "spacehil_event_kind", "SPACEHIL_EVENT_") {
        JointEffortSaturated = 1,
        BaseForceSaturated = 2,
        BaseTorqueSaturated = 3,
        JointPositionLimit = 4,
        JointVelocityLimit = 5,
        /// Two bodies began touching: `index` is the contact pair (summary order), `value` the
        /// normal approach speed [m/s].
        ContactBegin = 6,
        /// They separated: `value` is the contact's peak normal force [N], `limit` its
        /// duration [s].
        ContactEnd = 7,
        /// The adaptive integrator's statistics, published once at the end of a run: `index`
        /// 0 the steps (`value`) and rejected steps (`limit`), its text naming the method
        /// before a colon; 1 the smallest step [s] and its start [s]; 2 the end-effector's
        /// estimated error [m] and [rad]; 3 the derivative evaluations and the control
        /// periods stepped at the fixed step with contact near; 4 the largest step [s] and
        /// the steps forced beyond the tolerance at the smallest step; with a reference run
        /// (`run.error_reference`), 5 the end-effector's distance to it at the end [m] and
        /// [rad], 6 the largest over the run.
        IntegrationStats = 12,
        /// A command was rejected (wrong tick, NaN/Inf, wrong length, wrong version).
        CommandRejected = 10,
        /// Realtime: the command was not there by its deadline; the last one was held.
        DeadlineMiss = 11,
        /// A process without the right to took part (a Ready without the run's secret, a
        /// command from another publisher): ignored. `index` is its pid; the text says what.
        Intruder = 13,
        /// A scenario's fault began: `index` is its `[[faults]]` entry, `value` its start
        /// [s], `limit` its end [s] (-1: the run's end); the text names target and kind.
        FaultBegin = 14,
        /// That fault ended: `index` its entry, `value` its end [s].
        FaultEnd = 15,
    }
}

message! {
    /// A limit hit or a fault, at a tick.
    pub struct Event ("spacehil_Event") log ("/event", "A limit hit or a fault (kinds in bridge/README.md); text NUL-padded.") {
        pub header: Header,
        /// [`EventKind`].
        pub kind: u32,
        /// Joint index, or base axis 0..3.
        pub index: u32,
        /// The value that hit the limit (commanded effort, position, rate).
        pub value: f64,
        /// The limit.
        pub limit: f64,
        /// A sentence for people, NUL-padded.
        pub text: [u8; 96],
    }
}

interface_enum! {
    /// Why a run ended.
    pub enum EndReason (c "spacehil_end_reason", "SPACEHIL_END_") {
        Completed = 0,
        Fault = 1,
        PeerLost = 2,
    }
}

message! {
    /// Published by the plant when the run ends.
    pub struct End ("spacehil_End") log ("/end", "Why the run ended: 0 completed, 1 fault, 2 peer lost; text NUL-padded.") {
        pub header: Header,
        /// [`EndReason`].
        pub reason: u32,
        pub _pad: u32,
        pub text: [u8; 128],
    }
}

impl Elem for Header {
    const PRIM: Prim = Prim::Header;
    const COUNT: usize = 0;
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn text_is_formatted_nul_padded_and_cut_at_a_char_boundary() {
        let mut b = [0xffu8; 8];
        write_text(&mut b, format_args!("ab {}", 12));
        assert_eq!(name_str(&b), "ab 12");
        assert_eq!(&b[5..], &[0, 0, 0]);
        write_text(&mut b, format_args!("{}", "é".repeat(10)));
        assert_eq!(name_str(&b), "ééé", "7 bytes of room, 2 per char");
        assert_eq!(b[7], 0);
    }
}
