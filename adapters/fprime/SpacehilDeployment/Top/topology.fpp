module SpacehilDeployment {

  topology SpacehilDeployment {

    instance spacehilLink
    instance jointHold
    instance tlmSend
    instance posixTime
    instance textLogger

    time connections instance posixTime

    text event connections instance textLogger

    telemetry connections instance tlmSend

    connections Flight {
      spacehilLink.measurementOut -> jointHold.measurementIn
      jointHold.commandOut -> spacehilLink.commandIn
    }

  }

}
