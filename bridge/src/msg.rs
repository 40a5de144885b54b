//! Message layouts of the flight-computer interface (mirrored in `include/spacehil.h`).
//!
//! Every message is `#[repr(C)]`, fixed size, pointer-free and starts with a [`Header`].
//! Frames: O is the simulation frame (its origin in free fall on the target's reference
//! orbit, where the target's CoM starts and stays unless contact pushes it; axes fixed in
//! inertial space, parallel to LVLH at t = 0); B the servicer base frame (base CoM, the base link's
//! inertial axes); T the target body frame. Quaternions are Hamilton `[x, y, z, w]`
//! rotating the named body frame into its parent (`q_b_to_o` maps B vectors into O).
//! Joint arrays are in the robot's joint order; the first `header.n` entries are used.

use bytemuck::{Pod, Zeroable};
use iceoryx2::prelude::ZeroCopySend;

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
pub const INTERFACE_VERSION: u32 = 4;
/// Length of names (run id, joint names, texts are longer), NUL-padded UTF-8.
pub const NAME_LEN: usize = 32;

/// What a message is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u32)]
pub enum Kind {
    Hello = 1,
    Ready = 2,
    Measurement = 3,
    Truth = 4,
    Command = 5,
    Event = 6,
    End = 7,
    Telemetry = 8,
}

/// Who a participant is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u32)]
pub enum Role {
    Plant = 1,
    Gnc = 2,
    Recorder = 3,
}

impl Role {
    pub fn from_u32(v: u32) -> Option<Role> {
        match v {
            1 => Some(Role::Plant),
            2 => Some(Role::Gnc),
            3 => Some(Role::Recorder),
            _ => None,
        }
    }

    pub fn as_str(&self) -> &'static str {
        match self {
            Role::Plant => "plant",
            Role::Gnc => "gnc",
            Role::Recorder => "recorder",
        }
    }
}

/// The first field of every message.
#[derive(Clone, Copy, Debug, PartialEq, ZeroCopySend, Pod, Zeroable)]
#[type_name("spacehil_Header")]
#[repr(C)]
pub struct Header {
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

/// A NUL-padded fixed array as a string.
pub fn name_str(b: &[u8]) -> String {
    let end = b.iter().position(|&c| c == 0).unwrap_or(b.len());
    String::from_utf8_lossy(&b[..end]).to_string()
}

/// [`Hello::flags`]: a recorder is required.
pub const HELLO_RECORDER: u32 = 1;
/// [`Hello::flags`]: only participants holding the run's secret may join.
pub const HELLO_AUTHENTICATED: u32 = 2;

/// Published by the plant until every required participant is ready.
#[derive(Clone, Copy, Debug, PartialEq, ZeroCopySend, Pod, Zeroable)]
#[type_name("spacehil_Hello")]
#[repr(C)]
pub struct Hello {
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

/// A participant's answer to [`Hello`].
#[derive(Clone, Copy, Debug, PartialEq, ZeroCopySend, Pod, Zeroable)]
#[type_name("spacehil_Ready")]
#[repr(C)]
pub struct Ready {
    pub header: Header,
    pub layout_hash: u64,
    /// [`Role`].
    pub role: u32,
    pub pid: u32,
    /// Keyed BLAKE2b-64 of this message with `auth` = 0 (as in [`Hello`]).
    pub auth: u64,
}

/// A command from the flight software for `header.tick`, held for one control period.
#[derive(Clone, Copy, Debug, PartialEq, ZeroCopySend, Pod, Zeroable)]
#[type_name("spacehil_Command")]
#[repr(C)]
pub struct Command {
    pub header: Header,
    /// Joint torques [N m] or forces [N].
    pub joint_effort: [f64; MAX_JOINTS],
    /// Base force, in B [N].
    pub base_force_b: [f64; 3],
    /// Base torque about the base CoM, in B [N m].
    pub base_torque_b: [f64; 3],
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

/// What the sensors report at a control tick (after noise, quantization, rate and delay).
/// Each `*_t_ns` is the time the value was sampled; -1 means no sample yet.
#[derive(Clone, Copy, Debug, PartialEq, ZeroCopySend, Pod, Zeroable)]
#[type_name("spacehil_Measurement")]
#[repr(C)]
pub struct Measurement {
    pub header: Header,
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
#[derive(Clone, Copy, Debug, PartialEq, ZeroCopySend, Pod, Zeroable)]
#[type_name("spacehil_Truth")]
#[repr(C)]
pub struct Truth {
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
}

/// Flight-software telemetry, with every command: its own (estimated) view of the errors.
#[derive(Clone, Copy, Debug, PartialEq, ZeroCopySend, Pod, Zeroable)]
#[type_name("spacehil_Telemetry")]
#[repr(C)]
pub struct Telemetry {
    pub header: Header,
    /// Estimated end-effector error: along the capture axis [m], normal [m], attitude [rad].
    pub ee_error_axial_m: f64,
    pub ee_error_normal_m: f64,
    pub ee_error_attitude_rad: f64,
    /// Settle time per the success criterion [s], -1 while not settled.
    pub settle_time_s: f64,
    /// 1 while the errors have stayed within tolerance since the settle time.
    pub within_tolerance: u32,
    pub _pad: u32,
    /// Estimated target attitude T -> O and rate in T [rad/s].
    pub target_q_t_to_o: [f64; 4],
    pub target_rate_t: [f64; 3],
    /// Desired end-effector pose in O.
    pub ee_desired_position_o: [f64; 3],
    pub ee_desired_q_to_o: [f64; 4],
}

/// Kinds of [`Event`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u32)]
pub enum EventKind {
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
    /// A command was rejected (wrong tick, NaN/Inf, wrong length, wrong version).
    CommandRejected = 10,
    /// Realtime: the command was not there by its deadline; the last one was held.
    DeadlineMiss = 11,
}

/// A limit hit or a fault, at a tick.
#[derive(Clone, Copy, Debug, PartialEq, ZeroCopySend, Pod, Zeroable)]
#[type_name("spacehil_Event")]
#[repr(C)]
pub struct Event {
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

/// Why a run ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u32)]
pub enum EndReason {
    Completed = 0,
    Fault = 1,
    PeerLost = 2,
}

/// Published by the plant when the run ends.
#[derive(Clone, Copy, Debug, PartialEq, ZeroCopySend, Pod, Zeroable)]
#[type_name("spacehil_End")]
#[repr(C)]
pub struct End {
    pub header: Header,
    /// [`EndReason`].
    pub reason: u32,
    pub _pad: u32,
    pub text: [u8; 128],
}

/// `(type, size, [(field, offset)])` of one message.
pub type Layout = (&'static str, usize, Vec<(&'static str, usize)>);

/// `(type, size, [(field, offset)])` of every message, in a fixed order: what the layout
/// hash covers and what the C header must reproduce.
pub fn layouts() -> Vec<Layout> {
    use std::mem::{offset_of, size_of};
    macro_rules! layout {
        ($t:ident, $($f:ident),*) => {
            (stringify!($t), size_of::<$t>(), vec![$((stringify!($f), offset_of!($t, $f))),*])
        };
    }
    vec![
        layout!(
            Header,
            magic,
            interface_version,
            kind,
            n,
            run_id,
            tick,
            t_ns
        ),
        layout!(
            Hello,
            header,
            layout_hash,
            dt_ns,
            control_period_ns,
            ticks,
            seed,
            pid,
            realtime,
            command_latency_ticks,
            flags,
            auth,
            joint_names
        ),
        layout!(Ready, header, layout_hash, role, pid, auth),
        layout!(Command, header, joint_effort, base_force_b, base_torque_b),
        layout!(
            Measurement,
            header,
            joint_position,
            joint_position_t_ns,
            joint_rate,
            joint_rate_t_ns,
            base_q_b_to_o,
            base_q_t_ns,
            base_rate_b,
            base_rate_t_ns,
            base_position_o,
            base_position_t_ns,
            base_velocity_o,
            base_velocity_t_ns,
            target_position_b,
            target_position_t_ns,
            target_q_t_to_b,
            target_q_t_ns
        ),
        layout!(
            Truth,
            header,
            base_q_b_to_o,
            base_position_o,
            base_rate_b,
            base_velocity_o,
            joint_position,
            joint_rate,
            joint_effort_applied,
            base_force_applied_b,
            base_torque_applied_b,
            target_q_t_to_o,
            target_rate_t,
            ee_position_o,
            ee_q_to_o,
            orbit_radius_m,
            orbit_radius_rate_m_s,
            orbit_theta_rad,
            orbit_theta_rate_rad_s,
            kinetic_energy,
            linear_momentum_o,
            angular_momentum_o,
            limit_events,
            ee_error_axial_m,
            ee_error_normal_m,
            ee_error_attitude_rad,
            ee_desired_position_o,
            ee_desired_q_to_o,
            flex_tip_deflection_m,
            flex_tip_rotation_rad,
            flex_elastic_energy_j,
            ee_flex_offset_m,
            ee_flex_offset_rad,
            n_flex_links,
            n_elastic,
            elastic_position,
            elastic_rate,
            target_position_o,
            target_velocity_o,
            n_contacts,
            _pad_contacts,
            contact_begins,
            contact_body_a,
            contact_body_b,
            contact_point_o,
            contact_normal_o,
            contact_penetration_m,
            contact_force_o,
            contact_peak_normal_force_n
        ),
        layout!(
            Telemetry,
            header,
            ee_error_axial_m,
            ee_error_normal_m,
            ee_error_attitude_rad,
            settle_time_s,
            within_tolerance,
            _pad,
            target_q_t_to_o,
            target_rate_t,
            ee_desired_position_o,
            ee_desired_q_to_o
        ),
        layout!(Event, header, kind, index, value, limit, text),
        layout!(End, header, reason, _pad, text),
    ]
}

/// FNV-1a over [`INTERFACE_VERSION`], [`MAX_JOINTS`] and every message's size and field
/// offsets: equal hashes mean peers agree on every byte.
pub fn layout_hash() -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut eat = |bytes: &[u8]| {
        for &b in bytes {
            h ^= b as u64;
            h = h.wrapping_mul(0x0000_0100_0000_01b3);
        }
    };
    eat(&INTERFACE_VERSION.to_le_bytes());
    eat(&(MAX_JOINTS as u64).to_le_bytes());
    eat(&(MAX_FLEX_LINKS as u64).to_le_bytes());
    eat(&(MAX_ELASTIC as u64).to_le_bytes());
    eat(&(MAX_CONTACTS as u64).to_le_bytes());
    for (name, size, fields) in layouts() {
        eat(name.as_bytes());
        eat(&(size as u64).to_le_bytes());
        for (f, off) in fields {
            eat(f.as_bytes());
            eat(&(off as u64).to_le_bytes());
        }
    }
    h
}

/// The bytes of a message (every message is `Pod`: `repr(C)`, padding-free, any bit
/// pattern valid).
pub fn bytes_of<T: Pod>(m: &T) -> &[u8] {
    bytemuck::bytes_of(m)
}

/// FNV-1a, continued from `h`, over `bytes`: a digest of a message stream.
pub fn digest(mut h: u64, bytes: &[u8]) -> u64 {
    for &b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// [`digest`] over a message's bytes except the run id (so runs of the same stream under
/// different ids agree).
pub fn digest_message<T: Pod>(h: u64, m: &T) -> u64 {
    let b = bytes_of(m);
    let run_id = std::mem::offset_of!(Header, run_id);
    digest(digest(h, &b[..run_id]), &b[run_id + NAME_LEN..])
}

/// The digest of an empty stream.
pub const DIGEST_START: u64 = 0xcbf2_9ce4_8422_2325;
