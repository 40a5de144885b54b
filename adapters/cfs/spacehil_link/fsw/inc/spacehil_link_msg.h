/* spacehil_link's Software Bus interface: the Measurement it publishes each tick and the
 * Command it takes back, each carrying the SDK's own struct (spacehil.h, generated from the
 * interface declaration) as its payload, and its event ids. */
#ifndef SPACEHIL_LINK_MSG_H
#define SPACEHIL_LINK_MSG_H

#include "cfe.h"
#include "cfe_core_api_base_msgids.h"

#include <spacehil.h>

/* Topic ids, free in the sample mission's numbering (change them to fit yours). */
#define SPACEHIL_LINK_MEASUREMENT_TOPICID 0x90
#define SPACEHIL_LINK_COMMAND_TOPICID 0x90

/* Each Measurement, as the plant sent it (telemetry of spacehil_link). */
#define SPACEHIL_LINK_MEASUREMENT_MID CFE_PLATFORM_TLM_TOPICID_TO_MIDV(SPACEHIL_LINK_MEASUREMENT_TOPICID)
/* The command for the last Measurement (a command to spacehil_link; function code 0). */
#define SPACEHIL_LINK_COMMAND_MID CFE_PLATFORM_CMD_TOPICID_TO_MIDV(SPACEHIL_LINK_COMMAND_TOPICID)

typedef struct {
    CFE_MSG_TelemetryHeader_t TelemetryHeader;
    spacehil_Measurement Payload;
} SPACEHIL_LINK_MeasurementTlm_t;

/* Payload.header.tick must be the Measurement's tick; the SDK stamps the rest of it. */
typedef struct {
    CFE_MSG_CommandHeader_t CommandHeader;
    spacehil_Command Payload;
} SPACEHIL_LINK_CommandCmd_t;

/* Event ids. */
#define SPACEHIL_LINK_RUN_JOINED_EID 1  /* INFORMATION: the plant's Hello was accepted */
#define SPACEHIL_LINK_RUN_ENDED_EID 2   /* INFORMATION (completed) or ERROR: the plant's End */
#define SPACEHIL_LINK_FAILED_EID 3      /* ERROR: open, handshake, next or send failed */
#define SPACEHIL_LINK_NO_COMMAND_EID 4  /* ERROR: no command came by the bound; zero effort sent */
#define SPACEHIL_LINK_RESPONSE_EID 5    /* INFORMATION: response times over the run */
#define SPACEHIL_LINK_INIT_ERR_EID 6    /* ERROR: a Software Bus call failed at start-up */

#endif
