module Spacehil {

  @ The link to a spacehil run: on this component's own task it joins the run as its
  @ flight software (open, handshake), hands each Measurement on through measurementOut and
  @ sends the command that comes back through commandIn, until the run ends. Start the
  @ task, then call fly(). A task stack of 64 KiB is enough (the SDK's calls need 32 KiB).
  active component SpacehilLink {

    # ----------------------------------------------------------------------
    # The flight software's ports
    # ----------------------------------------------------------------------

    @ Each Measurement of the run, on this component's task, in tick order
    output port measurementOut: MeasurementPort

    @ The command for the Measurement being handed on: call it from measurementOut's
    @ handler (synchronously, on the same task). The last one of a tick counts.
    sync input port commandIn: CommandPort

    @ The whole flight loop, run on this component's task (queued by fly())
    internal port flyRun()

    # ----------------------------------------------------------------------
    # Events
    # ----------------------------------------------------------------------

    @ The plant's Hello was accepted: the run is joined
    event RunJoined(
                     runId: string size 32 @< The run id
                     ticks: U64 @< Control ticks in the run
                     periodMs: F64 @< Control period [ms]
                     joints: U32 @< Joints of the robot
                     realtime: bool @< The plant paces the run by the wall clock
                   ) \
      severity activity high \
      format "joined run {}: {} ticks of {.3f} ms, {} joints, realtime {}"

    @ The plant ended the run
    event RunEnded(
                    reason: EndReason @< Why
                    message: string size 128 @< The plant's words
                    ticks: U64 @< Measurements handed on
                  ) \
      severity activity high \
      format "the run ended: {} ({}); {} measurements handed on"

    @ The link failed: the run could not be joined or was lost
    event LinkFailed(
                      stage: string size 16 @< open, handshake, next or send
                      code: I32 @< The SDK's return code
                      message: string size 200 @< The SDK's last error
                    ) \
      severity warning high \
      format "{} failed ({}): {}"

    @ measurementOut's handler sent no command: zero effort was sent so the run goes on
    event NoCommand(
                     tick: U64 @< The Measurement's tick
                   ) \
      severity warning high \
      format "no command for tick {}: zero effort sent" \
      throttle 10

    @ How fast the flight software answered, over the run
    event ResponseSummary(
                           commands: U64 @< Commands sent
                           meanUs: F64 @< Mean response [us]
                           maxUs: F64 @< Longest response [us]
                         ) \
      severity activity low \
      format "{} commands; response mean {.1f} us, max {.1f} us"

    # ----------------------------------------------------------------------
    # Telemetry
    # ----------------------------------------------------------------------

    @ The tick of the last Measurement
    telemetry Tick: U64

    @ From the Measurement's arrival to its command sent [us] (this host's monotonic clock)
    telemetry ResponseTime: F64 format "{.1f} us"

    @ The longest response so far [us]
    telemetry ResponseTimeMax: F64 format "{.1f} us"

    @ Commands sent
    telemetry CommandsSent: U64

    # ----------------------------------------------------------------------
    # Special ports
    # ----------------------------------------------------------------------

    event port logOut

    text event port logTextOut

    time get port timeCaller

    telemetry port tlmOut

  }

}
