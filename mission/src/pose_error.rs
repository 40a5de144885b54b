//! End-effector pose error against a desired frame, split as in Fig. 4 of *Design of a versatile space manipulator functional engineering simulator for IOS*:
//! position error along the desired frame's z axis (axial), normal to it, and the
//! attitude error angle.

use nalgebra::{Matrix3, Vector3};

/// Pose error of `(r_ee, p_ee)` against `(r_des, p_des)`, all in one frame.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PoseError {
    /// Along the desired z axis [m] (signed).
    pub axial: f64,
    /// Normal to it [m] (>= 0).
    pub normal: f64,
    /// Rotation angle between the frames [rad], in [0, pi].
    pub angle: f64,
}

impl PoseError {
    pub fn new(
        r_ee: &Matrix3<f64>,
        p_ee: &Vector3<f64>,
        r_des: &Matrix3<f64>,
        p_des: &Vector3<f64>,
    ) -> Self {
        let e = p_ee - p_des;
        let z = r_des.column(2).into_owned();
        let axial = e.dot(&z);
        let normal = (e - z * axial).norm();
        let rel = r_des.transpose() * r_ee;
        // angle from the trace, robust near 0 and pi through the quaternion.
        let angle = spacehil_multibody::quaternion_of(&rel).angle();
        Self {
            axial,
            normal,
            angle,
        }
    }

    /// Position error magnitude [m].
    pub fn position(&self) -> f64 {
        (self.axial * self.axial + self.normal * self.normal).sqrt()
    }
}
