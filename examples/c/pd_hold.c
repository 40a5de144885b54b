/* A flight-software example in plain C11 over the spacehil SDK: holds every joint at the
 * position of the first measurement with a PD law, tau = -kp (q - q0) - kd q_dot, and
 * exits when the plant ends the run (0 if it completed). A non-finite measured value (a
 * failed sensor) is replaced by the last good one. The gains are stable at the 100 Hz
 * control rate on the lightest joint (joint 7, about 0.014 kg m^2 about its axis:
 * kd T / I = 0.7, below the limit of 2); it holds the arm, not the capture point, so the
 * run's summary says FAIL against Eq. 7.
 *
 *   cc -std=c11 pd_hold.c $(pkg-config --cflags --libs spacehil_fsw) -o pd_hold
 *   spacehil run config/scenarios/motion_sync.toml --gnc-cmd ./pd_hold
 */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include <spacehil_fsw.h>

static int fail(spacehil_fsw *h, const char *what) {
    fprintf(stderr, "error: pd_hold: %s: %s\n", what, spacehil_fsw_last_error(h));
    spacehil_fsw_close(h);
    return 2;
}

int main(int argc, char **argv) {
    const double kp = 10.0, kd = 1.0;
    /* Line by line: under spacehil run each line reaches the console file and the log's
     * /gnc/console as it is printed, not when a pipe's buffer fills. */
    setvbuf(stdout, NULL, _IOLBF, 0);
    spacehil_fsw *h = NULL;
    /* The run id: the first argument, else SPACEHIL_RUN_ID (set by spacehil run). */
    if (spacehil_fsw_open(&h, argc > 1 ? argv[1] : NULL) != SPACEHIL_FSW_OK)
        return fail(h, "open");
    spacehil_Hello hello;
    if (spacehil_fsw_handshake(h, &hello, SPACEHIL_FSW_DEFAULT_TIMEOUT) != SPACEHIL_FSW_OK)
        return fail(h, "handshake");
    fprintf(stderr, "pd_hold: SDK %s, %u joints, %llu ticks of %llu ns\n",
            spacehil_fsw_version_string(), hello.header.n,
            (unsigned long long)hello.ticks, (unsigned long long)hello.control_period_ns);
    double q0[SPACEHIL_MAX_JOINTS];
    double q[SPACEHIL_MAX_JOINTS] = {0}, qd[SPACEHIL_MAX_JOINTS] = {0};
    spacehil_Measurement m;
    spacehil_End end;
    spacehil_Command cmd;
    memset(&cmd, 0, sizeof cmd);
    unsigned long long commands = 0;
    for (;;) {
        int got = spacehil_fsw_next(h, &m, &end, SPACEHIL_FSW_DEFAULT_TIMEOUT);
        if (got == SPACEHIL_FSW_END)
            break;
        if (got != SPACEHIL_FSW_MEASUREMENT)
            return fail(h, "waiting for a measurement");
        unsigned n = m.header.n;
        if (commands == 0) {
            memcpy(q0, m.joint_position, n * sizeof(double));
            printf("pd_hold: holding %u joints at their first measurement\n", n);
        }
        if (m.header.tick % 1000 == 0)
            printf("pd_hold: tick %llu, t = %.1f s\n", (unsigned long long)m.header.tick,
                   m.header.t_ns * 1e-9);
        if (m.header.tick == hello.ticks)
            continue; /* the last measurement needs no command */
        for (unsigned i = 0; i < n; i++) {
            if (isfinite(m.joint_position[i]))
                q[i] = m.joint_position[i];
            if (isfinite(m.joint_rate[i]))
                qd[i] = m.joint_rate[i];
            cmd.joint_effort[i] = -kp * (q[i] - q0[i]) - kd * qd[i];
        }
        if (spacehil_fsw_send_command(h, &cmd) != SPACEHIL_FSW_OK)
            return fail(h, "command");
        commands++;
    }
    int completed = end.reason == SPACEHIL_END_COMPLETED;
    fprintf(stderr, "pd_hold: %llu commands; the plant ended the run: %.*s\n", commands,
            (int)sizeof end.text, (const char *)end.text);
    spacehil_fsw_close(h);
    return completed ? 0 : 1;
}
