//! The plant's state and its derivative: the one weighted sum the integrators take, over
//! the whole state or the world alone (target and orbit).
//!
//! State: servicer `(q_B->O, r0, qm, u)` in SPART coordinates relative to O, target
//! `(q_T->O, omega_T)` (its CoM is O's origin unless contact pushes it), reference orbit
//! `(r, r', th, th')`.

use nalgebra::{DVector, Quaternion, UnitQuaternion, Vector3};
use spacehil_multibody as mb;

use crate::contact::TargetMotion;
use crate::orbit::OrbitState;

/// The integrated state.
#[derive(Clone, Debug)]
pub struct PlantState {
    /// Base attitude B -> O (unit quaternion; renormalised after each step).
    pub base_quat: Quaternion<f64>,
    /// Base CoM in O [m].
    pub r0: Vector3<f64>,
    pub qm: DVector<f64>,
    /// `u = [omega_B; r0_dot_O; um]`.
    pub u: mb::GenVelocity,
    /// Target attitude T -> O.
    pub target_quat: Quaternion<f64>,
    /// Target angular velocity (inertial), in T [rad/s].
    pub target_omega: Vector3<f64>,
    /// Target CoM position and velocity in O [m], [m/s]: zero unless contact pushes it.
    pub target_position: Vector3<f64>,
    pub target_velocity: Vector3<f64>,
    /// What contact with the target has given the servicer so far, integrated with the
    /// state (so it is the momentum the integrator exchanged): impulse [N s] and angular
    /// impulse about the base CoM [N m s], in O.
    pub contact_impulse: Vector3<f64>,
    pub contact_angular_impulse: Vector3<f64>,
    pub orbit: OrbitState,
}

/// The state's time derivative, component by component.
#[derive(Clone, Debug)]
pub(crate) struct Deriv {
    pub base_quat: Quaternion<f64>,
    pub r0: Vector3<f64>,
    pub qm: DVector<f64>,
    pub u: DVector<f64>,
    pub target_quat: Quaternion<f64>,
    pub target_omega: Vector3<f64>,
    pub target_position: Vector3<f64>,
    pub target_velocity: Vector3<f64>,
    pub contact_impulse: Vector3<f64>,
    pub contact_angular_impulse: Vector3<f64>,
    pub orbit: OrbitState,
}

impl Deriv {
    pub(crate) fn zeros(n: usize) -> Self {
        Self {
            base_quat: Quaternion::new(0.0, 0.0, 0.0, 0.0),
            r0: Vector3::zeros(),
            qm: DVector::zeros(n),
            u: DVector::zeros(6 + n),
            target_quat: Quaternion::new(0.0, 0.0, 0.0, 0.0),
            target_omega: Vector3::zeros(),
            target_position: Vector3::zeros(),
            target_velocity: Vector3::zeros(),
            contact_impulse: Vector3::zeros(),
            contact_angular_impulse: Vector3::zeros(),
            orbit: OrbitState {
                r: 0.0,
                r_dot: 0.0,
                theta: 0.0,
                theta_dot: 0.0,
            },
        }
    }
}

/// The part of the state a weighted sum covers: all of it, the world alone (the target
/// and the reference orbit, which RK4 integrates beside an implicit servicer step), or the
/// orbit alone (beside an implicit step of servicer and target, with contact).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Part {
    Whole,
    World,
    Orbit,
}

/// The one weighted sum every integrator takes, element by element over `part` of the
/// state: `out = base + w k` with a `base`, else `out += w k`. A new state component is one
/// line here.
pub(crate) fn axpy(out: &mut PlantState, base: Option<&PlantState>, k: &Deriv, w: f64, part: Part) {
    fn each(x: &mut [f64], base: Option<&[f64]>, d: &[f64], w: f64) {
        for i in 0..x.len() {
            let b = base.map_or(x[i], |b| b[i]);
            x[i] = b + d[i] * w;
        }
    }
    macro_rules! component {
        ($($field:ident).+) => {
            each(
                out.$($field).+.as_mut_slice(),
                base.map(|b| b.$($field).+.as_slice()),
                k.$($field).+.as_slice(),
                w,
            )
        };
    }
    if part == Part::Whole {
        component!(contact_impulse);
        component!(contact_angular_impulse);
        component!(base_quat.coords);
        component!(r0);
        component!(qm);
        each(
            out.u.as_vector_mut().as_mut_slice(),
            base.map(|b| b.u.as_vector().as_slice()),
            k.u.as_slice(),
            w,
        );
    }
    if part != Part::Orbit {
        component!(target_quat.coords);
        component!(target_omega);
        component!(target_position);
        component!(target_velocity);
    }
    out.orbit = base.map_or(out.orbit, |b| b.orbit).add_scaled(&k.orbit, w);
}

/// `0.5 q (0, w)`.
#[inline]
pub(crate) fn quat_rate(q: &Quaternion<f64>, w: &Vector3<f64>) -> Quaternion<f64> {
    q * Quaternion::new(0.0, w.x, w.y, w.z) * 0.5
}

/// `q exp(dtheta / 2)`: a body-frame error rotation applied to `q`.
pub(crate) fn perturb(q: &Quaternion<f64>, dtheta: &Vector3<f64>) -> Quaternion<f64> {
    (UnitQuaternion::new_unchecked(*q) * UnitQuaternion::new(*dtheta)).into_inner()
}

/// The target's pose and motion in O.
pub(crate) fn target_motion(s: &PlantState) -> TargetMotion {
    let rot = UnitQuaternion::new_unchecked(s.target_quat)
        .to_rotation_matrix()
        .into_inner();
    TargetMotion {
        position: s.target_position,
        rot,
        velocity: s.target_velocity,
        omega_o: rot * s.target_omega,
    }
}

/// A quaternion as `[x, y, z, w]`.
pub(crate) fn quat_xyzw(q: &Quaternion<f64>) -> [f64; 4] {
    [q.i, q.j, q.k, q.w]
}

pub(crate) fn v3(v: &Vector3<f64>) -> [f64; 3] {
    [v.x, v.y, v.z]
}
