//! The end-effector's estimated global error under an adaptive integrator: each step's
//! local error estimate (the higher- minus the embedded lower-order solution) mapped to the
//! end-effector, its pose error added as it is and its twist error carried on, integrated
//! into the pose over the rest of the run. Norms add with no cancellation and the
//! dynamics' own growth or damping of an error is not modelled, so it is an estimate of
//! the order of the error, not a bound; a test holds it against runs at a tenth of the
//! tolerance.

use nalgebra::Vector3;
use spacehil_multibody as mb;

use crate::dynamics::Dynamics;
use crate::state::PlantState;

/// The running estimate; its scratch velocity allocated once.
pub(crate) struct ErrorEstimate {
    du: mb::GenVelocity,
    /// The end-effector's twist error so far: angular [rad/s] and linear [m/s].
    twist_rad_s: f64,
    twist_m_s: f64,
    /// Its pose error so far: position [m] and angle [rad].
    pub position_m: f64,
    pub angle_rad: f64,
}

impl ErrorEstimate {
    pub(crate) fn new(state: &PlantState) -> Self {
        Self {
            du: state.u.clone(),
            twist_rad_s: 0.0,
            twist_m_s: 0.0,
            position_m: 0.0,
            angle_rad: 0.0,
        }
    }

    /// Adds a step of `h_s` from its state `x1` (whose kinematics the step's last stage
    /// left in `dy`'s workspace) and its embedded solution `x_low`, for link `ee`.
    pub(crate) fn add(
        &mut self,
        dy: &mut Dynamics,
        ee: mb::LinkId,
        x1: &PlantState,
        x_low: &PlantState,
        h_s: f64,
    ) {
        // The twist error carried so far moves the pose over this step.
        self.position_m += self.twist_m_s * h_s;
        self.angle_rad += self.twist_rad_s * h_s;
        let du = self.du.as_vector_mut();
        du.copy_from(x1.u.as_vector());
        *du -= x_low.u.as_vector();
        mb::velocities(&dy.model, &mut dy.data, &self.du);
        let twist = mb::link_twist(&dy.model, &dy.data, ee);
        self.twist_rad_s += twist.ang.norm();
        self.twist_m_s += twist.lin.norm();
        let (r1, p1) = mb::link_pose(&dy.model, &dy.data, ee);
        dy.set_configuration(x_low);
        mb::forward_kinematics(&dy.model, &mut dy.data, &dy.cfg);
        let (r0, p0) = mb::link_pose(&dy.model, &dy.data, ee);
        let d = r1.transpose() * r0;
        let axis = Vector3::new(
            d[(2, 1)] - d[(1, 2)],
            d[(0, 2)] - d[(2, 0)],
            d[(1, 0)] - d[(0, 1)],
        );
        self.position_m += (p1 - p0).norm();
        self.angle_rad += 0.5 * axis.norm();
    }
}
