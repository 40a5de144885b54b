module SpacehilDeployment {

  # ----------------------------------------------------------------------
  # Active component instances
  # ----------------------------------------------------------------------

  @ The link to the spacehil run, on a flight task's usual 64 KiB stack
  instance spacehilLink: Spacehil.SpacehilLink base id 0x0100 \
    queue size 4 \
    stack size 64 * 1024

  @ Holds the latest telemetry (add a downlink to send it to a ground station)
  instance tlmSend: Svc.TlmChan base id 0x0200 \
    queue size 10 \
    stack size 64 * 1024

  # ----------------------------------------------------------------------
  # Passive component instances
  # ----------------------------------------------------------------------

  @ The flight law
  instance jointHold: Spacehil.JointHold base id 0x1000

  instance posixTime: Svc.PosixTime base id 0x1100

  @ Prints every event on the console (which `spacehil run` keeps with the run's log)
  instance textLogger: Svc.PassiveTextLogger base id 0x1200

}
