//! Camera/lidar: the target CoM relative to the base CoM, in B [m].

use nalgebra::UnitQuaternion;
use spacehil_interface::Measurement;

use super::{xyz, Sample, SensedState, Sensor, NONE};

pub(super) struct TargetPosition;

impl Sensor for TargetPosition {
    fn name(&self) -> &'static str {
        "target_position"
    }

    fn dims(&self, _n_joints: usize) -> usize {
        3
    }

    fn sense(&self, scene: &SensedState, out: &mut [f64]) -> [f64; 4] {
        let s = scene.state;
        let p = UnitQuaternion::new_unchecked(s.base_quat).inverse() * (s.target_position - s.r0);
        out.copy_from_slice(p.as_slice());
        NONE
    }

    fn write(&self, sample: &Sample, _n_joints: usize, m: &mut Measurement) {
        m.target_position_b = xyz(sample);
        m.target_position_t_ns = sample.t_ns;
    }
}
