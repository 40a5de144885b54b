//! Joint torque sensors: the effort each robot joint applies, the held command plus the
//! limit reactions [N m or N].

use spacehil_interface::Measurement;

use super::{Sample, SensedState, Sensor, NONE};

pub(super) struct JointTorques;

impl Sensor for JointTorques {
    fn name(&self) -> &'static str {
        "joint_torques"
    }

    fn dims(&self, n_joints: usize) -> usize {
        n_joints
    }

    fn sense(&self, scene: &SensedState, out: &mut [f64]) -> [f64; 4] {
        out.copy_from_slice(scene.joint_effort);
        NONE
    }

    fn write(&self, sample: &Sample, n_joints: usize, m: &mut Measurement) {
        m.joint_effort[..n_joints].copy_from_slice(&sample.v[..n_joints]);
        m.joint_effort_t_ns = sample.t_ns;
    }
}
