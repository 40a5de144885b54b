/* spacehil_link: a cFS application that joins a spacehil run as its flight software.
 *
 * On its own task it opens the run (SPACEHIL_RUN_ID, set by `spacehil run`) and handshakes
 * with the plant, then for each Measurement: publishes it on the Software Bus
 * (SPACEHIL_LINK_MEASUREMENT_MID), waits for the law's command (SPACEHIL_LINK_COMMAND_MID,
 * the same tick) and sends it to the plant. When the run ends it ends the cFE process
 * with the run's status: 0 completed, 1 ended by a fault or a lost peer, 2 the link failed,
 * said in an event and one line on stderr.
 *
 * Stack: the SDK's calls need 32 KiB (its open, handshake and close run on a helper thread
 * of its own); give the task 64 KiB in the startup script. Nothing is allocated after the
 * handshake. */
#include <stdio.h>
#include <string.h>
#include <time.h>

#include "cfe.h"
#include "osapi-bsp.h"

#include <spacehil_fsw.h>

#include "spacehil_link_msg.h"

/* How long the law may take to answer a Measurement [ms]. */
#define SPACEHIL_LINK_COMMAND_TIMEOUT_MS 1000
#define SPACEHIL_LINK_PIPE_DEPTH 4
/* How long to wait for the other applications (the law) to finish their start-up [ms]. */
#define SPACEHIL_LINK_STARTUP_SYNC_MS 10000

enum { EXIT_COMPLETED = 0, EXIT_RUN_FAILED = 1, EXIT_LINK_FAILED = 2 };

typedef struct {
    CFE_SB_PipeId_t CommandPipe;
    spacehil_fsw *Link;
    spacehil_Hello Hello;
    spacehil_End End;
    SPACEHIL_LINK_MeasurementTlm_t Measurement;
    spacehil_Command Command;
    uint64 CommandsSent;
    double ResponseSumUs;
    double ResponseMaxUs;
    char Status[320];
} SPACEHIL_LINK_Data_t;

static SPACEHIL_LINK_Data_t SPACEHIL_LINK_Data;

static double NowUs(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec * 1e6 + (double)t.tv_nsec * 1e-3;
}

/* A NUL-padded byte array of the interface as a C string (always terminated). */
static void CopyText(char *out, size_t out_size, const uint8 *in, size_t in_size)
{
    size_t n = 0;
    while (n < in_size && n + 1 < out_size && in[n] != 0)
    {
        out[n] = (char)in[n];
        n++;
    }
    out[n] = '\0';
}

static int LinkFailed(const char *stage, int code)
{
    const char *text = SPACEHIL_LINK_Data.Link != NULL ? spacehil_fsw_last_error(SPACEHIL_LINK_Data.Link) : "";
    CFE_EVS_SendEvent(SPACEHIL_LINK_FAILED_EID, CFE_EVS_EventType_ERROR, "spacehil_link: %s failed (%d): %s", stage,
                      code, text);
    snprintf(SPACEHIL_LINK_Data.Status, sizeof SPACEHIL_LINK_Data.Status, "%s failed (%d): %s", stage, code, text);
    return EXIT_LINK_FAILED;
}

static CFE_Status_t Init(void)
{
    CFE_Status_t status;

    memset(&SPACEHIL_LINK_Data, 0, sizeof SPACEHIL_LINK_Data);
    snprintf(SPACEHIL_LINK_Data.Status, sizeof SPACEHIL_LINK_Data.Status, "the flight loop did not start");
    status = CFE_EVS_Register(NULL, 0, CFE_EVS_EventFilter_BINARY);
    if (status != CFE_SUCCESS)
    {
        CFE_ES_WriteToSysLog("spacehil_link: CFE_EVS_Register failed, RC = 0x%08lX\n", (unsigned long)status);
        return status;
    }
    CFE_MSG_Init(CFE_MSG_PTR(SPACEHIL_LINK_Data.Measurement.TelemetryHeader),
                 CFE_SB_ValueToMsgId(SPACEHIL_LINK_MEASUREMENT_MID), sizeof SPACEHIL_LINK_Data.Measurement);
    status = CFE_SB_CreatePipe(&SPACEHIL_LINK_Data.CommandPipe, SPACEHIL_LINK_PIPE_DEPTH, "SPACEHIL_CMD_PIPE");
    if (status == CFE_SUCCESS)
    {
        status = CFE_SB_Subscribe(CFE_SB_ValueToMsgId(SPACEHIL_LINK_COMMAND_MID), SPACEHIL_LINK_Data.CommandPipe);
    }
    if (status != CFE_SUCCESS)
    {
        CFE_EVS_SendEvent(SPACEHIL_LINK_INIT_ERR_EID, CFE_EVS_EventType_ERROR,
                          "spacehil_link: Software Bus set-up failed, RC = 0x%08lX", (unsigned long)status);
    }
    return status;
}

/* Waits for the law's command for `tick` into SPACEHIL_LINK_Data.Command; false if none came
 * by the bound (commands of other ticks are dropped). */
static bool AwaitCommand(uint64 tick)
{
    const double deadline_us = NowUs() + SPACEHIL_LINK_COMMAND_TIMEOUT_MS * 1000.0;
    for (;;)
    {
        CFE_SB_Buffer_t *buffer = NULL;
        CFE_MSG_Size_t   size   = 0;
        const double     left_ms = (deadline_us - NowUs()) / 1000.0;
        if (left_ms <= 0.0)
        {
            return false;
        }
        if (CFE_SB_ReceiveBuffer(&buffer, SPACEHIL_LINK_Data.CommandPipe, (int32)left_ms + 1) != CFE_SUCCESS)
        {
            return false;
        }
        CFE_MSG_GetSize(&buffer->Msg, &size);
        if (size != sizeof(SPACEHIL_LINK_CommandCmd_t))
        {
            continue;
        }
        const SPACEHIL_LINK_CommandCmd_t *cmd = (const SPACEHIL_LINK_CommandCmd_t *)buffer;
        if (cmd->Payload.header.tick == tick)
        {
            SPACEHIL_LINK_Data.Command = cmd->Payload;
            return true;
        }
    }
}

/* The flight loop after the handshake; returns the exit status. */
static int Fly(void)
{
    spacehil_Measurement *m = &SPACEHIL_LINK_Data.Measurement.Payload;
    char                  run_id[SPACEHIL_NAME_LEN + 1];
    uint32                run_status = CFE_ES_RunStatus_APP_RUN;

    CopyText(run_id, sizeof run_id, SPACEHIL_LINK_Data.Hello.header.run_id,
             sizeof SPACEHIL_LINK_Data.Hello.header.run_id);
    CFE_EVS_SendEvent(SPACEHIL_LINK_RUN_JOINED_EID, CFE_EVS_EventType_INFORMATION,
                      "spacehil_link: joined run %s: %llu ticks of %.3f ms, %u joints, realtime %u", run_id,
                      (unsigned long long)SPACEHIL_LINK_Data.Hello.ticks,
                      (double)SPACEHIL_LINK_Data.Hello.control_period_ns * 1e-6,
                      (unsigned)SPACEHIL_LINK_Data.Hello.header.n, (unsigned)SPACEHIL_LINK_Data.Hello.realtime);
    while (CFE_ES_RunLoop(&run_status))
    {
        const int rc = spacehil_fsw_next(SPACEHIL_LINK_Data.Link, m, &SPACEHIL_LINK_Data.End,
                                         SPACEHIL_FSW_DEFAULT_TIMEOUT);
        if (rc == SPACEHIL_FSW_END)
        {
            char         text[sizeof SPACEHIL_LINK_Data.End.text + 1];
            const uint32 reason = SPACEHIL_LINK_Data.End.reason;
            CopyText(text, sizeof text, SPACEHIL_LINK_Data.End.text, sizeof SPACEHIL_LINK_Data.End.text);
            CFE_EVS_SendEvent(SPACEHIL_LINK_RUN_ENDED_EID,
                              reason == SPACEHIL_END_COMPLETED ? CFE_EVS_EventType_INFORMATION
                                                               : CFE_EVS_EventType_ERROR,
                              "spacehil_link: the run ended: %s (%s)",
                              reason == SPACEHIL_END_COMPLETED ? "completed"
                              : reason == SPACEHIL_END_FAULT   ? "fault"
                                                               : "peer lost",
                              text);
            const double mean_us = SPACEHIL_LINK_Data.CommandsSent > 0
                                       ? SPACEHIL_LINK_Data.ResponseSumUs / (double)SPACEHIL_LINK_Data.CommandsSent
                                       : 0.0;
            CFE_EVS_SendEvent(SPACEHIL_LINK_RESPONSE_EID, CFE_EVS_EventType_INFORMATION,
                              "spacehil_link: %llu commands; response mean %.1f us, max %.1f us",
                              (unsigned long long)SPACEHIL_LINK_Data.CommandsSent, mean_us,
                              SPACEHIL_LINK_Data.ResponseMaxUs);
            if (reason == SPACEHIL_END_COMPLETED)
            {
                snprintf(SPACEHIL_LINK_Data.Status, sizeof SPACEHIL_LINK_Data.Status, "the run completed");
                return EXIT_COMPLETED;
            }
            snprintf(SPACEHIL_LINK_Data.Status, sizeof SPACEHIL_LINK_Data.Status, "the plant ended the run: %s (%s)",
                     reason == SPACEHIL_END_FAULT ? "fault" : "peer lost", text);
            return EXIT_RUN_FAILED;
        }
        if (rc != SPACEHIL_FSW_MEASUREMENT)
        {
            return LinkFailed("next", rc);
        }
        const double arrived_us = NowUs();
        CFE_SB_TimeStampMsg(CFE_MSG_PTR(SPACEHIL_LINK_Data.Measurement.TelemetryHeader));
        CFE_SB_TransmitMsg(CFE_MSG_PTR(SPACEHIL_LINK_Data.Measurement.TelemetryHeader), true);
        if (m->header.tick == SPACEHIL_LINK_Data.Hello.ticks)
        {
            continue; /* the last Measurement needs no command */
        }
        if (!AwaitCommand(m->header.tick))
        {
            CFE_EVS_SendEvent(SPACEHIL_LINK_NO_COMMAND_EID, CFE_EVS_EventType_ERROR,
                              "spacehil_link: no command for tick %llu in %d ms: zero effort sent",
                              (unsigned long long)m->header.tick, SPACEHIL_LINK_COMMAND_TIMEOUT_MS);
            memset(&SPACEHIL_LINK_Data.Command, 0, sizeof SPACEHIL_LINK_Data.Command);
        }
        const int sent = spacehil_fsw_send_command(SPACEHIL_LINK_Data.Link, &SPACEHIL_LINK_Data.Command);
        if (sent != SPACEHIL_FSW_OK)
        {
            return LinkFailed("send", sent);
        }
        const double response_us = NowUs() - arrived_us;
        SPACEHIL_LINK_Data.CommandsSent++;
        SPACEHIL_LINK_Data.ResponseSumUs += response_us;
        if (response_us > SPACEHIL_LINK_Data.ResponseMaxUs)
        {
            SPACEHIL_LINK_Data.ResponseMaxUs = response_us;
        }
    }
    snprintf(SPACEHIL_LINK_Data.Status, sizeof SPACEHIL_LINK_Data.Status, "cFE asked the application to stop");
    return EXIT_LINK_FAILED;
}

void SHIL_LINK_Main(void)
{
    int status = EXIT_LINK_FAILED;
    int rc;

    if (Init() == CFE_SUCCESS)
    {
        /* The law subscribes to the Measurement in its own start-up: wait for it. */
        CFE_ES_WaitForStartupSync(SPACEHIL_LINK_STARTUP_SYNC_MS);
        rc = spacehil_fsw_open(&SPACEHIL_LINK_Data.Link, NULL);
        if (rc != SPACEHIL_FSW_OK)
        {
            status = LinkFailed("open", rc);
        }
        else if ((rc = spacehil_fsw_handshake(SPACEHIL_LINK_Data.Link, &SPACEHIL_LINK_Data.Hello,
                                              SPACEHIL_FSW_DEFAULT_TIMEOUT)) != SPACEHIL_FSW_OK)
        {
            status = LinkFailed("handshake", rc);
        }
        else
        {
            status = Fly();
        }
        spacehil_fsw_close(SPACEHIL_LINK_Data.Link);
        SPACEHIL_LINK_Data.Link = NULL;
    }
    /* The bench's verdict: one line, then the cFE process ends with the run's status. */
    fprintf(status == EXIT_COMPLETED ? stdout : stderr, "spacehil_link: %s\n", SPACEHIL_LINK_Data.Status);
    fflush(stdout);
    fflush(stderr);
    OS_BSP_SetExitCode(status);
    CFE_ES_ResetCFE(CFE_PSP_RST_TYPE_POWERON);
    CFE_ES_ExitApp(status == EXIT_COMPLETED ? CFE_ES_RunStatus_APP_EXIT : CFE_ES_RunStatus_APP_ERROR);
}
