# The cFS mission of spacehil's adapter: one CPU running spacehil_link and the joint_hold law.
# Copy over the sample_defs folder of a cFS bundle (README.md).
SET(MISSION_NAME "SpacehilMission")
SET(SPACECRAFT_ID 0x42)
SET(MISSION_CPUNAMES cpu1)
SET(cpu1_PROCESSORID 1)
SET(cpu1_APPLIST spacehil_link joint_hold)
SET(cpu1_FILELIST cfe_es_startup.scr)
