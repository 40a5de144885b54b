//! Camera/lidar: the target attitude T -> B, as error angles in B [rad] applied to the
//! true attitude.

use nalgebra::UnitQuaternion;
use spacehil_interface::Measurement;

use super::{quat_xyzw, with_error, Sample, SensedState, Sensor};

pub(super) struct TargetAttitude;

impl Sensor for TargetAttitude {
    fn name(&self) -> &'static str {
        "target_attitude"
    }

    fn dims(&self, _n_joints: usize) -> usize {
        3
    }

    fn sense(&self, scene: &SensedState, out: &mut [f64]) -> [f64; 4] {
        let s = scene.state;
        let q_b = UnitQuaternion::new_unchecked(s.base_quat);
        let q = q_b.inverse() * UnitQuaternion::new_unchecked(s.target_quat);
        out.fill(0.0);
        quat_xyzw(q.quaternion())
    }

    fn write(&self, sample: &Sample, _n_joints: usize, m: &mut Measurement) {
        m.target_q_t_to_b = with_error(sample);
        m.target_q_t_ns = sample.t_ns;
    }
}
