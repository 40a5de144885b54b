//! A classical RK4 on the free-floating state, as the reference data was made:
//! y = [quat(R0), r0, qm, u], quat_dot = 0.5 quat * (0, omega_B), r0_dot = u0[3..6],
//! quaternion renormalised after each step.

use nalgebra::{DVector, Quaternion, UnitQuaternion, Vector3};
use spacehil_multibody as mb;

#[derive(Clone)]
pub struct FreeState {
    pub quat: UnitQuaternion<f64>,
    pub r0: Vector3<f64>,
    pub qm: DVector<f64>,
    pub u: mb::GenVelocity,
}

impl FreeState {
    pub fn configuration(&self) -> mb::Configuration {
        mb::Configuration {
            base_com_inertial: self.r0,
            rot_base_to_inertial: self.quat.to_rotation_matrix().into_inner(),
            joint_positions: self.qm.clone(),
        }
    }
}

type Deriv = (Quaternion<f64>, Vector3<f64>, DVector<f64>, DVector<f64>);

fn deriv(m: &mb::Model, d: &mut mb::Data, s: &FreeState, tau: &mb::GenForce) -> Deriv {
    let udot = mb::aba(m, d, &s.configuration(), &s.u, tau, None)
        .as_vector()
        .clone();
    let w = s.u.base_angular();
    let qd = s.quat.quaternion() * Quaternion::new(0.0, w.x, w.y, w.z) * 0.5;
    (
        qd,
        s.u.base_linear(),
        DVector::from_column_slice(s.u.joints()),
        udot,
    )
}

fn add(s: &FreeState, k: &Deriv, h: f64) -> FreeState {
    FreeState {
        quat: UnitQuaternion::new_unchecked(s.quat.quaternion() + k.0 * h),
        r0: s.r0 + k.1 * h,
        qm: &s.qm + &k.2 * h,
        u: mb::GenVec::from_vector(s.u.as_vector() + &k.3 * h),
    }
}

/// One RK4 step of length `dt` under generalized forces `tau_at(t)`.
pub fn rk4_step(
    m: &mb::Model,
    d: &mut mb::Data,
    s: &FreeState,
    t: f64,
    dt: f64,
    tau_at: &dyn Fn(f64) -> mb::GenForce,
) -> FreeState {
    let k1 = deriv(m, d, s, &tau_at(t));
    let k2 = deriv(m, d, &add(s, &k1, dt / 2.0), &tau_at(t + dt / 2.0));
    let k3 = deriv(m, d, &add(s, &k2, dt / 2.0), &tau_at(t + dt / 2.0));
    let k4 = deriv(m, d, &add(s, &k3, dt), &tau_at(t + dt));
    let quat = s.quat.quaternion() + (k1.0 + k2.0 * 2.0 + k3.0 * 2.0 + k4.0) * (dt / 6.0);
    FreeState {
        quat: UnitQuaternion::from_quaternion(quat),
        r0: s.r0 + (k1.1 + k2.1 * 2.0 + k3.1 * 2.0 + k4.1) * (dt / 6.0),
        qm: &s.qm + (&k1.2 + &k2.2 * 2.0 + &k3.2 * 2.0 + &k4.2) * (dt / 6.0),
        u: mb::GenVec::from_vector(
            s.u.as_vector() + (&k1.3 + &k2.3 * 2.0 + &k3.3 * 2.0 + &k4.3) * (dt / 6.0),
        ),
    }
}
