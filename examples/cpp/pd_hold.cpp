// A flight-software example in C++17 over the spacehil SDK's RAII wrapper: holds every
// joint at its first measured position (PD), and exits 0 when the run completed. A
// non-finite measured value (a failed sensor) is replaced by the last good one.
//
//   c++ -std=c++17 pd_hold.cpp $(pkg-config --cflags --libs spacehil_fsw) -o pd_hold_cpp
//   spacehil run config/scenarios/motion_sync.toml --gnc-cmd ./pd_hold_cpp
#include <array>
#include <cmath>
#include <cstdio>
#include <exception>

#include <spacehil_fsw.hpp>

int main(int argc, char **argv) {
    try {
        spacehil::Run run(argc > 1 ? argv[1] : nullptr);
        const spacehil_Hello hello = run.handshake();
        std::array<double, SPACEHIL_MAX_JOINTS> q0{}, q{}, qd{};
        bool first = true;
        unsigned long long commands = 0;
        while (auto m = run.next()) {
            const unsigned n = m->header.n;
            if (first) {
                for (unsigned i = 0; i < n; i++) q0[i] = m->joint_position[i];
                first = false;
            }
            if (m->header.tick == hello.ticks) continue;  // the last one needs no command
            spacehil_Command cmd{};
            for (unsigned i = 0; i < n; i++) {
                if (std::isfinite(m->joint_position[i])) q[i] = m->joint_position[i];
                if (std::isfinite(m->joint_rate[i])) qd[i] = m->joint_rate[i];
                cmd.joint_effort[i] = -10.0 * (q[i] - q0[i]) - 1.0 * qd[i];
            }
            run.send(cmd);
            commands++;
        }
        const bool completed = run.end().reason == SPACEHIL_END_COMPLETED;
        std::fprintf(stderr, "pd_hold_cpp: %llu commands; the run %s\n", commands,
                     completed ? "completed" : "did not complete");
        return completed ? 0 : 1;
    } catch (const std::exception &e) {
        std::fprintf(stderr, "error: pd_hold_cpp: %s\n", e.what());
        return 2;
    }
}
