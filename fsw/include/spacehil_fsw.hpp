// spacehil flight-software SDK for C++17: a header-only RAII wrapper over spacehil_fsw.h.
//
//   spacehil::Run run;                       // opens SPACEHIL_RUN_ID (or Run run{"id"})
//   spacehil_Hello hello = run.handshake();
//   while (auto m = run.next()) {            // empty once the plant ends the run
//       spacehil_Command cmd{};
//       ... fill cmd.joint_effort[0..m->header.n] ...
//       if (m->header.tick < hello.ticks) run.send(cmd);
//   }
//   return run.end().reason == SPACEHIL_END_COMPLETED ? 0 : 1;
//
// Errors are thrown as spacehil::Error (what() is the SDK's text, code() its return code).
#ifndef SPACEHIL_FSW_HPP
#define SPACEHIL_FSW_HPP

#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>

#include "spacehil_fsw.h"

namespace spacehil {

/// A failed SDK call.
class Error : public std::runtime_error {
  public:
    Error(int code, const std::string &what) : std::runtime_error(what), code_(code) {}
    int code() const noexcept { return code_; }

  private:
    int code_;
};

/// The connection to one run, closed when it goes out of scope.
class Run {
  public:
    /// Opens `run_id`, or SPACEHIL_RUN_ID when it is null.
    explicit Run(const char *run_id = nullptr) {
        int rc = spacehil_fsw_open(&h_, run_id);
        if (rc != SPACEHIL_FSW_OK) {
            Error e(rc, std::string("spacehil: open: ") + spacehil_fsw_last_error(h_));
            spacehil_fsw_close(h_);
            throw e;
        }
    }
    Run(const Run &) = delete;
    Run &operator=(const Run &) = delete;
    Run(Run &&o) noexcept : h_(o.h_), end_(o.end_) { o.h_ = nullptr; }
    ~Run() { spacehil_fsw_close(h_); }

    /// Waits for the plant's Hello and answers Ready.
    spacehil_Hello handshake(uint32_t timeout_ms = SPACEHIL_FSW_DEFAULT_TIMEOUT) {
        spacehil_Hello hello{};
        check(spacehil_fsw_handshake(h_, &hello, timeout_ms), "handshake");
        return hello;
    }

    /// The next Measurement, or none once the run has ended (see end()).
    std::optional<spacehil_Measurement> next(uint32_t timeout_ms = SPACEHIL_FSW_DEFAULT_TIMEOUT) {
        spacehil_Measurement m{};
        int rc = spacehil_fsw_next(h_, &m, &end_, timeout_ms);
        if (rc == SPACEHIL_FSW_MEASUREMENT) return m;
        if (rc == SPACEHIL_FSW_END) return std::nullopt;
        if (rc == SPACEHIL_FSW_TIMEOUT) throw Error(rc, "spacehil: next: timed out");
        check(rc, "next");
        return std::nullopt;
    }

    /// The command for the last measurement.
    void send(const spacehil_Command &cmd) { check(spacehil_fsw_send_command(h_, &cmd), "command"); }

    /// Telemetry for the last measurement's tick (before its command).
    void send(const spacehil_Telemetry &t) { check(spacehil_fsw_send_telemetry(h_, &t), "telemetry"); }

    /// How the run ended (valid once next() returned none).
    const spacehil_End &end() const noexcept { return end_; }

  private:
    void check(int rc, const char *what) {
        if (rc < 0) throw Error(rc, std::string("spacehil: ") + what + ": " + spacehil_fsw_last_error(h_));
    }

    spacehil_fsw *h_ = nullptr;
    spacehil_End end_{};
};

}  // namespace spacehil

#endif  // SPACEHIL_FSW_HPP
