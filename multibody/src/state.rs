//! Typed generalized coordinates in SPART's convention.
//!
//! - configuration `q = [q0; qm]`: base CoM position `r0` in I, attitude `R0` (B -> I,
//!   `v_I = R0 v_B`), joint positions `qm`;
//! - velocity `u = [u0; um]`, `u0 = [omega_B; r0_dot_I]`: base angular velocity in **B**,
//!   base CoM velocity in **I**, then joint rates;
//! - acceleration `u_dot`, the time derivative of `u` component by component;
//! - generalized force `tau = [tau0; taum]`, `tau0 = [n_B; f_I]`: torque about the base CoM
//!   in B, force in I, then joint torques/forces.
//!
//! B is the base link's URDF `<inertial>` frame (origin at the base CoM).

use std::marker::PhantomData;

use nalgebra::{DVector, Matrix3, Vector3};

use crate::model::Model;

/// Base pose and joint positions.
#[derive(Clone, Debug, PartialEq)]
pub struct Configuration {
    /// `r0`: base CoM position in I [m].
    pub base_com_inertial: Vector3<f64>,
    /// `R0`: rotation of B into I (`v_I = R0 v_B`).
    pub rot_base_to_inertial: Matrix3<f64>,
    /// `qm` [rad or m], coordinate order of [`Model::joints`].
    pub joint_positions: DVector<f64>,
}

impl Configuration {
    /// The base at the origin, aligned with I, all joints at zero.
    pub fn neutral(model: &Model) -> Self {
        Self {
            base_com_inertial: Vector3::zeros(),
            rot_base_to_inertial: Matrix3::identity(),
            joint_positions: DVector::zeros(model.n_joints()),
        }
    }
}

/// Marker for what a [`GenVec`] holds.
pub trait Kind {}

/// `u = [omega_B; r0_dot_I; um]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Velocity;
/// `u_dot = [omega_dot_B; r0_ddot_I; um_dot]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Acceleration;
/// `tau = [n_B; f_I; taum]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Effort;
impl Kind for Velocity {}
impl Kind for Acceleration {}
impl Kind for Effort {}

/// A generalized vector of length 6 + n: base angular part (3, in B), base linear part
/// (3, in I), joint part (n).
#[derive(Clone, Debug, PartialEq)]
pub struct GenVec<K: Kind> {
    data: DVector<f64>,
    _kind: PhantomData<K>,
}

pub type GenVelocity = GenVec<Velocity>;
pub type GenAcceleration = GenVec<Acceleration>;
pub type GenForce = GenVec<Effort>;

impl<K: Kind> GenVec<K> {
    pub fn zeros(model: &Model) -> Self {
        Self::from_vector(DVector::zeros(model.n_dof()))
    }

    pub fn from_vector(data: DVector<f64>) -> Self {
        assert!(
            data.len() >= 6,
            "a generalized vector has at least 6 entries"
        );
        Self {
            data,
            _kind: PhantomData,
        }
    }

    pub fn from_slice(values: &[f64]) -> Self {
        Self::from_vector(DVector::from_column_slice(values))
    }

    /// Base angular part (3), in B.
    #[inline]
    pub fn base_angular(&self) -> Vector3<f64> {
        Vector3::new(self.data[0], self.data[1], self.data[2])
    }

    /// Base linear part (3), in I.
    #[inline]
    pub fn base_linear(&self) -> Vector3<f64> {
        Vector3::new(self.data[3], self.data[4], self.data[5])
    }

    #[inline]
    pub fn set_base_angular(&mut self, v: &Vector3<f64>) {
        self.data.fixed_rows_mut::<3>(0).copy_from(v);
    }

    #[inline]
    pub fn set_base_linear(&mut self, v: &Vector3<f64>) {
        self.data.fixed_rows_mut::<3>(3).copy_from(v);
    }

    /// Joint part (n), coordinate order.
    #[inline]
    pub fn joints(&self) -> &[f64] {
        &self.data.as_slice()[6..]
    }

    #[inline]
    pub fn joints_mut(&mut self) -> &mut [f64] {
        &mut self.data.as_mut_slice()[6..]
    }

    #[inline]
    pub fn as_slice(&self) -> &[f64] {
        self.data.as_slice()
    }

    #[inline]
    pub fn as_mut_slice(&mut self) -> &mut [f64] {
        self.data.as_mut_slice()
    }

    #[inline]
    pub fn as_vector(&self) -> &DVector<f64> {
        &self.data
    }

    #[inline]
    pub fn as_vector_mut(&mut self) -> &mut DVector<f64> {
        &mut self.data
    }

    pub fn len(&self) -> usize {
        self.data.len()
    }

    pub fn is_empty(&self) -> bool {
        false
    }

    pub fn fill(&mut self, v: f64) {
        self.data.fill(v);
    }
}

/// An external wrench on a link, `[n; f]` in I, applied at the link's CoM.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LinkWrench {
    /// Torque about the link CoM, in I [N m].
    pub torque_inertial: Vector3<f64>,
    /// Force in I [N].
    pub force_inertial: Vector3<f64>,
}
