// SpacehilLink: see SpacehilLink.hpp and SpacehilLink.fpp.
#include "Spacehil/SpacehilLink/SpacehilLink.hpp"

#include <time.h>

#include <cstdio>
#include <cstring>

#include "Spacehil/Types/SpacehilConvert.hpp"

namespace Spacehil {

namespace {

//! This host's monotonic clock [us].
F64 nowUs() {
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return static_cast<F64>(t.tv_sec) * 1e6 + static_cast<F64>(t.tv_nsec) * 1e-3;
}

//! A NUL-padded byte array of the interface as a C string (always terminated).
void copyText(char* out, size_t outSize, const uint8_t* in, size_t inSize) {
    size_t n = 0;
    while (n < inSize && n + 1 < outSize && in[n] != 0) {
        out[n] = static_cast<char>(in[n]);
        n++;
    }
    out[n] = '\0';
}

}  // namespace

SpacehilLink::SpacehilLink(const char* compName) : SpacehilLinkComponentBase(compName) {
    std::memset(&m_hello, 0, sizeof m_hello);
    std::memset(&m_measurement, 0, sizeof m_measurement);
    std::memset(&m_end, 0, sizeof m_end);
    std::memset(&m_command, 0, sizeof m_command);
}

SpacehilLink::~SpacehilLink() {}

void SpacehilLink::fly(const char* runId) {
    m_runId = runId;
    this->flyRun_internalInterfaceInvoke();
}

bool SpacehilLink::finished() const {
    return m_finished.load();
}

int SpacehilLink::exitStatus() const {
    return m_exitStatus.load();
}

const char* SpacehilLink::statusText() const {
    return m_statusText;
}

void SpacehilLink::commandIn_handler(FwIndexType portNum, const Spacehil::Command& cmd) {
    (void)portNum;
    toC(cmd, m_command);
    m_commanded = true;
}

void SpacehilLink::flyRun_internalInterfaceHandler() {
    spacehil_fsw* link = nullptr;
    int status = EXIT_LINK_FAILED;
    int rc = spacehil_fsw_open(&link, m_runId);
    if (rc != SPACEHIL_FSW_OK) {
        linkFailed("open", rc, link);
    } else if ((rc = spacehil_fsw_handshake(link, &m_hello, SPACEHIL_FSW_DEFAULT_TIMEOUT)) !=
               SPACEHIL_FSW_OK) {
        linkFailed("handshake", rc, link);
    } else {
        status = flyJoined(link);
    }
    spacehil_fsw_close(link);
    m_exitStatus.store(status);
    m_finished.store(true);
}

int SpacehilLink::flyJoined(spacehil_fsw* link) {
    char runId[SPACEHIL_NAME_LEN + 1];
    copyText(runId, sizeof runId, m_hello.header.run_id, sizeof m_hello.header.run_id);
    this->log_ACTIVITY_HI_RunJoined(Fw::LogStringArg(runId), m_hello.ticks,
                                    static_cast<F64>(m_hello.control_period_ns) * 1e-6,
                                    m_hello.header.n, m_hello.realtime != 0);
    U64 handedOn = 0;
    for (;;) {
        const int rc = spacehil_fsw_next(link, &m_measurement, &m_end, SPACEHIL_FSW_DEFAULT_TIMEOUT);
        if (rc == SPACEHIL_FSW_END) {
            char text[sizeof m_end.text + 1];
            copyText(text, sizeof text, m_end.text, sizeof m_end.text);
            const EndReason reason(static_cast<EndReason::T>(m_end.reason));
            this->log_ACTIVITY_HI_RunEnded(reason, Fw::LogStringArg(text), handedOn);
            if (m_end.reason == SPACEHIL_END_COMPLETED) {
                std::snprintf(m_statusText, sizeof m_statusText, "the run completed");
            } else {
                std::snprintf(m_statusText, sizeof m_statusText, "the plant ended the run: %s (%s)",
                              m_end.reason == SPACEHIL_END_FAULT ? "fault" : "peer lost", text);
            }
            break;
        }
        if (rc != SPACEHIL_FSW_MEASUREMENT) {
            linkFailed("next", rc, link);
            return EXIT_LINK_FAILED;
        }
        const F64 arrivedUs = nowUs();
        const U64 tick = m_measurement.header.tick;
        fromC(m_measurement, m_measurementFpp);
        m_commanded = false;
        if (this->isConnected_measurementOut_OutputPort(0)) {
            this->measurementOut_out(0, m_measurementFpp);
        }
        handedOn++;
        if (tick == m_hello.ticks) {
            continue;  // the last Measurement needs no command
        }
        if (!m_commanded) {
            this->log_WARNING_HI_NoCommand(tick);
            std::memset(&m_command, 0, sizeof m_command);
        }
        const int sent = spacehil_fsw_send_command(link, &m_command);
        if (sent != SPACEHIL_FSW_OK) {
            linkFailed("send", sent, link);
            return EXIT_LINK_FAILED;
        }
        recordResponse(tick, nowUs() - arrivedUs);
    }
    const F64 meanUs = m_commandsSent > 0 ? m_responseSumUs / static_cast<F64>(m_commandsSent) : 0.0;
    this->log_ACTIVITY_LO_ResponseSummary(m_commandsSent, meanUs, m_responseMaxUs);
    return m_end.reason == SPACEHIL_END_COMPLETED ? EXIT_COMPLETED : EXIT_RUN_FAILED;
}

void SpacehilLink::linkFailed(const char* stage, int code, const spacehil_fsw* link) {
    const char* text = link != nullptr ? spacehil_fsw_last_error(link) : "no handle";
    this->log_WARNING_HI_LinkFailed(Fw::LogStringArg(stage), code, Fw::LogStringArg(text));
    std::snprintf(m_statusText, sizeof m_statusText, "%s failed (%d): %s", stage, code, text);
}

void SpacehilLink::recordResponse(U64 tick, F64 responseUs) {
    m_commandsSent++;
    m_responseSumUs += responseUs;
    if (responseUs > m_responseMaxUs) {
        m_responseMaxUs = responseUs;
    }
    this->tlmWrite_Tick(tick);
    this->tlmWrite_ResponseTime(responseUs);
    this->tlmWrite_ResponseTimeMax(m_responseMaxUs);
    this->tlmWrite_CommandsSent(m_commandsSent);
}

}  // namespace Spacehil
