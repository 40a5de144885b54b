/* spacehil flight-computer interface: message layouts (C mirror of bridge/src/msg.rs).
 *
 * Every message is a fixed-size, pointer-free struct starting with a spacehil_Header.
 * Services are iceoryx2 publish-subscribe services named "spacehil/<run_id>/<topic>", with
 * the iceoryx2 type names given next to each struct. See bridge/README.md for units,
 * frames and the lockstep protocol. A test compiles this header and checks every size and
 * offset against the Rust definitions.
 *
 * Frames: O = simulation frame (origin in free fall on the target's reference orbit, where
 * the target CoM starts and stays unless contact pushes it; inertial axes, = LVLH at t = 0); B = servicer
 * base frame (base CoM, base inertial axes); T = target body frame. Quaternions are
 * Hamilton [x, y, z, w], rotating the named frame into its parent.
 */
#ifndef SPACEHIL_H
#define SPACEHIL_H

#include <stdint.h>

#define SPACEHIL_MAX_JOINTS 16
#define SPACEHIL_MAX_FLEX_LINKS 4
#define SPACEHIL_MAX_ELASTIC 128
#define SPACEHIL_MAX_CONTACTS 8
#define SPACEHIL_CONTACT_BODY_TARGET 0xFFFFFFFFu
#define SPACEHIL_MAGIC 0x4C494853u /* "SHIL" little-endian */
#define SPACEHIL_INTERFACE_VERSION 4u
#define SPACEHIL_NAME_LEN 32
/* Hash of every layout below (see layout_hash() in msg.rs); sent in Hello and Ready. */
#define SPACEHIL_LAYOUT_HASH 0xcd1dad10e338da62ULL

enum spacehil_kind {
    SPACEHIL_HELLO = 1, SPACEHIL_READY = 2, SPACEHIL_MEASUREMENT = 3, SPACEHIL_TRUTH = 4,
    SPACEHIL_COMMAND = 5, SPACEHIL_EVENT = 6, SPACEHIL_END = 7, SPACEHIL_TELEMETRY = 8
};
enum spacehil_role { SPACEHIL_ROLE_PLANT = 1, SPACEHIL_ROLE_GNC = 2, SPACEHIL_ROLE_RECORDER = 3 };
enum spacehil_end_reason { SPACEHIL_END_COMPLETED = 0, SPACEHIL_END_FAULT = 1, SPACEHIL_END_PEER_LOST = 2 };

/* iceoryx2 type name "spacehil_Header" */
typedef struct {
    uint32_t magic;             /* SPACEHIL_MAGIC */
    uint32_t interface_version; /* SPACEHIL_INTERFACE_VERSION */
    uint32_t kind;              /* enum spacehil_kind */
    uint32_t n;                 /* joints used in the joint arrays */
    uint8_t run_id[SPACEHIL_NAME_LEN]; /* NUL-padded */
    uint64_t tick;              /* control tick */
    int64_t t_ns;               /* simulation time of that tick [ns] */
} spacehil_Header;

/* "spacehil_Hello", topic "hello": published by the plant until everyone is ready. */
typedef struct {
    spacehil_Header header;
    uint64_t layout_hash;       /* SPACEHIL_LAYOUT_HASH of the plant */
    uint64_t dt_ns;             /* plant step [ns] */
    uint64_t control_period_ns; /* control period [ns] */
    uint64_t ticks;             /* control ticks in the run */
    uint64_t seed;
    uint32_t pid;               /* plant process id */
    uint32_t realtime;          /* 0 lockstep, 1 realtime */
    uint32_t command_latency_ticks;
    uint32_t flags;             /* bit 0: a recorder is required; bit 1: authenticated run */
    uint64_t auth;              /* keyed BLAKE2b-64 of this message with auth = 0 (README) */
    uint8_t joint_names[SPACEHIL_MAX_JOINTS][SPACEHIL_NAME_LEN];
} spacehil_Hello;

/* "spacehil_Ready", topic "ready": a participant's answer to Hello. */
typedef struct {
    spacehil_Header header;
    uint64_t layout_hash;       /* SPACEHIL_LAYOUT_HASH of the participant */
    uint32_t role;              /* enum spacehil_role */
    uint32_t pid;
    uint64_t auth;              /* keyed BLAKE2b-64 of this message with auth = 0 (README) */
} spacehil_Ready;

/* "spacehil_Command", topic "command": for header.tick, held for one control period. */
typedef struct {
    spacehil_Header header;
    double joint_effort[SPACEHIL_MAX_JOINTS]; /* [N m] or [N] */
    double base_force_b[3];     /* in B [N] */
    double base_torque_b[3];    /* about the base CoM, in B [N m] */
} spacehil_Command;

/* "spacehil_Measurement", topic "measurement": sensor outputs at a tick. Each *_t_ns is
 * when the value was sampled (-1: no sample yet). */
typedef struct {
    spacehil_Header header;
    double joint_position[SPACEHIL_MAX_JOINTS]; /* encoders [rad or m] */
    int64_t joint_position_t_ns;
    double joint_rate[SPACEHIL_MAX_JOINTS];     /* [rad/s or m/s] */
    int64_t joint_rate_t_ns;
    double base_q_b_to_o[4];    /* star tracker [x y z w] */
    int64_t base_q_t_ns;
    double base_rate_b[3];      /* gyro, inertial rate in B [rad/s] */
    int64_t base_rate_t_ns;
    double base_position_o[3];  /* base CoM - target CoM, in O [m] */
    int64_t base_position_t_ns;
    double base_velocity_o[3];  /* [m/s] in O */
    int64_t base_velocity_t_ns;
    double target_position_b[3]; /* target CoM - base CoM, in B [m] */
    int64_t target_position_t_ns;
    double target_q_t_to_b[4];  /* [x y z w] */
    int64_t target_q_t_ns;
} spacehil_Measurement;

/* "spacehil_Truth", topic "truth": the true state at a tick (for logs, never for GNC). */
typedef struct {
    spacehil_Header header;
    double base_q_b_to_o[4];
    double base_position_o[3];
    double base_rate_b[3];
    double base_velocity_o[3];
    double joint_position[SPACEHIL_MAX_JOINTS];
    double joint_rate[SPACEHIL_MAX_JOINTS];
    double joint_effort_applied[SPACEHIL_MAX_JOINTS];
    double base_force_applied_b[3];
    double base_torque_applied_b[3];
    double target_q_t_to_o[4];
    double target_rate_t[3];
    double ee_position_o[3];
    double ee_q_to_o[4];
    double orbit_radius_m;
    double orbit_radius_rate_m_s;
    double orbit_theta_rad;
    double orbit_theta_rate_rad_s;
    double kinetic_energy;
    double linear_momentum_o[3];
    double angular_momentum_o[3];
    uint64_t limit_events;
    double ee_error_axial_m;    /* true EE error along the capture axis [m] */
    double ee_error_normal_m;   /* ... normal to it [m] */
    double ee_error_attitude_rad;
    double ee_desired_position_o[3]; /* capture frame + standoff, in O */
    double ee_desired_q_to_o[4];
    /* flexible links: tip displacement [m] and rotation vector [rad] against the rigid
     * tip, 3 per link, in the beam axes of the link's root (z along the beam) */
    double flex_tip_deflection_m[3 * SPACEHIL_MAX_FLEX_LINKS];
    double flex_tip_rotation_rad[3 * SPACEHIL_MAX_FLEX_LINKS];
    double flex_elastic_energy_j[SPACEHIL_MAX_FLEX_LINKS];
    double ee_flex_offset_m;    /* true EE vs the rigid arm at the same joint positions */
    double ee_flex_offset_rad;
    uint32_t n_flex_links;
    uint32_t n_elastic;
    double elastic_position[SPACEHIL_MAX_ELASTIC]; /* beam joint angles [rad], stretch [m] */
    double elastic_rate[SPACEHIL_MAX_ELASTIC];
    double target_position_o[3]; /* target CoM in O [m]: zero unless contact pushed it */
    double target_velocity_o[3];
    uint32_t n_contacts;         /* contacts touching at this tick */
    uint32_t _pad_contacts;
    uint64_t contact_begins;     /* contact begins since the start */
    uint32_t contact_body_a[SPACEHIL_MAX_CONTACTS]; /* URDF link index or ..._BODY_TARGET */
    uint32_t contact_body_b[SPACEHIL_MAX_CONTACTS];
    double contact_point_o[3 * SPACEHIL_MAX_CONTACTS];  /* [m] */
    double contact_normal_o[3 * SPACEHIL_MAX_CONTACTS]; /* unit, from a to b */
    double contact_penetration_m[SPACEHIL_MAX_CONTACTS];
    double contact_force_o[3 * SPACEHIL_MAX_CONTACTS];  /* on b [N]; a feels the opposite */
    double contact_peak_normal_force_n; /* largest since the previous tick [N] */
} spacehil_Truth;

/* "spacehil_Telemetry", topic "telemetry": the flight software's estimated errors, with
 * every command. */
typedef struct {
    spacehil_Header header;
    double ee_error_axial_m;
    double ee_error_normal_m;
    double ee_error_attitude_rad;
    double settle_time_s;       /* -1 while not settled */
    uint32_t within_tolerance;  /* 1 while within tolerance since the settle time */
    uint32_t _pad;
    double target_q_t_to_o[4];  /* estimated */
    double target_rate_t[3];    /* estimated [rad/s] */
    double ee_desired_position_o[3];
    double ee_desired_q_to_o[4];
} spacehil_Telemetry;

/* "spacehil_Event", topic "event": a limit hit or a fault. kind: 1 joint effort saturated,
 * 2 base force saturated, 3 base torque saturated, 4 joint position limit, 5 joint velocity
 * limit, 6 contact begin (index = pair, value = approach speed), 7 contact end (value =
 * peak normal force, limit = duration [s]), 10 command rejected, 11 deadline miss. */
typedef struct {
    spacehil_Header header;
    uint32_t kind;
    uint32_t index;             /* joint, or base axis 0..2 */
    double value;
    double limit;
    uint8_t text[96];
} spacehil_Event;

/* "spacehil_End", topic "end": the run is over. */
typedef struct {
    spacehil_Header header;
    uint32_t reason;            /* enum spacehil_end_reason */
    uint32_t _pad;
    uint8_t text[128];
} spacehil_End;

#endif
