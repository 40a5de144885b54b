/* joint_hold: the sample law as a cFS application. Takes each Measurement from the
 * Software Bus (SPACEHIL_LINK_MEASUREMENT_MID) and answers with a command
 * (SPACEHIL_LINK_COMMAND_MID) that holds every joint where it started: PD, effort
 * -kp (q - q0) - kd qd, kp 10, kd 1; a non-finite measured value (a failed sensor) is
 * replaced by the last good one. */
#include <math.h>
#include <string.h>

#include "cfe.h"

#include "spacehil_link_msg.h"

#define JOINT_HOLD_KP 10.0
#define JOINT_HOLD_KD 1.0
#define JOINT_HOLD_PIPE_DEPTH 4

#define JOINT_HOLD_INIT_ERR_EID 1

typedef struct {
    CFE_SB_PipeId_t Pipe;
    bool Holding;
    double Q0[SPACEHIL_MAX_JOINTS];
    double Q[SPACEHIL_MAX_JOINTS];
    double Qd[SPACEHIL_MAX_JOINTS];
    SPACEHIL_LINK_CommandCmd_t Command;
} JOINT_HOLD_Data_t;

static JOINT_HOLD_Data_t JOINT_HOLD_Data;

static void Answer(const spacehil_Measurement *m)
{
    const uint32 n = m->header.n < SPACEHIL_MAX_JOINTS ? m->header.n : SPACEHIL_MAX_JOINTS;
    spacehil_Command *cmd = &JOINT_HOLD_Data.Command.Payload;
    if (!JOINT_HOLD_Data.Holding)
    {
        for (uint32 i = 0; i < n; i++)
        {
            JOINT_HOLD_Data.Q0[i] = m->joint_position[i];
            JOINT_HOLD_Data.Q[i]  = m->joint_position[i];
        }
        JOINT_HOLD_Data.Holding = true;
    }
    memset(cmd, 0, sizeof *cmd);
    cmd->header.tick = m->header.tick;
    for (uint32 i = 0; i < n; i++)
    {
        if (isfinite(m->joint_position[i]))
        {
            JOINT_HOLD_Data.Q[i] = m->joint_position[i];
        }
        if (isfinite(m->joint_rate[i]))
        {
            JOINT_HOLD_Data.Qd[i] = m->joint_rate[i];
        }
        cmd->joint_effort[i] =
            -JOINT_HOLD_KP * (JOINT_HOLD_Data.Q[i] - JOINT_HOLD_Data.Q0[i]) - JOINT_HOLD_KD * JOINT_HOLD_Data.Qd[i];
    }
    CFE_SB_TransmitMsg(CFE_MSG_PTR(JOINT_HOLD_Data.Command.CommandHeader), true);
}

void JOINT_HOLD_Main(void)
{
    uint32       run_status = CFE_ES_RunStatus_APP_RUN;
    CFE_Status_t status;

    memset(&JOINT_HOLD_Data, 0, sizeof JOINT_HOLD_Data);
    CFE_EVS_Register(NULL, 0, CFE_EVS_EventFilter_BINARY);
    CFE_MSG_Init(CFE_MSG_PTR(JOINT_HOLD_Data.Command.CommandHeader), CFE_SB_ValueToMsgId(SPACEHIL_LINK_COMMAND_MID),
                 sizeof JOINT_HOLD_Data.Command);
    status = CFE_SB_CreatePipe(&JOINT_HOLD_Data.Pipe, JOINT_HOLD_PIPE_DEPTH, "JOINT_HOLD_PIPE");
    if (status == CFE_SUCCESS)
    {
        status = CFE_SB_Subscribe(CFE_SB_ValueToMsgId(SPACEHIL_LINK_MEASUREMENT_MID), JOINT_HOLD_Data.Pipe);
    }
    if (status != CFE_SUCCESS)
    {
        CFE_EVS_SendEvent(JOINT_HOLD_INIT_ERR_EID, CFE_EVS_EventType_ERROR,
                          "joint_hold: Software Bus set-up failed, RC = 0x%08lX", (unsigned long)status);
        run_status = CFE_ES_RunStatus_APP_ERROR;
    }
    CFE_ES_WaitForStartupSync(10000);
    while (CFE_ES_RunLoop(&run_status))
    {
        CFE_SB_Buffer_t *buffer = NULL;
        CFE_MSG_Size_t   size   = 0;
        if (CFE_SB_ReceiveBuffer(&buffer, JOINT_HOLD_Data.Pipe, CFE_SB_PEND_FOREVER) != CFE_SUCCESS)
        {
            run_status = CFE_ES_RunStatus_APP_ERROR;
            break;
        }
        CFE_MSG_GetSize(&buffer->Msg, &size);
        if (size == sizeof(SPACEHIL_LINK_MeasurementTlm_t))
        {
            Answer(&((const SPACEHIL_LINK_MeasurementTlm_t *)buffer)->Payload);
        }
    }
    CFE_ES_ExitApp(run_status);
}
