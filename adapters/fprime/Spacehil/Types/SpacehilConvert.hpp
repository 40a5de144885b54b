// The spacehil SDK's C structs (spacehil.h) to and from the FPP structs of
// SpacehilTypes.fpp, field by field (padding is not carried). Allocates nothing.
// GENERATED from spacehil's interface/src/messages.rs; do not edit (run
// `SPACEHIL_BLESS=1 cargo test -p spacehil-interface --test c_header` after a change).
#ifndef SPACEHIL_TYPES_CONVERT_HPP
#define SPACEHIL_TYPES_CONVERT_HPP

#include <spacehil.h>

#include "Spacehil/Types/HeaderSerializableAc.hpp"
#include "Spacehil/Types/MeasurementSerializableAc.hpp"
#include "Spacehil/Types/CommandSerializableAc.hpp"

static_assert(SPACEHIL_INTERFACE_VERSION == 7u, "spacehil.h and SpacehilTypes.fpp are of different interface versions");

namespace Spacehil {

//! The C struct spacehil_Header as the FPP struct Header.
inline void fromC(const spacehil_Header& c, Header& f) {
    f.setmagic(c.magic);
    f.setinterface_version(c.interface_version);
    f.setkind(c.kind);
    f.setn(c.n);
    for (FwSizeType i = 0; i < SPACEHIL_NAME_LEN; i++) f.getrun_id()[i] = c.run_id[i];
    f.settick(c.tick);
    f.sett_ns(c.t_ns);
}

//! The FPP struct Header as the C struct spacehil_Header (padding zeroed).
inline void toC(const Header& f, spacehil_Header& c) {
    c = {};
    c.magic = f.getmagic();
    c.interface_version = f.getinterface_version();
    c.kind = f.getkind();
    c.n = f.getn();
    for (FwSizeType i = 0; i < SPACEHIL_NAME_LEN; i++) c.run_id[i] = f.getrun_id()[i];
    c.tick = f.gettick();
    c.t_ns = f.gett_ns();
}

//! The C struct spacehil_Measurement as the FPP struct Measurement.
inline void fromC(const spacehil_Measurement& c, Measurement& f) {
    fromC(c.header, f.getheader());
    for (FwSizeType i = 0; i < SPACEHIL_MAX_JOINTS; i++) f.getjoint_position()[i] = c.joint_position[i];
    f.setjoint_position_t_ns(c.joint_position_t_ns);
    for (FwSizeType i = 0; i < SPACEHIL_MAX_JOINTS; i++) f.getjoint_rate()[i] = c.joint_rate[i];
    f.setjoint_rate_t_ns(c.joint_rate_t_ns);
    for (FwSizeType i = 0; i < SPACEHIL_MAX_JOINTS; i++) f.getjoint_effort()[i] = c.joint_effort[i];
    f.setjoint_effort_t_ns(c.joint_effort_t_ns);
    for (FwSizeType i = 0; i < 4; i++) f.getbase_q_b_to_o()[i] = c.base_q_b_to_o[i];
    f.setbase_q_t_ns(c.base_q_t_ns);
    for (FwSizeType i = 0; i < 3; i++) f.getbase_rate_b()[i] = c.base_rate_b[i];
    f.setbase_rate_t_ns(c.base_rate_t_ns);
    for (FwSizeType i = 0; i < 3; i++) f.getbase_position_o()[i] = c.base_position_o[i];
    f.setbase_position_t_ns(c.base_position_t_ns);
    for (FwSizeType i = 0; i < 3; i++) f.getbase_velocity_o()[i] = c.base_velocity_o[i];
    f.setbase_velocity_t_ns(c.base_velocity_t_ns);
    for (FwSizeType i = 0; i < 3; i++) f.gettarget_position_b()[i] = c.target_position_b[i];
    f.settarget_position_t_ns(c.target_position_t_ns);
    for (FwSizeType i = 0; i < 4; i++) f.gettarget_q_t_to_b()[i] = c.target_q_t_to_b[i];
    f.settarget_q_t_ns(c.target_q_t_ns);
    for (FwSizeType i = 0; i < SPACEHIL_SENSOR_COUNT; i++) f.getstale()[i] = c.stale[i];
}

//! The FPP struct Measurement as the C struct spacehil_Measurement (padding zeroed).
inline void toC(const Measurement& f, spacehil_Measurement& c) {
    c = {};
    toC(f.getheader(), c.header);
    for (FwSizeType i = 0; i < SPACEHIL_MAX_JOINTS; i++) c.joint_position[i] = f.getjoint_position()[i];
    c.joint_position_t_ns = f.getjoint_position_t_ns();
    for (FwSizeType i = 0; i < SPACEHIL_MAX_JOINTS; i++) c.joint_rate[i] = f.getjoint_rate()[i];
    c.joint_rate_t_ns = f.getjoint_rate_t_ns();
    for (FwSizeType i = 0; i < SPACEHIL_MAX_JOINTS; i++) c.joint_effort[i] = f.getjoint_effort()[i];
    c.joint_effort_t_ns = f.getjoint_effort_t_ns();
    for (FwSizeType i = 0; i < 4; i++) c.base_q_b_to_o[i] = f.getbase_q_b_to_o()[i];
    c.base_q_t_ns = f.getbase_q_t_ns();
    for (FwSizeType i = 0; i < 3; i++) c.base_rate_b[i] = f.getbase_rate_b()[i];
    c.base_rate_t_ns = f.getbase_rate_t_ns();
    for (FwSizeType i = 0; i < 3; i++) c.base_position_o[i] = f.getbase_position_o()[i];
    c.base_position_t_ns = f.getbase_position_t_ns();
    for (FwSizeType i = 0; i < 3; i++) c.base_velocity_o[i] = f.getbase_velocity_o()[i];
    c.base_velocity_t_ns = f.getbase_velocity_t_ns();
    for (FwSizeType i = 0; i < 3; i++) c.target_position_b[i] = f.gettarget_position_b()[i];
    c.target_position_t_ns = f.gettarget_position_t_ns();
    for (FwSizeType i = 0; i < 4; i++) c.target_q_t_to_b[i] = f.gettarget_q_t_to_b()[i];
    c.target_q_t_ns = f.gettarget_q_t_ns();
    for (FwSizeType i = 0; i < SPACEHIL_SENSOR_COUNT; i++) c.stale[i] = f.getstale()[i];
}

//! The C struct spacehil_Command as the FPP struct Command.
inline void fromC(const spacehil_Command& c, Command& f) {
    fromC(c.header, f.getheader());
    for (FwSizeType i = 0; i < SPACEHIL_MAX_JOINTS; i++) f.getjoint_effort()[i] = c.joint_effort[i];
    for (FwSizeType i = 0; i < 3; i++) f.getbase_force_b()[i] = c.base_force_b[i];
    for (FwSizeType i = 0; i < 3; i++) f.getbase_torque_b()[i] = c.base_torque_b[i];
}

//! The FPP struct Command as the C struct spacehil_Command (padding zeroed).
inline void toC(const Command& f, spacehil_Command& c) {
    c = {};
    toC(f.getheader(), c.header);
    for (FwSizeType i = 0; i < SPACEHIL_MAX_JOINTS; i++) c.joint_effort[i] = f.getjoint_effort()[i];
    for (FwSizeType i = 0; i < 3; i++) c.base_force_b[i] = f.getbase_force_b()[i];
    for (FwSizeType i = 0; i < 3; i++) c.base_torque_b[i] = f.getbase_torque_b()[i];
}

}  // namespace Spacehil

#endif
