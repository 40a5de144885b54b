//! Star tracker: the base attitude B -> O, as error angles in B [rad] applied to the true
//! attitude.

use spacehil_interface::Measurement;

use super::{quat_xyzw, with_error, Sample, SensedState, Sensor};

pub(super) struct StarTracker;

impl Sensor for StarTracker {
    fn name(&self) -> &'static str {
        "star_tracker"
    }

    fn dims(&self, _n_joints: usize) -> usize {
        3
    }

    fn sense(&self, scene: &SensedState, out: &mut [f64]) -> [f64; 4] {
        out.fill(0.0);
        quat_xyzw(&scene.state.base_quat)
    }

    fn write(&self, sample: &Sample, _n_joints: usize, m: &mut Measurement) {
        m.base_q_b_to_o = with_error(sample);
        m.base_q_t_ns = sample.t_ns;
    }
}
