//! Joint rate sensors: the robot's joint rates [rad/s or m/s].

use spacehil_interface::Measurement;

use super::{Sample, SensedState, Sensor, NONE};

pub(super) struct JointRates;

impl Sensor for JointRates {
    fn name(&self) -> &'static str {
        "joint_rates"
    }

    fn dims(&self, n_joints: usize) -> usize {
        n_joints
    }

    fn sense(&self, scene: &SensedState, out: &mut [f64]) -> [f64; 4] {
        out.copy_from_slice(scene.joint_rate);
        NONE
    }

    fn write(&self, sample: &Sample, n_joints: usize, m: &mut Measurement) {
        m.joint_rate[..n_joints].copy_from_slice(&sample.v[..n_joints]);
        m.joint_rate_t_ns = sample.t_ns;
    }
}
