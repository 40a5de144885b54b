#!/usr/bin/env python3
"""A flight-software example in Python over the spacehil SDK (the spacehil_fsw package):
holds every joint at the position of the first measurement with a PD law,
tau = -kp (q - q0) - kd q_dot, and exits when the plant ends the run (0 if it completed).
A non-finite measured value (a failed sensor) is replaced by the last good one.

    pip install ./fsw/python
    SPACEHIL_FSW_LIB=PREFIX/lib/libspacehil_fsw.so \
        spacehil run config/scenarios/motion_sync.toml --gnc-cmd "python3 examples/python/pd_hold.py"
"""

import math
import sys

import spacehil_fsw as fsw

KP, KD = 10.0, 1.0


def main():
    try:
        with fsw.Run(sys.argv[1] if len(sys.argv) > 1 else None) as run:
            hello = run.handshake()
            print(f"pd_hold.py: SDK {fsw.__version__}, {hello.header.n} joints, "
                  f"{hello.ticks} ticks of {hello.control_period_ns} ns", file=sys.stderr)
            q0, commands = None, 0
            q, qd = [0.0] * fsw.messages.MAX_JOINTS, [0.0] * fsw.messages.MAX_JOINTS
            for m in run.measurements():
                n = m.header.n
                if q0 is None:
                    q0 = list(m.joint_position[:n])
                if m.header.tick == hello.ticks:
                    continue  # the last measurement needs no command
                for i in range(n):
                    if math.isfinite(m.joint_position[i]):
                        q[i] = m.joint_position[i]
                    if math.isfinite(m.joint_rate[i]):
                        qd[i] = m.joint_rate[i]
                    run.command.joint_effort[i] = -KP * (q[i] - q0[i]) - KD * qd[i]
                run.send_command(run.command)
                commands += 1
            completed = run.end.reason == fsw.EndReason.COMPLETED
            print(f"pd_hold.py: {commands} commands; the plant ended the run: "
                  f"{fsw.text(run.end.text)}", file=sys.stderr)
            return 0 if completed else 1
    except fsw.Error as e:
        print(f"error: pd_hold.py: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
