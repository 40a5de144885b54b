//! Spatial (6D) algebra in the inertial axes.
//!
//! Conventions (SPART, Featherstone): motion vectors are `[omega; v]`, force vectors are
//! `[n; f]` (angular part first). All spatial quantities inside the algorithms are projected
//! in the inertial frame I and referenced to one point `o` fixed in I that coincides, at the
//! instant of evaluation, with the base CoM `r0`. Positions named `*_rel` are relative to `o`.

use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};

/// The unit quaternion of rotation matrix `r`: nalgebra's closed form
/// (`UnitQuaternion::from_rotation_matrix`, the branch on the largest of the trace and the
/// diagonal, so the sign convention is nalgebra's), renormalised. No iteration: a matrix
/// with NaN in it gives a NaN quaternion at once.
pub fn quaternion_of(r: &Matrix3<f64>) -> UnitQuaternion<f64> {
    let q = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(*r));
    UnitQuaternion::new_normalize(q.into_inner())
}

/// Skew-symmetric matrix `[a]x` with `[a]x b = a x b`.
#[inline(always)]
pub fn skew(a: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -a.z, a.y, a.z, 0.0, -a.x, -a.y, a.x, 0.0)
}

/// The rotation of roll-pitch-yaw angles in degrees (nalgebra's `from_euler_angles`:
/// `Rz(yaw) Ry(pitch) Rx(roll)`), as scenarios and URDF write attitudes.
pub fn rpy_deg(v: &[f64; 3]) -> Matrix3<f64> {
    nalgebra::Rotation3::from_euler_angles(v[0].to_radians(), v[1].to_radians(), v[2].to_radians())
        .into_inner()
}

/// A motion vector (twist or spatial acceleration) `[omega; v_o]`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Motion {
    pub ang: Vector3<f64>,
    pub lin: Vector3<f64>,
}

/// A force vector (wrench or momentum) `[n_o; f]`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Force {
    pub ang: Vector3<f64>,
    pub lin: Vector3<f64>,
}

impl Motion {
    pub const ZERO: Motion = Motion {
        ang: Vector3::new(0.0, 0.0, 0.0),
        lin: Vector3::new(0.0, 0.0, 0.0),
    };

    #[inline(always)]
    pub fn new(ang: Vector3<f64>, lin: Vector3<f64>) -> Self {
        Self { ang, lin }
    }

    /// Motion cross product `self x m` (the derivative of `m` carried by a body moving with `self`).
    #[inline(always)]
    pub fn cross_motion(&self, m: &Motion) -> Motion {
        Motion {
            ang: self.ang.cross(&m.ang),
            lin: self.ang.cross(&m.lin) + self.lin.cross(&m.ang),
        }
    }

    /// Force cross product `self x* f`.
    #[inline(always)]
    pub fn cross_force(&self, f: &Force) -> Force {
        Force {
            ang: self.ang.cross(&f.ang) + self.lin.cross(&f.lin),
            lin: self.ang.cross(&f.lin),
        }
    }

    /// Scalar product with a force (power).
    #[inline(always)]
    pub fn dot(&self, f: &Force) -> f64 {
        self.ang.dot(&f.ang) + self.lin.dot(&f.lin)
    }

    #[inline(always)]
    pub fn scale(&self, s: f64) -> Motion {
        Motion {
            ang: self.ang * s,
            lin: self.lin * s,
        }
    }

    /// Velocity of the point at `p_rel` (relative to `o`) of a body moving with this twist.
    #[inline(always)]
    pub fn point_velocity(&self, p_rel: &Vector3<f64>) -> Vector3<f64> {
        self.lin + self.ang.cross(p_rel)
    }
}

impl std::ops::Add for Motion {
    type Output = Motion;
    #[inline(always)]
    fn add(self, o: Motion) -> Motion {
        Motion {
            ang: self.ang + o.ang,
            lin: self.lin + o.lin,
        }
    }
}

impl std::ops::AddAssign for Motion {
    #[inline(always)]
    fn add_assign(&mut self, o: Motion) {
        self.ang += o.ang;
        self.lin += o.lin;
    }
}

impl Force {
    pub const ZERO: Force = Force {
        ang: Vector3::new(0.0, 0.0, 0.0),
        lin: Vector3::new(0.0, 0.0, 0.0),
    };

    #[inline(always)]
    pub fn new(ang: Vector3<f64>, lin: Vector3<f64>) -> Self {
        Self { ang, lin }
    }

    /// The same wrench with its moment taken about a point at `p_rel` instead of `o`
    /// (i.e. a wrench `[n_p; f]` applied at `p` expressed at `o`: `n_o = n_p + p x f`).
    #[inline(always)]
    pub fn applied_at(n_p: Vector3<f64>, f: Vector3<f64>, p_rel: &Vector3<f64>) -> Force {
        Force {
            ang: n_p + p_rel.cross(&f),
            lin: f,
        }
    }
}

impl std::ops::Add for Force {
    type Output = Force;
    #[inline(always)]
    fn add(self, o: Force) -> Force {
        Force {
            ang: self.ang + o.ang,
            lin: self.lin + o.lin,
        }
    }
}

impl std::ops::Sub for Force {
    type Output = Force;
    #[inline(always)]
    fn sub(self, o: Force) -> Force {
        Force {
            ang: self.ang - o.ang,
            lin: self.lin - o.lin,
        }
    }
}

impl std::ops::Mul<f64> for Force {
    type Output = Force;
    #[inline(always)]
    fn mul(self, s: f64) -> Force {
        Force {
            ang: self.ang * s,
            lin: self.lin * s,
        }
    }
}

impl std::ops::AddAssign for Force {
    #[inline(always)]
    fn add_assign(&mut self, o: Force) {
        self.ang += o.ang;
        self.lin += o.lin;
    }
}

impl std::ops::SubAssign for Force {
    #[inline(always)]
    fn sub_assign(&mut self, o: Force) {
        self.ang -= o.ang;
        self.lin -= o.lin;
    }
}

/// Rigid-body spatial inertia about `o`: mass `m`, first moment `h = m c` (c = CoM
/// relative to `o`) and rotational inertia about `o`, `ibar = I_c - m [c]x [c]x`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Inertia {
    pub mass: f64,
    pub h: Vector3<f64>,
    pub ibar: Matrix3<f64>,
}

impl Default for Inertia {
    fn default() -> Self {
        Self::ZERO
    }
}

impl Inertia {
    pub const ZERO: Inertia = Inertia {
        mass: 0.0,
        h: Vector3::new(0.0, 0.0, 0.0),
        ibar: Matrix3::new(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
    };

    /// Inertia of a body of mass `m` with CoM at `c_rel` and rotational inertia `i_com`
    /// about its CoM (inertial axes).
    #[inline(always)]
    pub fn from_com(mass: f64, c_rel: &Vector3<f64>, i_com: &Matrix3<f64>) -> Self {
        let h = c_rel * mass;
        // -m [c]x[c]x = m (|c|^2 E - c c^T)
        let cc = c_rel.dot(c_rel);
        let mut ibar = *i_com;
        ibar[(0, 0)] += mass * (cc - c_rel.x * c_rel.x);
        ibar[(1, 1)] += mass * (cc - c_rel.y * c_rel.y);
        ibar[(2, 2)] += mass * (cc - c_rel.z * c_rel.z);
        let xy = -h.x * c_rel.y;
        let xz = -h.x * c_rel.z;
        let yz = -h.y * c_rel.z;
        ibar[(0, 1)] += xy;
        ibar[(1, 0)] += xy;
        ibar[(0, 2)] += xz;
        ibar[(2, 0)] += xz;
        ibar[(1, 2)] += yz;
        ibar[(2, 1)] += yz;
        Self { mass, h, ibar }
    }

    /// `I v`: the momentum of a body moving with twist `v`.
    #[inline(always)]
    pub fn mul_motion(&self, v: &Motion) -> Force {
        Force {
            ang: self.ibar * v.ang + self.h.cross(&v.lin),
            lin: v.lin * self.mass - self.h.cross(&v.ang),
        }
    }

    /// Kinetic energy `0.5 v^T I v`.
    #[inline(always)]
    pub fn kinetic_energy(&self, v: &Motion) -> f64 {
        0.5 * v.dot(&self.mul_motion(v))
    }
}

impl std::ops::AddAssign for Inertia {
    #[inline(always)]
    fn add_assign(&mut self, o: Inertia) {
        self.mass += o.mass;
        self.h += o.h;
        self.ibar += o.ibar;
    }
}

/// A symmetric 6x6 spatial (articulated) inertia `[A B; B^T D]`, A and D symmetric.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Inertia6 {
    pub a: Matrix3<f64>,
    pub b: Matrix3<f64>,
    pub d: Matrix3<f64>,
}

impl Default for Inertia6 {
    fn default() -> Self {
        Self {
            a: Matrix3::zeros(),
            b: Matrix3::zeros(),
            d: Matrix3::zeros(),
        }
    }
}

impl From<&Inertia> for Inertia6 {
    #[inline(always)]
    fn from(i: &Inertia) -> Self {
        Self {
            a: i.ibar,
            b: skew(&i.h),
            d: Matrix3::from_diagonal_element(i.mass),
        }
    }
}

impl Inertia6 {
    #[inline(always)]
    pub fn mul_motion(&self, v: &Motion) -> Force {
        Force {
            ang: self.a * v.ang + self.b * v.lin,
            lin: self.b.tr_mul(&v.ang) + self.d * v.lin,
        }
    }

    /// `self -= u u^T * s` for a force-like column `u` (rank-one downdate).
    #[inline(always)]
    pub fn sub_outer(&mut self, u: &Force, s: f64) {
        let ua = u.ang * s;
        let ul = u.lin * s;
        self.a -= ua * u.ang.transpose();
        self.b -= ua * u.lin.transpose();
        self.d -= ul * u.lin.transpose();
    }

    #[inline(always)]
    pub fn add_assign(&mut self, o: &Inertia6) {
        self.a += o.a;
        self.b += o.b;
        self.d += o.d;
    }

    /// As a full 6x6 matrix.
    pub fn to_matrix6(&self) -> nalgebra::Matrix6<f64> {
        let mut m = nalgebra::Matrix6::zeros();
        m.fixed_view_mut::<3, 3>(0, 0).copy_from(&self.a);
        m.fixed_view_mut::<3, 3>(0, 3).copy_from(&self.b);
        m.fixed_view_mut::<3, 3>(3, 0)
            .copy_from(&self.b.transpose());
        m.fixed_view_mut::<3, 3>(3, 3).copy_from(&self.d);
        m
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inertia_matches_featherstone_form() {
        let m = 3.0;
        let c = Vector3::new(0.3, -0.2, 0.5);
        let ic = Matrix3::new(2.0, 0.1, 0.0, 0.1, 3.0, -0.2, 0.0, -0.2, 1.5);
        let i = Inertia::from_com(m, &c, &ic);
        let expected = ic - skew(&c) * skew(&c) * m;
        assert!((i.ibar - expected).norm() < 1e-14);
        let v = Motion::new(Vector3::new(0.1, 0.2, -0.3), Vector3::new(1.0, -2.0, 0.5));
        let p = i.mul_motion(&v);
        let vc = v.point_velocity(&c);
        assert!((p.lin - vc * m).norm() < 1e-14);
        assert!((p.ang - (ic * v.ang + c.cross(&(vc * m)))).norm() < 1e-14);
        let i6 = Inertia6::from(&i);
        let p6 = i6.mul_motion(&v);
        assert!((p6.ang - p.ang).norm() < 1e-14 && (p6.lin - p.lin).norm() < 1e-14);
    }
}
