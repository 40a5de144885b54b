//! Joint encoders: the robot's joint positions [rad or m].

use spacehil_interface::Measurement;

use super::{Sample, SensedState, Sensor, NONE};

pub(super) struct JointEncoders;

impl Sensor for JointEncoders {
    fn name(&self) -> &'static str {
        "joint_encoders"
    }

    fn dims(&self, n_joints: usize) -> usize {
        n_joints
    }

    fn sense(&self, scene: &SensedState, out: &mut [f64]) -> [f64; 4] {
        out.copy_from_slice(scene.joint_position);
        NONE
    }

    fn write(&self, sample: &Sample, n_joints: usize, m: &mut Measurement) {
        m.joint_position[..n_joints].copy_from_slice(&sample.v[..n_joints]);
        m.joint_position_t_ns = sample.t_ns;
    }
}
