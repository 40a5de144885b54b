//! The desired end-effector pose: the target's capture frame composed with the standoff
//! (which closes in over time when the scenario has an approach).

use nalgebra::{Matrix3, Vector3};
use spacehil_config::CaptureSpec;
use spacehil_multibody::rpy_deg;

/// Where the end-effector should be, relative to the target.
#[derive(Clone, Debug)]
pub struct CaptureTask {
    capture: CaptureSpec,
    /// Capture frame -> T.
    capture_rot_t: Matrix3<f64>,
    /// Desired end-effector attitude -> T (capture frame composed with the standoff).
    ee_desired_rot_t: Matrix3<f64>,
}

impl CaptureTask {
    pub fn new(capture: &CaptureSpec) -> Self {
        let capture_rot_t = rpy_deg(&capture.rpy_deg);
        Self {
            capture: capture.clone(),
            capture_rot_t,
            ee_desired_rot_t: capture_rot_t * rpy_deg(&capture.standoff_rpy_deg),
        }
    }

    /// From the target CoM to the desired end-effector position, in O [m], for the target
    /// attitude `r_t_to_o` at time `t_s`.
    pub fn lever_o(&self, r_t_to_o: &Matrix3<f64>, t_s: f64) -> Vector3<f64> {
        let standoff = Vector3::from(self.capture.standoff_at(t_s));
        r_t_to_o * (Vector3::from(self.capture.position_m) + self.capture_rot_t * standoff)
    }

    /// Whether the standoff is closing in at `t_s` (see [`CaptureSpec::approaching_at`]).
    pub fn approaching_at(&self, t_s: f64) -> bool {
        self.capture.approaching_at(t_s)
    }

    /// The desired end-effector attitude -> O.
    pub fn desired_rot_o(&self, r_t_to_o: &Matrix3<f64>) -> Matrix3<f64> {
        r_t_to_o * self.ee_desired_rot_t
    }

    /// The desired end-effector pose in O: (attitude -> O, position [m]) for a target at
    /// `target_position_o` with attitude `r_t_to_o`, at time `t_s`.
    pub fn desired_pose_o(
        &self,
        r_t_to_o: &Matrix3<f64>,
        target_position_o: &Vector3<f64>,
        t_s: f64,
    ) -> (Matrix3<f64>, Vector3<f64>) {
        let p = target_position_o + self.lever_o(r_t_to_o, t_s);
        (self.desired_rot_o(r_t_to_o), p)
    }
}
