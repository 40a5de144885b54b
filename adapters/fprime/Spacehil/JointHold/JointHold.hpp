// JointHold: the sample deployment's flight law (see JointHold.fpp).
#ifndef SPACEHIL_JOINT_HOLD_HPP
#define SPACEHIL_JOINT_HOLD_HPP

#include "Spacehil/JointHold/JointHoldComponentAc.hpp"
#include "Spacehil/Types/FppConstantsAc.hpp"

namespace Spacehil {

class JointHold : public JointHoldComponentBase {
  public:
    //! Position gain [N m/rad] and rate gain [N m s/rad].
    static constexpr F64 KP = 10.0;
    static constexpr F64 KD = 1.0;

    explicit JointHold(const char* compName);
    ~JointHold() override;

  private:
    void measurementIn_handler(FwIndexType portNum, const Spacehil::Measurement& m) override;

    bool m_holding = false;
    //! The held position and the last good position and rate of each joint.
    F64 m_q0[MAX_JOINTS] = {};
    F64 m_q[MAX_JOINTS] = {};
    F64 m_qd[MAX_JOINTS] = {};
    Spacehil::Command m_command;
};

}  // namespace Spacehil

#endif
