"""spacehil flight-computer interface: the message layouts as ctypes structures.

GENERATED from interface/src/messages.rs, like spacehil.h; do not edit (run
`SPACEHIL_BLESS=1 cargo test -p spacehil-fsw` after changing the declarations).

Every message is a fixed-size, pointer-free struct starting with a Header. `type_name()`
gives the iceoryx2 type name. Frames and units: bridge/README.md. Importing this module
loads no library.
"""

import ctypes
import enum

MAX_JOINTS = 16
"""Most joints a robot may have."""
MAX_FLEX_LINKS = 4
"""Flexible links the truth stream carries."""
MAX_ELASTIC = 128
"""Elastic coordinates the truth stream carries."""
MAX_CONTACTS = 8
"""Contacts the truth stream carries at a tick."""
NAME_LEN = 32
"""Length of names (NUL-padded UTF-8)."""
SENSOR_COUNT = 9
"""Sensors of the Measurement (entries of its stale array)."""
MAX_FAULTS = 64
"""Most faults a scenario may have (bits of Truth.faults_active)."""
CONTACT_BODY_TARGET = 0xffffffff
"""The contact body index of the target."""
MAGIC = 0x4c494853
""""SHIL" little-endian."""
INTERFACE_VERSION = 7
"""Bumped on any change of meaning or layout."""
HELLO_RECORDER = 1
"""Hello.flags: a recorder is required."""
HELLO_AUTHENTICATED = 2
"""Hello.flags: only holders of the run's secret may join."""
LAYOUT_HASH = 0x6febc656eed4d8c2
"""Hash of every layout below; sent in Hello and Ready."""


class Kind(enum.IntEnum):
    """What a message is."""

    HELLO = 1
    READY = 2
    MEASUREMENT = 3
    TRUTH = 4
    COMMAND = 5
    EVENT = 6
    END = 7
    TELEMETRY = 8


class Role(enum.IntEnum):
    """Who a participant is."""

    PLANT = 1
    GNC = 2
    RECORDER = 3


class EndReason(enum.IntEnum):
    """Why a run ended."""

    COMPLETED = 0
    FAULT = 1
    PEER_LOST = 2


class EventKind(enum.IntEnum):
    """Kinds of Event."""

    JOINT_EFFORT_SATURATED = 1
    BASE_FORCE_SATURATED = 2
    BASE_TORQUE_SATURATED = 3
    JOINT_POSITION_LIMIT = 4
    JOINT_VELOCITY_LIMIT = 5
    CONTACT_BEGIN = 6
    """Two bodies began touching: index is the contact pair (summary order), value the normal approach speed [m/s]."""
    CONTACT_END = 7
    """They separated: value is the contact's peak normal force [N], limit its duration [s]."""
    INTEGRATION_STATS = 12
    """The adaptive integrator's statistics, published once at the end of a run: index 0 the steps (value) and rejected steps (limit), its text naming the method before a colon; 1 the smallest step [s] and its start [s]; 2 the end-effector's estimated error [m] and [rad]; 3 the derivative evaluations and the control periods stepped at the fixed step with contact near; 4 the largest step [s] and the steps forced beyond the tolerance at the smallest step; with a reference run (run.error_reference), 5 the end-effector's distance to it at the end [m] and [rad], 6 the largest over the run."""
    COMMAND_REJECTED = 10
    """A command was rejected (wrong tick, NaN/Inf, wrong length, wrong version)."""
    DEADLINE_MISS = 11
    """Realtime: the command was not there by its deadline; the last one was held."""
    INTRUDER = 13
    """A process without the right to took part (a Ready without the run's secret, a command from another publisher): ignored. index is its pid; the text says what."""
    FAULT_BEGIN = 14
    """A scenario's fault began: index is its [[faults]] entry, value its start [s], limit its end [s] (-1: the run's end); the text names target and kind."""
    FAULT_END = 15
    """That fault ended: index its entry, value its end [s]."""


class GncPhase(enum.IntEnum):
    """Phases of the flight software's task, in Telemetry.phase; the recorder tells each change in the log's story. A controller that does not report them leaves 0."""

    UNKNOWN = 0
    INITIALISING = 1
    """Navigation converging (the target's attitude filter not yet initialised): the arm holds its posture."""
    SYNCHRONIZING = 2
    """Motion synchronization: tracking the capture frame at the standoff."""
    APPROACHING = 3
    """Closing in: the standoff shrinking toward its approach value."""
    CLOSING = 4
    """The fingers closing on the handle."""
    GRASPED = 5
    """The grasp detected (fingers stopped, squeezing): holding and detumbling the stack."""
    GRASP_MISSED = 6
    """A finger closed on nothing: the fingers open again, synchronizing."""
    JOINT_CONTROL = 7
    """A joint-space task ([gnc] task = "joint")."""


class Sensor(enum.IntEnum):
    """A sensor of the Measurement: the index of its entry in Measurement::stale."""

    JOINT_ENCODERS = 0
    JOINT_RATES = 1
    JOINT_TORQUES = 2
    STAR_TRACKER = 3
    GYRO = 4
    BASE_POSITION = 5
    BASE_VELOCITY = 6
    TARGET_POSITION = 7
    TARGET_ATTITUDE = 8


class Header(ctypes.Structure):
    """The first field of every message."""

    SIZE = 64
    OFFSETS = (0, 4, 8, 12, 16, 48, 56,)
    _fields_ = [
        # MAGIC.
        ("magic", ctypes.c_uint32),
        # INTERFACE_VERSION of the sender.
        ("interface_version", ctypes.c_uint32),
        # Kind.
        ("kind", ctypes.c_uint32),
        # Number of joints used in the joint arrays.
        ("n", ctypes.c_uint32),
        # Run id, NUL-padded.
        ("run_id", ctypes.c_uint8 * NAME_LEN),
        # Control tick the message belongs to.
        ("tick", ctypes.c_uint64),
        # Simulation time of that tick [ns] (tick * control_period_ns).
        ("t_ns", ctypes.c_int64),
    ]

    @staticmethod
    def type_name():
        return "spacehil_Header"


class Hello(ctypes.Structure):
    """Published by the plant until every required participant is ready."""

    SIZE = 640
    OFFSETS = (0, 64, 72, 80, 88, 96, 104, 108, 112, 116, 120, 128,)
    _fields_ = [
        ("header", Header),
        # layout_hash of the sender.
        ("layout_hash", ctypes.c_uint64),
        # Plant step [ns].
        ("dt_ns", ctypes.c_uint64),
        # Control period [ns].
        ("control_period_ns", ctypes.c_uint64),
        # Control ticks in the run.
        ("ticks", ctypes.c_uint64),
        ("seed", ctypes.c_uint64),
        # Plant process id.
        ("pid", ctypes.c_uint32),
        # 0 lockstep, 1 realtime.
        ("realtime", ctypes.c_uint32),
        # Ticks between a command's tick and the tick it is applied at.
        ("command_latency_ticks", ctypes.c_uint32),
        # Bit 0: a recorder is required. Bit 1: the run is authenticated (see auth).
        ("flags", ctypes.c_uint32),
        # Keyed BLAKE2b-64 of this message with auth = 0, keyed by the run's secret (SPACEHIL_RUN_SECRET); 0 in an unauthenticated run and in logs.
        ("auth", ctypes.c_uint64),
        # Joint names in joint order.
        ("joint_names", (ctypes.c_uint8 * NAME_LEN) * MAX_JOINTS),
    ]

    @staticmethod
    def type_name():
        return "spacehil_Hello"


class Ready(ctypes.Structure):
    """A participant's answer to Hello."""

    SIZE = 88
    OFFSETS = (0, 64, 72, 76, 80,)
    _fields_ = [
        ("header", Header),
        ("layout_hash", ctypes.c_uint64),
        # Role.
        ("role", ctypes.c_uint32),
        ("pid", ctypes.c_uint32),
        # Keyed BLAKE2b-64 of this message with auth = 0 (as in Hello).
        ("auth", ctypes.c_uint64),
    ]

    @staticmethod
    def type_name():
        return "spacehil_Ready"


class Command(ctypes.Structure):
    """A command from the flight software for header.tick, held for one control period."""

    SIZE = 240
    OFFSETS = (0, 64, 192, 216,)
    _fields_ = [
        ("header", Header),
        # Joint torques [N m] or forces [N].
        ("joint_effort", ctypes.c_double * MAX_JOINTS),
        # Base force, in B [N].
        ("base_force_b", ctypes.c_double * 3),
        # Base torque about the base CoM, in B [N m].
        ("base_torque_b", ctypes.c_double * 3),
    ]

    @staticmethod
    def type_name():
        return "spacehil_Command"


class Measurement(ctypes.Structure):
    """What the sensors report at a control tick (after noise, quantization, rate and delay). Each *_t_ns is the time the value was sampled; -1 means no sample yet."""

    SIZE = 720
    OFFSETS = (0, 64, 192, 200, 328, 336, 464, 472, 504, 512, 536, 544, 568, 576, 600, 608, 632, 640, 672, 680, 716,)
    _fields_ = [
        ("header", Header),
        # Joint encoders [rad or m].
        ("joint_position", ctypes.c_double * MAX_JOINTS),
        ("joint_position_t_ns", ctypes.c_int64),
        # Joint rate sensors [rad/s or m/s].
        ("joint_rate", ctypes.c_double * MAX_JOINTS),
        ("joint_rate_t_ns", ctypes.c_int64),
        # Joint torque sensors: the effort each joint applies [N m or N].
        ("joint_effort", ctypes.c_double * MAX_JOINTS),
        ("joint_effort_t_ns", ctypes.c_int64),
        # Star tracker: base attitude B -> O, [x, y, z, w].
        ("base_q_b_to_o", ctypes.c_double * 4),
        ("base_q_t_ns", ctypes.c_int64),
        # Gyro: base angular velocity w.r.t. inertial space, in B [rad/s].
        ("base_rate_b", ctypes.c_double * 3),
        ("base_rate_t_ns", ctypes.c_int64),
        # Relative navigation: base CoM position in O [m] (O's origin is where the target CoM starts; it stays there unless contact pushes the target).
        ("base_position_o", ctypes.c_double * 3),
        ("base_position_t_ns", ctypes.c_int64),
        # Relative navigation: base CoM velocity in O [m/s].
        ("base_velocity_o", ctypes.c_double * 3),
        ("base_velocity_t_ns", ctypes.c_int64),
        # Camera/lidar: target CoM relative to the base CoM, in B [m].
        ("target_position_b", ctypes.c_double * 3),
        ("target_position_t_ns", ctypes.c_int64),
        # Camera/lidar: target attitude T -> B, [x, y, z, w].
        ("target_q_t_to_b", ctypes.c_double * 4),
        ("target_q_t_ns", ctypes.c_int64),
        # Per sensor (SensorId): bit i set when channel i gave no new sample (a sensor off, a sample dropped or slowed by a fault), its value the last it gave; a whole sensor so also shows in its *_t_ns not advancing.
        ("stale", ctypes.c_uint32 * SENSOR_COUNT),
        ("_pad", ctypes.c_uint32),
    ]

    @staticmethod
    def type_name():
        return "spacehil_Measurement"


class Truth(ctypes.Structure):
    """The true state at a control tick, for logging and analysis only (never for the GNC)."""

    SIZE = 3968
    OFFSETS = (0, 64, 96, 120, 144, 168, 296, 424, 552, 576, 600, 632, 656, 680, 712, 720, 728, 736, 744, 752, 776, 800, 808, 816, 824, 832, 856, 888, 984, 1080, 1112, 1120, 1128, 1132, 1136, 2160, 3184, 3208, 3232, 3236, 3240, 3248, 3280, 3312, 3504, 3696, 3760, 3952, 3960,)
    _fields_ = [
        ("header", Header),
        # Base attitude B -> O, [x, y, z, w].
        ("base_q_b_to_o", ctypes.c_double * 4),
        # Base CoM position in O [m].
        ("base_position_o", ctypes.c_double * 3),
        # Base angular velocity (inertial) in B [rad/s].
        ("base_rate_b", ctypes.c_double * 3),
        # Base CoM velocity in O [m/s].
        ("base_velocity_o", ctypes.c_double * 3),
        ("joint_position", ctypes.c_double * MAX_JOINTS),
        ("joint_rate", ctypes.c_double * MAX_JOINTS),
        # Efforts applied at this tick (held command after saturation, plus limit reactions).
        ("joint_effort_applied", ctypes.c_double * MAX_JOINTS),
        ("base_force_applied_b", ctypes.c_double * 3),
        ("base_torque_applied_b", ctypes.c_double * 3),
        # Target attitude T -> O, [x, y, z, w].
        ("target_q_t_to_o", ctypes.c_double * 4),
        # Target angular velocity (inertial) in T [rad/s].
        ("target_rate_t", ctypes.c_double * 3),
        # End-effector frame origin in O [m] and its attitude -> O [x, y, z, w].
        ("ee_position_o", ctypes.c_double * 3),
        ("ee_q_to_o", ctypes.c_double * 4),
        # Reference orbit: radius [m], radial rate [m/s], angle from perigee [rad], its rate.
        ("orbit_radius_m", ctypes.c_double),
        ("orbit_radius_rate_m_s", ctypes.c_double),
        ("orbit_theta_rad", ctypes.c_double),
        ("orbit_theta_rate_rad_s", ctypes.c_double),
        # Servicer kinetic energy [J], linear and angular momentum (about O's origin) in O.
        ("kinetic_energy", ctypes.c_double),
        ("linear_momentum_o", ctypes.c_double * 3),
        ("angular_momentum_o", ctypes.c_double * 3),
        # Limit hits counted since the start.
        ("limit_events", ctypes.c_uint64),
        # True end-effector error against the desired pose (capture frame + standoff): along the capture axis [m], normal to it [m], attitude angle [rad].
        ("ee_error_axial_m", ctypes.c_double),
        ("ee_error_normal_m", ctypes.c_double),
        ("ee_error_attitude_rad", ctypes.c_double),
        # The desired end-effector pose in O.
        ("ee_desired_position_o", ctypes.c_double * 3),
        ("ee_desired_q_to_o", ctypes.c_double * 4),
        # Flexible links (in scenario order), 3 numbers each: the tip's displacement from the rigid link's tip [m] and its rotation vector [rad] (z = twist), in the beam axes of the link's root (z along the beam).
        ("flex_tip_deflection_m", ctypes.c_double * (3 * MAX_FLEX_LINKS)),
        ("flex_tip_rotation_rad", ctypes.c_double * (3 * MAX_FLEX_LINKS)),
        # Elastic energy of each flexible link [J].
        ("flex_elastic_energy_j", ctypes.c_double * MAX_FLEX_LINKS),
        # How far flexibility moves the end-effector: true pose against the rigid arm at the same joint positions [m], [rad].
        ("ee_flex_offset_m", ctypes.c_double),
        ("ee_flex_offset_rad", ctypes.c_double),
        # Number of flexible links and of elastic coordinates in the arrays.
        ("n_flex_links", ctypes.c_uint32),
        ("n_elastic", ctypes.c_uint32),
        # Elastic coordinates (beam joint angles [rad], stretches [m]) and their rates.
        ("elastic_position", ctypes.c_double * MAX_ELASTIC),
        ("elastic_rate", ctypes.c_double * MAX_ELASTIC),
        # Target CoM position and velocity in O [m], [m/s] (zero unless contact pushed it).
        ("target_position_o", ctypes.c_double * 3),
        ("target_velocity_o", ctypes.c_double * 3),
        # Contacts touching at this tick (the first n_contacts entries), and contact begins counted since the start.
        ("n_contacts", ctypes.c_uint32),
        ("_pad_contacts", ctypes.c_uint32),
        ("contact_begins", ctypes.c_uint64),
        # The two bodies of each contact: robot link index, or CONTACT_BODY_TARGET.
        ("contact_body_a", ctypes.c_uint32 * MAX_CONTACTS),
        ("contact_body_b", ctypes.c_uint32 * MAX_CONTACTS),
        # Contact point (midway between the surfaces) in O [m], normal from a to b, and penetration depth [m].
        ("contact_point_o", ctypes.c_double * (3 * MAX_CONTACTS)),
        ("contact_normal_o", ctypes.c_double * (3 * MAX_CONTACTS)),
        ("contact_penetration_m", ctypes.c_double * MAX_CONTACTS),
        # Contact force on body b in O [N] (normal plus friction; a feels the opposite).
        ("contact_force_o", ctypes.c_double * (3 * MAX_CONTACTS)),
        # The largest normal force of any contact since the previous tick [N] (a short impact between two ticks shows here).
        ("contact_peak_normal_force_n", ctypes.c_double),
        # The faults active at this tick: bit i = the scenario's [[faults]] entry i.
        ("faults_active", ctypes.c_uint64),
    ]

    @staticmethod
    def type_name():
        return "spacehil_Truth"


class Telemetry(ctypes.Structure):
    """Flight-software telemetry, with every command: its own (estimated) view of the errors."""

    SIZE = 216
    OFFSETS = (0, 64, 72, 80, 88, 96, 100, 104, 136, 160, 184,)
    _fields_ = [
        ("header", Header),
        # Estimated end-effector error: along the capture axis [m], normal [m], attitude [rad].
        ("ee_error_axial_m", ctypes.c_double),
        ("ee_error_normal_m", ctypes.c_double),
        ("ee_error_attitude_rad", ctypes.c_double),
        # Settle time per the success criterion [s], -1 while not settled.
        ("settle_time_s", ctypes.c_double),
        # 1 while the errors have stayed within tolerance since the settle time.
        ("within_tolerance", ctypes.c_uint32),
        # Where the flight software is in its task: a GncPhase (0 when it does not say).
        ("phase", ctypes.c_uint32),
        # Estimated target attitude T -> O and rate in T [rad/s].
        ("target_q_t_to_o", ctypes.c_double * 4),
        ("target_rate_t", ctypes.c_double * 3),
        # Desired end-effector pose in O.
        ("ee_desired_position_o", ctypes.c_double * 3),
        ("ee_desired_q_to_o", ctypes.c_double * 4),
    ]

    @staticmethod
    def type_name():
        return "spacehil_Telemetry"


class Event(ctypes.Structure):
    """A limit hit or a fault, at a tick."""

    SIZE = 184
    OFFSETS = (0, 64, 68, 72, 80, 88,)
    _fields_ = [
        ("header", Header),
        # EventKind.
        ("kind", ctypes.c_uint32),
        # Joint index, or base axis 0..3.
        ("index", ctypes.c_uint32),
        # The value that hit the limit (commanded effort, position, rate).
        ("value", ctypes.c_double),
        # The limit.
        ("limit", ctypes.c_double),
        # A sentence for people, NUL-padded.
        ("text", ctypes.c_uint8 * 96),
    ]

    @staticmethod
    def type_name():
        return "spacehil_Event"


class End(ctypes.Structure):
    """Published by the plant when the run ends."""

    SIZE = 200
    OFFSETS = (0, 64, 68, 72,)
    _fields_ = [
        ("header", Header),
        # EndReason.
        ("reason", ctypes.c_uint32),
        ("_pad", ctypes.c_uint32),
        ("text", ctypes.c_uint8 * 128),
    ]

    @staticmethod
    def type_name():
        return "spacehil_End"


MESSAGES = (Header, Hello, Ready, Command, Measurement, Truth, Telemetry, Event, End,)
"""Every message, in the order the layout hash covers them."""

for _m in MESSAGES:
    _offsets = tuple(getattr(_m, _f[0]).offset for _f in _m._fields_)
    if ctypes.sizeof(_m) != _m.SIZE or _offsets != _m.OFFSETS:
        raise ImportError(f"spacehil_fsw.messages: {_m.__name__} is laid out differently from spacehil.h here (an unusual ctypes ABI)")
