module Spacehil {

  @ A joint-hold law: holds every joint at its first measured position (PD, effort
  @ -kp (q - q0) - kd qd, kp 10, kd 1). A non-finite measured value (a failed sensor) is
  @ replaced by the last good one. Answers each Measurement at once, on the caller's task.
  passive component JointHold {

    @ Each Measurement
    sync input port measurementIn: MeasurementPort

    @ The command for it
    output port commandOut: CommandPort

  }

}
