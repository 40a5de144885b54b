# The spacehil flight-computer interface's messages as FPP types.
# GENERATED from spacehil's interface/src/messages.rs; do not edit (run
# `SPACEHIL_BLESS=1 cargo test -p spacehil-interface --test c_header` after a change).
# Units and frames: spacehil.h and bridge/README.md.

module Spacehil {

  @ Most joints a robot may have.
  constant MAX_JOINTS = 16

  @ Length of names (NUL-padded UTF-8).
  constant NAME_LEN = 32

  @ Sensors of the Measurement (entries of its stale array).
  constant SENSOR_COUNT = 9

  @ The interface version these types are of.
  constant INTERFACE_VERSION = 7

  @ Why a run ended.
  enum EndReason : U32 {
    COMPLETED = 0
    FAULT = 1
    PEER_LOST = 2
  }

  @ The first field of every message.
  struct Header {
    @ MAGIC.
    magic: U32
    @ INTERFACE_VERSION of the sender.
    interface_version: U32
    @ Kind.
    kind: U32
    @ Number of joints used in the joint arrays.
    n: U32
    @ Run id, NUL-padded.
    run_id: [NAME_LEN] U8
    @ Control tick the message belongs to.
    tick: U64
    @ Simulation time of that tick [ns] (tick * control_period_ns).
    t_ns: I64
  }

  @ What the sensors report at a control tick (after noise, quantization, rate and delay).
  @ Each *_t_ns is the time the value was sampled; -1 means no sample yet.
  struct Measurement {
    header: Header
    @ Joint encoders [rad or m].
    joint_position: [MAX_JOINTS] F64
    joint_position_t_ns: I64
    @ Joint rate sensors [rad/s or m/s].
    joint_rate: [MAX_JOINTS] F64
    joint_rate_t_ns: I64
    @ Joint torque sensors: the effort each joint applies [N m or N].
    joint_effort: [MAX_JOINTS] F64
    joint_effort_t_ns: I64
    @ Star tracker: base attitude B -> O, [x, y, z, w].
    base_q_b_to_o: [4] F64
    base_q_t_ns: I64
    @ Gyro: base angular velocity w.r.t. inertial space, in B [rad/s].
    base_rate_b: [3] F64
    base_rate_t_ns: I64
    @ Relative navigation: base CoM position in O [m] (O's origin is where the target
    @ CoM starts; it stays there unless contact pushes the target).
    base_position_o: [3] F64
    base_position_t_ns: I64
    @ Relative navigation: base CoM velocity in O [m/s].
    base_velocity_o: [3] F64
    base_velocity_t_ns: I64
    @ Camera/lidar: target CoM relative to the base CoM, in B [m].
    target_position_b: [3] F64
    target_position_t_ns: I64
    @ Camera/lidar: target attitude T -> B, [x, y, z, w].
    target_q_t_to_b: [4] F64
    target_q_t_ns: I64
    @ Per sensor (SensorId): bit i set when channel i gave no new sample (a sensor
    @ off, a sample dropped or slowed by a fault), its value the last it gave; a whole
    @ sensor so also shows in its *_t_ns not advancing.
    stale: [SENSOR_COUNT] U32
  }

  @ A command from the flight software for header.tick, held for one control period.
  struct Command {
    header: Header
    @ Joint torques [N m] or forces [N].
    joint_effort: [MAX_JOINTS] F64
    @ Base force, in B [N].
    base_force_b: [3] F64
    @ Base torque about the base CoM, in B [N m].
    base_torque_b: [3] F64
  }

  @ A Measurement, handed on as it came
  port MeasurementPort(m: Measurement)

  @ The command for the last Measurement
  port CommandPort(cmd: Command)

}
