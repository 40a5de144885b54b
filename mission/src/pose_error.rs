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

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Rotation3, Unit};

    fn rot(axis: [f64; 3], angle: f64) -> Matrix3<f64> {
        let axis = Unit::new_normalize(Vector3::from(axis));
        *Rotation3::from_axis_angle(&axis, angle).matrix()
    }

    #[test]
    fn the_position_error_splits_along_and_normal_to_the_desired_z_axis() {
        // The desired frame turned so that its z axis is O's x axis.
        let r_des = rot([0.0, 1.0, 0.0], std::f64::consts::FRAC_PI_2);
        let p_des = Vector3::new(1.0, 2.0, 3.0);
        let e = PoseError::new(
            &r_des,
            &(p_des + Vector3::new(0.03, -0.04, 0.0)),
            &r_des,
            &p_des,
        );
        assert!((e.axial - 0.03).abs() < 1e-15, "{e:?}");
        assert!((e.normal - 0.04).abs() < 1e-15, "{e:?}");
        assert!((e.position() - 0.05).abs() < 1e-15);
        assert_eq!(e.angle, 0.0);
        let behind = PoseError::new(&r_des, &(p_des - Vector3::x() * 0.02), &r_des, &p_des);
        assert!(
            (behind.axial + 0.02).abs() < 1e-15,
            "signed: short of the frame"
        );
    }

    #[test]
    fn the_attitude_error_is_the_relative_rotation_angle_in_any_common_frame() {
        let r_des = rot([0.3, -0.5, 0.8], 1.1);
        let p = Vector3::zeros();
        for angle in [1e-9, 1e-4, 0.05, 1.0, 3.0, std::f64::consts::PI - 1e-6] {
            let r_ee = r_des * rot([0.6, 0.0, -0.8], angle);
            let e = PoseError::new(&r_ee, &p, &r_des, &p);
            assert!(
                (e.angle - angle).abs() < 1e-12 * angle.max(1.0),
                "{angle}: {}",
                e.angle
            );
            // The same pose seen from another frame: the same errors.
            let c = rot([1.0, 2.0, 3.0], 0.7);
            let moved = PoseError::new(&(c * r_ee), &(c * p), &(c * r_des), &(c * p));
            assert!((moved.angle - e.angle).abs() < 1e-12, "{angle}");
        }
    }
}
