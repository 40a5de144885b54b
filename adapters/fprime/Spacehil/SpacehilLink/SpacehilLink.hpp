// SpacehilLink: a spacehil run's flight-software link as an F´ active component (see
// SpacehilLink.fpp). Its task makes every SDK call; nothing is allocated after the
// handshake, and every wait is bounded by the SDK.
#ifndef SPACEHIL_SPACEHIL_LINK_HPP
#define SPACEHIL_SPACEHIL_LINK_HPP

#include <spacehil_fsw.h>

#include <atomic>
#include <cstddef>

#include "Spacehil/SpacehilLink/SpacehilLinkComponentAc.hpp"

namespace Spacehil {

class SpacehilLink : public SpacehilLinkComponentBase {
  public:
    //! What the flight software's process should exit with once finished().
    enum ExitStatus : int {
        EXIT_COMPLETED = 0,  //!< the run completed
        EXIT_RUN_FAILED = 1,  //!< the plant ended it with a fault or lost a peer
        EXIT_LINK_FAILED = 2,  //!< the run could not be joined, or the link broke
    };

    explicit SpacehilLink(const char* compName);
    ~SpacehilLink() override;

    //! Queues the flight loop on this component's task: joins run `runId` (nullptr: the
    //! SPACEHIL_RUN_ID that `spacehil run` sets; it must outlive the run) and flies it to
    //! its end. Call once, after the task is started.
    void fly(const char* runId = nullptr);

    //! The flight loop has ended (the run ended or the link failed); any thread may ask.
    bool finished() const;

    //! The ExitStatus, valid once finished().
    int exitStatus() const;

    //! What ended the flight loop, as one line for the process's exit (valid once
    //! finished()): "the run completed", "the plant ended the run: ..." or "handshake
    //! failed (-3): ...".
    const char* statusText() const;

  private:
    void commandIn_handler(FwIndexType portNum, const Spacehil::Command& cmd) override;
    void flyRun_internalInterfaceHandler() override;

    //! The flight loop between the handshake and the run's end; returns the ExitStatus.
    int flyJoined(spacehil_fsw* link);
    //! Says that `stage` failed with `code`, with the SDK's last error.
    void linkFailed(const char* stage, int code, const spacehil_fsw* link);
    //! Records one response time [us] and writes the telemetry of the tick.
    void recordResponse(U64 tick, F64 responseUs);

    const char* m_runId = nullptr;
    char m_statusText[320] = "the flight loop has not ended";
    std::atomic<bool> m_finished{false};
    std::atomic<int> m_exitStatus{EXIT_LINK_FAILED};

    //! The messages of the tick being handled: members, not on the task's stack.
    spacehil_Hello m_hello;
    spacehil_Measurement m_measurement;
    spacehil_End m_end;
    spacehil_Command m_command;
    Spacehil::Measurement m_measurementFpp;
    bool m_commanded = false;

    U64 m_commandsSent = 0;
    F64 m_responseSumUs = 0.0;
    F64 m_responseMaxUs = 0.0;
};

}  // namespace Spacehil

#endif
