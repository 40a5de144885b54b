//! Relative navigation: the base CoM relative to the target CoM, in O [m].

use spacehil_interface::Measurement;

use super::{xyz, Sample, SensedState, Sensor, NONE};

pub(super) struct BasePosition;

impl Sensor for BasePosition {
    fn name(&self) -> &'static str {
        "base_position"
    }

    fn dims(&self, _n_joints: usize) -> usize {
        3
    }

    fn sense(&self, scene: &SensedState, out: &mut [f64]) -> [f64; 4] {
        out.copy_from_slice(scene.state.r0.as_slice());
        NONE
    }

    fn write(&self, sample: &Sample, _n_joints: usize, m: &mut Measurement) {
        m.base_position_o = xyz(sample);
        m.base_position_t_ns = sample.t_ns;
    }
}
