//! The plant's state and its derivative: the one weighted sum the integrators take, over
//! the whole state or the world alone (target and orbit).

use super::*;

impl Deriv {
    pub(super) fn zeros(n: usize) -> Self {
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

/// The part of the state a weighted sum covers: all of it, or the world alone (the target
/// and the reference orbit, which RK4 integrates beside an implicit servicer step).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Part {
    Whole,
    World,
}

/// The one weighted sum every integrator takes, element by element over `part` of the
/// state: `out = base + w k` with a `base`, else `out += w k`. A new state component is one
/// line here.
pub(super) fn axpy(out: &mut PlantState, base: Option<&PlantState>, k: &Deriv, w: f64, part: Part) {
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
    component!(target_quat.coords);
    component!(target_omega);
    component!(target_position);
    component!(target_velocity);
    out.orbit = base.map_or(out.orbit, |b| b.orbit).add_scaled(&k.orbit, w);
}

/// `0.5 q (0, w)`.
#[inline]
pub(super) fn quat_rate(q: &Quaternion<f64>, w: &Vector3<f64>) -> Quaternion<f64> {
    q * Quaternion::new(0.0, w.x, w.y, w.z) * 0.5
}

/// `q exp(dtheta / 2)`: a body-frame error rotation applied to `q`.
pub(super) fn perturb(q: &Quaternion<f64>, dtheta: &Vector3<f64>) -> Quaternion<f64> {
    (UnitQuaternion::new_unchecked(*q) * UnitQuaternion::new(*dtheta)).into_inner()
}

/// The target's pose and motion in O.
pub(super) fn target_motion(s: &PlantState) -> TargetMotion {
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
