// JointHold: see JointHold.hpp and JointHold.fpp.
#include "Spacehil/JointHold/JointHold.hpp"

#include <cmath>

namespace Spacehil {

JointHold::JointHold(const char* compName) : JointHoldComponentBase(compName) {}

JointHold::~JointHold() {}

void JointHold::measurementIn_handler(FwIndexType portNum, const Spacehil::Measurement& m) {
    (void)portNum;
    const U32 joints = m.getheader().getn() < MAX_JOINTS ? m.getheader().getn() : MAX_JOINTS;
    const Measurement::Type_of_joint_position& q = m.getjoint_position();
    const Measurement::Type_of_joint_rate& qd = m.getjoint_rate();
    if (!m_holding) {
        for (U32 i = 0; i < joints; i++) {
            m_q0[i] = q[i];
            m_q[i] = q[i];
        }
        m_holding = true;
    }
    Command::Type_of_joint_effort& effort = m_command.getjoint_effort();
    for (U32 i = 0; i < joints; i++) {
        if (std::isfinite(q[i])) {
            m_q[i] = q[i];
        }
        if (std::isfinite(qd[i])) {
            m_qd[i] = qd[i];
        }
        effort[i] = -KP * (m_q[i] - m_q0[i]) - KD * m_qd[i];
    }
    this->commandOut_out(0, m_command);
}

}  // namespace Spacehil
