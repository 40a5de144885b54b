//! The plant's state and its derivative: the weighted sums the integrators take, for
//! the whole state and for the world alone (target and orbit).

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

/// `out = s + h k`, in place.
pub(super) fn add_scaled(out: &mut PlantState, s: &PlantState, k: &Deriv, h: f64) {
    out.contact_impulse = s.contact_impulse + k.contact_impulse * h;
    out.contact_angular_impulse = s.contact_angular_impulse + k.contact_angular_impulse * h;
    out.base_quat = s.base_quat + k.base_quat * h;
    out.r0 = s.r0 + k.r0 * h;
    out.qm.copy_from(&s.qm);
    out.qm.axpy(h, &k.qm, 1.0);
    out.u.as_vector_mut().copy_from(s.u.as_vector());
    out.u.as_vector_mut().axpy(h, &k.u, 1.0);
    out.target_quat = s.target_quat + k.target_quat * h;
    out.target_omega = s.target_omega + k.target_omega * h;
    out.target_position = s.target_position + k.target_position * h;
    out.target_velocity = s.target_velocity + k.target_velocity * h;
    out.orbit = s.orbit.add_scaled(&k.orbit, h);
}

/// `acc += w k`, in place.
pub(super) fn accumulate(acc: &mut PlantState, k: &Deriv, w: f64) {
    acc.contact_impulse += k.contact_impulse * w;
    acc.contact_angular_impulse += k.contact_angular_impulse * w;
    acc.base_quat += k.base_quat * w;
    acc.r0 += k.r0 * w;
    acc.qm.axpy(w, &k.qm, 1.0);
    acc.u.as_vector_mut().axpy(w, &k.u, 1.0);
    acc.target_quat += k.target_quat * w;
    acc.target_omega += k.target_omega * w;
    acc.target_position += k.target_position * w;
    acc.target_velocity += k.target_velocity * w;
    acc.orbit = acc.orbit.add_scaled(&k.orbit, w);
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

/// `out = s + h k` for the target and the orbit only.
pub(super) fn add_scaled_world(out: &mut PlantState, s: &PlantState, k: &Deriv, h: f64) {
    out.target_quat = s.target_quat + k.target_quat * h;
    out.target_omega = s.target_omega + k.target_omega * h;
    out.target_position = s.target_position + k.target_position * h;
    out.target_velocity = s.target_velocity + k.target_velocity * h;
    out.orbit = s.orbit.add_scaled(&k.orbit, h);
}

/// `acc += w k` for the target and the orbit only.
pub(super) fn accumulate_world(acc: &mut PlantState, k: &Deriv, w: f64) {
    acc.target_quat += k.target_quat * w;
    acc.target_omega += k.target_omega * w;
    acc.target_position += k.target_position * w;
    acc.target_velocity += k.target_velocity * w;
    acc.orbit = acc.orbit.add_scaled(&k.orbit, w);
}
