/* spacehil flight-software SDK: join a spacehil run as its flight software.
 *
 * Link with -lspacehil_fsw (pkg-config spacehil_fsw; CMake find_package(spacehil_fsw)).
 * The message structs and constants are in spacehil.h, generated from the interface
 * declaration; this SDK speaks SPACEHIL_INTERFACE_VERSION and SPACEHIL_LAYOUT_HASH of the
 * spacehil.h installed with it (spacehil_fsw_interface_version() and
 * spacehil_fsw_layout_hash() say which the library was built with).
 *
 * A tick: spacehil_fsw_next() returns SPACEHIL_FSW_MEASUREMENT for tick k; answer it with
 * one spacehil_fsw_send_command() (telemetry, if any, first). The last Measurement (tick ==
 * hello.ticks) needs no command. SPACEHIL_FSW_END ends the run: the End says why (reason
 * SPACEHIL_END_COMPLETED, _FAULT or _PEER_LOST, and a text); exit then, 0 if it completed.
 *
 * Threads: one handle per process, used by one thread at a time (any thread, e.g. a
 * flight framework's task; not two at once); no global state. Every wait is bounded.
 *
 * Stack: every call runs on a 32 KiB stack (tested with the whole loop on 32 and 64 KiB
 * pthread stacks; F' tasks have 64 KiB). The calls that make or remove the shared-memory
 * ports (open, handshake, close) do that on a helper thread of the SDK with its own 2 MiB
 * stack, the caller waiting: they need about 160 KiB.
 *
 * Allocation: open, handshake and close allocate (the ports, the helper thread); next and
 * send_command allocate nothing of the SDK's (the iceoryx2 publisher inside allocates 48
 * bytes per command sent). Call open and handshake before the flight loop's deadlines.
 */
#ifndef SPACEHIL_FSW_H
#define SPACEHIL_FSW_H

#include <stdint.h>

#include "spacehil.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Return codes. */
#define SPACEHIL_FSW_OK 0
#define SPACEHIL_FSW_TIMEOUT 0     /* from spacehil_fsw_next: nothing yet, the plant is alive */
#define SPACEHIL_FSW_MEASUREMENT 1 /* from spacehil_fsw_next */
#define SPACEHIL_FSW_END 2         /* from spacehil_fsw_next */
#define SPACEHIL_FSW_ERR_ARGUMENT (-1)  /* a NULL pointer, no or a bad run id */
#define SPACEHIL_FSW_ERR_TRANSPORT (-2) /* shared memory failed, or the run's ports are taken */
#define SPACEHIL_FSW_ERR_MISMATCH (-3)  /* another interface version, layout or run; refused */
#define SPACEHIL_FSW_ERR_PEER (-4)      /* the plant died, stalled or never came */
#define SPACEHIL_FSW_ERR_STATE (-5)     /* a call out of order */
#define SPACEHIL_FSW_ERR_INTERNAL (-6)  /* a bug in the SDK */

/* timeout_ms for the protocol's own bound: 60 s (or SPACEHIL_STARTUP_TIMEOUT_S seconds,
 * which spacehil run sets to its --startup-timeout-s) for the handshake and the first
 * measurement, then the plant's stall bound plus a control period (an error past it; in
 * lockstep, longer while the plant is at work on a busy machine, up to 60 bounds). */
#define SPACEHIL_FSW_DEFAULT_TIMEOUT UINT32_MAX

/* The SDK's version, major << 16 | minor << 8 | patch. */
#define SPACEHIL_FSW_VERSION 0x010000u

typedef struct SpacehilFsw spacehil_fsw;

/* The library's version (compare with SPACEHIL_FSW_VERSION), and as text ("1.0.0"). */
uint32_t spacehil_fsw_version(void);
const char *spacehil_fsw_version_string(void);
/* The interface version and layout hash the library speaks. */
uint32_t spacehil_fsw_interface_version(void);
uint64_t spacehil_fsw_layout_hash(void);

/* Opens run `run_id` (NULL: the SPACEHIL_RUN_ID the launcher sets; the run's secret comes
 * from SPACEHIL_RUN_SECRET). Always stores a handle in *out: close it even on error. */
int spacehil_fsw_open(spacehil_fsw **out, const char *run_id);

/* Waits for the plant's Hello, checks it, answers Ready; *hello (may be NULL) is filled. */
int spacehil_fsw_handshake(spacehil_fsw *h, spacehil_Hello *hello, uint32_t timeout_ms);

/* The next message: SPACEHIL_FSW_MEASUREMENT (*m filled), SPACEHIL_FSW_END (*e filled),
 * SPACEHIL_FSW_TIMEOUT (only with an explicit timeout) or an error. */
int spacehil_fsw_next(spacehil_fsw *h, spacehil_Measurement *m, spacehil_End *e,
                      uint32_t timeout_ms);

/* The command for the last measurement; the SDK stamps its header. */
int spacehil_fsw_send_command(spacehil_fsw *h, const spacehil_Command *cmd);

/* Telemetry for the last measurement's tick; send it before that tick's command. */
int spacehil_fsw_send_telemetry(spacehil_fsw *h, const spacehil_Telemetry *t);

/* The last error's text ("" if none), valid until the next call on h. */
const char *spacehil_fsw_last_error(const spacehil_fsw *h);

/* Closes the connection and frees h (NULL is ignored). */
void spacehil_fsw_close(spacehil_fsw *h);

#ifdef __cplusplus
}
#endif

#endif /* SPACEHIL_FSW_H */
