//! Gyro: the base's angular velocity w.r.t. inertial space, in B [rad/s].

use spacehil_interface::Measurement;

use super::{xyz, Sample, SensedState, Sensor, NONE};

pub(super) struct Gyro;

impl Sensor for Gyro {
    fn name(&self) -> &'static str {
        "gyro"
    }

    fn dims(&self, _n_joints: usize) -> usize {
        3
    }

    fn sense(&self, scene: &SensedState, out: &mut [f64]) -> [f64; 4] {
        out.copy_from_slice(scene.state.u.base_angular().as_slice());
        NONE
    }

    fn write(&self, sample: &Sample, _n_joints: usize, m: &mut Measurement) {
        m.base_rate_b = xyz(sample);
        m.base_rate_t_ns = sample.t_ns;
    }
}
