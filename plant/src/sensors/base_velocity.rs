//! Relative navigation: the base CoM's velocity relative to the target CoM, in O [m/s].

use spacehil_interface::Measurement;

use super::{xyz, Sample, SensedState, Sensor, NONE};

pub(super) struct BaseVelocity;

impl Sensor for BaseVelocity {
    fn name(&self) -> &'static str {
        "base_velocity"
    }

    fn dims(&self, _n_joints: usize) -> usize {
        3
    }

    fn sense(&self, scene: &SensedState, out: &mut [f64]) -> [f64; 4] {
        out.copy_from_slice(scene.state.u.base_linear().as_slice());
        NONE
    }

    fn write(&self, sample: &Sample, _n_joints: usize, m: &mut Measurement) {
        m.base_velocity_o = xyz(sample);
        m.base_velocity_t_ns = sample.t_ns;
    }
}
