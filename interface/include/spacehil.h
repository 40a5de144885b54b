/* spacehil flight-computer interface: the message layouts.
 *
 * GENERATED from interface/src/messages.rs; do not edit (run
 * `SPACEHIL_BLESS=1 cargo test -p spacehil-interface` after changing the declarations).
 *
 * Every message is a fixed-size, pointer-free struct starting with a spacehil_Header.
 * Services are iceoryx2 publish-subscribe services named "spacehil/<run_id>/<topic>", with
 * the iceoryx2 type names given next to each struct. See bridge/README.md for units, frames
 * and the lockstep protocol.
 *
 * Frames: O = simulation frame (origin in free fall on the target's reference orbit, where
 * the target CoM starts and stays unless contact pushes it; inertial axes, = LVLH at t = 0);
 * B = servicer base frame (base CoM, base inertial axes); T = target body frame. Quaternions
 * are Hamilton [x, y, z, w], rotating the named frame into its parent.
 */
#ifndef SPACEHIL_H
#define SPACEHIL_H

#include <stdint.h>

/* Most joints a robot may have. */
#define SPACEHIL_MAX_JOINTS 16
/* Flexible links the truth stream carries. */
#define SPACEHIL_MAX_FLEX_LINKS 4
/* Elastic coordinates the truth stream carries. */
#define SPACEHIL_MAX_ELASTIC 128
/* Contacts the truth stream carries at a tick. */
#define SPACEHIL_MAX_CONTACTS 8
/* Length of names (NUL-padded UTF-8). */
#define SPACEHIL_NAME_LEN 32
/* Sensors of the Measurement (entries of its stale array). */
#define SPACEHIL_SENSOR_COUNT 9
/* Most faults a scenario may have (bits of Truth.faults_active). */
#define SPACEHIL_MAX_FAULTS 64
/* The contact body index of the target. */
#define SPACEHIL_CONTACT_BODY_TARGET 0xFFFFFFFFu
/* "SHIL" little-endian. */
#define SPACEHIL_MAGIC 0x4C494853u
/* Bumped on any change of meaning or layout. */
#define SPACEHIL_INTERFACE_VERSION 7u
/* Hello.flags: a recorder is required. */
#define SPACEHIL_HELLO_RECORDER 1u
/* Hello.flags: only holders of the run's secret may join. */
#define SPACEHIL_HELLO_AUTHENTICATED 2u
/* Hash of every layout below; sent in Hello and Ready. */
#define SPACEHIL_LAYOUT_HASH 0x6febc656eed4d8c2ULL

/* What a message is. */
enum spacehil_kind {
    SPACEHIL_HELLO = 1,
    SPACEHIL_READY = 2,
    SPACEHIL_MEASUREMENT = 3,
    SPACEHIL_TRUTH = 4,
    SPACEHIL_COMMAND = 5,
    SPACEHIL_EVENT = 6,
    SPACEHIL_END = 7,
    SPACEHIL_TELEMETRY = 8,
};

/* Who a participant is. */
enum spacehil_role {
    SPACEHIL_ROLE_PLANT = 1,
    SPACEHIL_ROLE_GNC = 2,
    SPACEHIL_ROLE_RECORDER = 3,
};

/* Why a run ended. */
enum spacehil_end_reason {
    SPACEHIL_END_COMPLETED = 0,
    SPACEHIL_END_FAULT = 1,
    SPACEHIL_END_PEER_LOST = 2,
};

/* Kinds of Event. */
enum spacehil_event_kind {
    SPACEHIL_EVENT_JOINT_EFFORT_SATURATED = 1,
    SPACEHIL_EVENT_BASE_FORCE_SATURATED = 2,
    SPACEHIL_EVENT_BASE_TORQUE_SATURATED = 3,
    SPACEHIL_EVENT_JOINT_POSITION_LIMIT = 4,
    SPACEHIL_EVENT_JOINT_VELOCITY_LIMIT = 5,
    /* Two bodies began touching: index is the contact pair (summary order), value the
     * normal approach speed [m/s]. */
    SPACEHIL_EVENT_CONTACT_BEGIN = 6,
    /* They separated: value is the contact's peak normal force [N], limit its
     * duration [s]. */
    SPACEHIL_EVENT_CONTACT_END = 7,
    /* The adaptive integrator's statistics, published once at the end of a run: index
     * 0 the steps (value) and rejected steps (limit), its text naming the method
     * before a colon; 1 the smallest step [s] and its start [s]; 2 the end-effector's
     * estimated error [m] and [rad]; 3 the derivative evaluations and the control
     * periods stepped at the fixed step with contact near; 4 the largest step [s] and
     * the steps forced beyond the tolerance at the smallest step; with a reference run
     * (run.error_reference), 5 the end-effector's distance to it at the end [m] and
     * [rad], 6 the largest over the run. */
    SPACEHIL_EVENT_INTEGRATION_STATS = 12,
    /* A command was rejected (wrong tick, NaN/Inf, wrong length, wrong version). */
    SPACEHIL_EVENT_COMMAND_REJECTED = 10,
    /* Realtime: the command was not there by its deadline; the last one was held. */
    SPACEHIL_EVENT_DEADLINE_MISS = 11,
    /* A process without the right to took part (a Ready without the run's secret, a
     * command from another publisher): ignored. index is its pid; the text says what. */
    SPACEHIL_EVENT_INTRUDER = 13,
    /* A scenario's fault began: index is its [[faults]] entry, value its start
     * [s], limit its end [s] (-1: the run's end); the text names target and kind. */
    SPACEHIL_EVENT_FAULT_BEGIN = 14,
    /* That fault ended: index its entry, value its end [s]. */
    SPACEHIL_EVENT_FAULT_END = 15,
};

/* Phases of the flight software's task, in Telemetry.phase; the recorder tells
 * each change in the log's story. A controller that does not report them leaves 0. */
enum spacehil_gnc_phase {
    SPACEHIL_PHASE_UNKNOWN = 0,
    /* Navigation converging (the target's attitude filter not yet initialised): the
     * arm holds its posture. */
    SPACEHIL_PHASE_INITIALISING = 1,
    /* Motion synchronization: tracking the capture frame at the standoff. */
    SPACEHIL_PHASE_SYNCHRONIZING = 2,
    /* Closing in: the standoff shrinking toward its approach value. */
    SPACEHIL_PHASE_APPROACHING = 3,
    /* The fingers closing on the handle. */
    SPACEHIL_PHASE_CLOSING = 4,
    /* The grasp detected (fingers stopped, squeezing): holding and detumbling the stack. */
    SPACEHIL_PHASE_GRASPED = 5,
    /* A finger closed on nothing: the fingers open again, synchronizing. */
    SPACEHIL_PHASE_GRASP_MISSED = 6,
    /* A joint-space task ([gnc] task = "joint"). */
    SPACEHIL_PHASE_JOINT_CONTROL = 7,
};

/* A sensor of the Measurement: the index of its entry in Measurement::stale. */
enum spacehil_sensor {
    SPACEHIL_SENSOR_JOINT_ENCODERS = 0,
    SPACEHIL_SENSOR_JOINT_RATES = 1,
    SPACEHIL_SENSOR_JOINT_TORQUES = 2,
    SPACEHIL_SENSOR_STAR_TRACKER = 3,
    SPACEHIL_SENSOR_GYRO = 4,
    SPACEHIL_SENSOR_BASE_POSITION = 5,
    SPACEHIL_SENSOR_BASE_VELOCITY = 6,
    SPACEHIL_SENSOR_TARGET_POSITION = 7,
    SPACEHIL_SENSOR_TARGET_ATTITUDE = 8,
};

/* The first field of every message.
 * iceoryx2 type name "spacehil_Header". */
typedef struct {
    /* MAGIC. */
    uint32_t magic;
    /* INTERFACE_VERSION of the sender. */
    uint32_t interface_version;
    /* Kind. */
    uint32_t kind;
    /* Number of joints used in the joint arrays. */
    uint32_t n;
    /* Run id, NUL-padded. */
    uint8_t run_id[SPACEHIL_NAME_LEN];
    /* Control tick the message belongs to. */
    uint64_t tick;
    /* Simulation time of that tick [ns] (tick * control_period_ns). */
    int64_t t_ns;
} spacehil_Header;

/* Published by the plant until every required participant is ready.
 * iceoryx2 type name "spacehil_Hello", topic "hello". */
typedef struct {
    spacehil_Header header;
    /* layout_hash of the sender. */
    uint64_t layout_hash;
    /* Plant step [ns]. */
    uint64_t dt_ns;
    /* Control period [ns]. */
    uint64_t control_period_ns;
    /* Control ticks in the run. */
    uint64_t ticks;
    uint64_t seed;
    /* Plant process id. */
    uint32_t pid;
    /* 0 lockstep, 1 realtime. */
    uint32_t realtime;
    /* Ticks between a command's tick and the tick it is applied at. */
    uint32_t command_latency_ticks;
    /* Bit 0: a recorder is required. Bit 1: the run is authenticated (see auth). */
    uint32_t flags;
    /* Keyed BLAKE2b-64 of this message with auth = 0, keyed by the run's secret
     * (SPACEHIL_RUN_SECRET); 0 in an unauthenticated run and in logs. */
    uint64_t auth;
    /* Joint names in joint order. */
    uint8_t joint_names[SPACEHIL_MAX_JOINTS][SPACEHIL_NAME_LEN];
} spacehil_Hello;

/* A participant's answer to Hello.
 * iceoryx2 type name "spacehil_Ready", topic "ready". */
typedef struct {
    spacehil_Header header;
    uint64_t layout_hash;
    /* Role. */
    uint32_t role;
    uint32_t pid;
    /* Keyed BLAKE2b-64 of this message with auth = 0 (as in Hello). */
    uint64_t auth;
} spacehil_Ready;

/* A command from the flight software for header.tick, held for one control period.
 * iceoryx2 type name "spacehil_Command", topic "command". */
typedef struct {
    spacehil_Header header;
    /* Joint torques [N m] or forces [N]. */
    double joint_effort[SPACEHIL_MAX_JOINTS];
    /* Base force, in B [N]. */
    double base_force_b[3];
    /* Base torque about the base CoM, in B [N m]. */
    double base_torque_b[3];
} spacehil_Command;

/* What the sensors report at a control tick (after noise, quantization, rate and delay).
 * Each *_t_ns is the time the value was sampled; -1 means no sample yet.
 * iceoryx2 type name "spacehil_Measurement", topic "measurement". */
typedef struct {
    spacehil_Header header;
    /* Joint encoders [rad or m]. */
    double joint_position[SPACEHIL_MAX_JOINTS];
    int64_t joint_position_t_ns;
    /* Joint rate sensors [rad/s or m/s]. */
    double joint_rate[SPACEHIL_MAX_JOINTS];
    int64_t joint_rate_t_ns;
    /* Joint torque sensors: the effort each joint applies [N m or N]. */
    double joint_effort[SPACEHIL_MAX_JOINTS];
    int64_t joint_effort_t_ns;
    /* Star tracker: base attitude B -> O, [x, y, z, w]. */
    double base_q_b_to_o[4];
    int64_t base_q_t_ns;
    /* Gyro: base angular velocity w.r.t. inertial space, in B [rad/s]. */
    double base_rate_b[3];
    int64_t base_rate_t_ns;
    /* Relative navigation: base CoM position in O [m] (O's origin is where the target
     * CoM starts; it stays there unless contact pushes the target). */
    double base_position_o[3];
    int64_t base_position_t_ns;
    /* Relative navigation: base CoM velocity in O [m/s]. */
    double base_velocity_o[3];
    int64_t base_velocity_t_ns;
    /* Camera/lidar: target CoM relative to the base CoM, in B [m]. */
    double target_position_b[3];
    int64_t target_position_t_ns;
    /* Camera/lidar: target attitude T -> B, [x, y, z, w]. */
    double target_q_t_to_b[4];
    int64_t target_q_t_ns;
    /* Per sensor (SensorId): bit i set when channel i gave no new sample (a sensor
     * off, a sample dropped or slowed by a fault), its value the last it gave; a whole
     * sensor so also shows in its *_t_ns not advancing. */
    uint32_t stale[SPACEHIL_SENSOR_COUNT];
    uint32_t _pad;
} spacehil_Measurement;

/* The true state at a control tick, for logging and analysis only (never for the GNC).
 * iceoryx2 type name "spacehil_Truth", topic "truth". */
typedef struct {
    spacehil_Header header;
    /* Base attitude B -> O, [x, y, z, w]. */
    double base_q_b_to_o[4];
    /* Base CoM position in O [m]. */
    double base_position_o[3];
    /* Base angular velocity (inertial) in B [rad/s]. */
    double base_rate_b[3];
    /* Base CoM velocity in O [m/s]. */
    double base_velocity_o[3];
    double joint_position[SPACEHIL_MAX_JOINTS];
    double joint_rate[SPACEHIL_MAX_JOINTS];
    /* Efforts applied at this tick (held command after saturation, plus limit reactions). */
    double joint_effort_applied[SPACEHIL_MAX_JOINTS];
    double base_force_applied_b[3];
    double base_torque_applied_b[3];
    /* Target attitude T -> O, [x, y, z, w]. */
    double target_q_t_to_o[4];
    /* Target angular velocity (inertial) in T [rad/s]. */
    double target_rate_t[3];
    /* End-effector frame origin in O [m] and its attitude -> O [x, y, z, w]. */
    double ee_position_o[3];
    double ee_q_to_o[4];
    /* Reference orbit: radius [m], radial rate [m/s], angle from perigee [rad], its rate. */
    double orbit_radius_m;
    double orbit_radius_rate_m_s;
    double orbit_theta_rad;
    double orbit_theta_rate_rad_s;
    /* Servicer kinetic energy [J], linear and angular momentum (about O's origin) in O. */
    double kinetic_energy;
    double linear_momentum_o[3];
    double angular_momentum_o[3];
    /* Limit hits counted since the start. */
    uint64_t limit_events;
    /* True end-effector error against the desired pose (capture frame + standoff): along
     * the capture axis [m], normal to it [m], attitude angle [rad]. */
    double ee_error_axial_m;
    double ee_error_normal_m;
    double ee_error_attitude_rad;
    /* The desired end-effector pose in O. */
    double ee_desired_position_o[3];
    double ee_desired_q_to_o[4];
    /* Flexible links (in scenario order), 3 numbers each: the tip's displacement from
     * the rigid link's tip [m] and its rotation vector [rad] (z = twist), in the beam axes
     * of the link's root (z along the beam). */
    double flex_tip_deflection_m[3 * SPACEHIL_MAX_FLEX_LINKS];
    double flex_tip_rotation_rad[3 * SPACEHIL_MAX_FLEX_LINKS];
    /* Elastic energy of each flexible link [J]. */
    double flex_elastic_energy_j[SPACEHIL_MAX_FLEX_LINKS];
    /* How far flexibility moves the end-effector: true pose against the rigid arm at the
     * same joint positions [m], [rad]. */
    double ee_flex_offset_m;
    double ee_flex_offset_rad;
    /* Number of flexible links and of elastic coordinates in the arrays. */
    uint32_t n_flex_links;
    uint32_t n_elastic;
    /* Elastic coordinates (beam joint angles [rad], stretches [m]) and their rates. */
    double elastic_position[SPACEHIL_MAX_ELASTIC];
    double elastic_rate[SPACEHIL_MAX_ELASTIC];
    /* Target CoM position and velocity in O [m], [m/s] (zero unless contact pushed it). */
    double target_position_o[3];
    double target_velocity_o[3];
    /* Contacts touching at this tick (the first n_contacts entries), and contact
     * begins counted since the start. */
    uint32_t n_contacts;
    uint32_t _pad_contacts;
    uint64_t contact_begins;
    /* The two bodies of each contact: robot link index, or CONTACT_BODY_TARGET. */
    uint32_t contact_body_a[SPACEHIL_MAX_CONTACTS];
    uint32_t contact_body_b[SPACEHIL_MAX_CONTACTS];
    /* Contact point (midway between the surfaces) in O [m], normal from a to b, and
     * penetration depth [m]. */
    double contact_point_o[3 * SPACEHIL_MAX_CONTACTS];
    double contact_normal_o[3 * SPACEHIL_MAX_CONTACTS];
    double contact_penetration_m[SPACEHIL_MAX_CONTACTS];
    /* Contact force on body b in O [N] (normal plus friction; a feels the opposite). */
    double contact_force_o[3 * SPACEHIL_MAX_CONTACTS];
    /* The largest normal force of any contact since the previous tick [N] (a short
     * impact between two ticks shows here). */
    double contact_peak_normal_force_n;
    /* The faults active at this tick: bit i = the scenario's [[faults]] entry i. */
    uint64_t faults_active;
} spacehil_Truth;

/* Flight-software telemetry, with every command: its own (estimated) view of the errors.
 * iceoryx2 type name "spacehil_Telemetry", topic "telemetry". */
typedef struct {
    spacehil_Header header;
    /* Estimated end-effector error: along the capture axis [m], normal [m], attitude [rad]. */
    double ee_error_axial_m;
    double ee_error_normal_m;
    double ee_error_attitude_rad;
    /* Settle time per the success criterion [s], -1 while not settled. */
    double settle_time_s;
    /* 1 while the errors have stayed within tolerance since the settle time. */
    uint32_t within_tolerance;
    /* Where the flight software is in its task: a GncPhase (0 when it does not say). */
    uint32_t phase;
    /* Estimated target attitude T -> O and rate in T [rad/s]. */
    double target_q_t_to_o[4];
    double target_rate_t[3];
    /* Desired end-effector pose in O. */
    double ee_desired_position_o[3];
    double ee_desired_q_to_o[4];
} spacehil_Telemetry;

/* A limit hit or a fault, at a tick.
 * iceoryx2 type name "spacehil_Event", topic "event". */
typedef struct {
    spacehil_Header header;
    /* EventKind. */
    uint32_t kind;
    /* Joint index, or base axis 0..3. */
    uint32_t index;
    /* The value that hit the limit (commanded effort, position, rate). */
    double value;
    /* The limit. */
    double limit;
    /* A sentence for people, NUL-padded. */
    uint8_t text[96];
} spacehil_Event;

/* Published by the plant when the run ends.
 * iceoryx2 type name "spacehil_End", topic "end". */
typedef struct {
    spacehil_Header header;
    /* EndReason. */
    uint32_t reason;
    uint32_t _pad;
    uint8_t text[128];
} spacehil_End;

#endif
