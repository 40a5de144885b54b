//! Articulated-body forward dynamics: `u_dot = H^-1 (tau + J^T w_ext - C u)`.
//!
//! The recursion runs in inertial axes about the fixed point `o` at the base CoM, so
//! articulated inertias pass from child to parent by plain addition (no frame changes), and
//! the floating base is solved last as a 6x6 symmetric positive definite system.

use nalgebra::{Matrix6, Vector6};

use crate::data::Data;
use crate::kinematics::{forward_kinematics, update_inertias};
use crate::model::Model;
use crate::rnea::subtract_external;
use crate::spatial::{Force, Inertia6, Motion};
use crate::state::{Configuration, GenAcceleration, GenForce, GenVelocity, LinkWrench};

/// Forward dynamics into `data.udot`: accelerations at state `(q, u)` under generalized
/// forces `tau` and external link wrenches `ext` (one per link, base first; `None` = none).
pub fn aba<'d>(
    model: &Model,
    data: &'d mut Data,
    q: &Configuration,
    u: &GenVelocity,
    tau: &GenForce,
    ext: Option<&[LinkWrench]>,
) -> &'d GenAcceleration {
    forward_kinematics(model, data, q);
    aba_from_kinematics(model, data, u, tau, ext)
}

/// [`aba`] at the configuration of the last [`forward_kinematics`] call (saves redoing
/// it when the caller needed link frames first, e.g. for external wrenches).
pub fn aba_from_kinematics<'d>(
    model: &Model,
    data: &'d mut Data,
    u: &GenVelocity,
    tau: &GenForce,
    ext: Option<&[LinkWrench]>,
) -> &'d GenAcceleration {
    update_inertias(model, data);
    let v0 = crate::kinematics::base_twist(data, u);
    {
        let b = &mut data.bodies[0];
        b.v = v0;
        b.c = Motion::ZERO;
        b.ia = Inertia6::from(&b.inertia);
        b.pa = v0.cross_force(&b.inertia.mul_motion(&v0));
    }
    let um = u.joints();
    for k in 1..model.n_bodies() {
        let vp = data.bodies[model.bodies[k].parent].v;
        let b = &mut data.bodies[k];
        let sq = b.s.scale(um[k - 1]);
        b.v = vp + sq;
        b.c = vp.cross_motion(&sq);
        b.ia = Inertia6::from(&b.inertia);
        b.pa = b.v.cross_force(&b.inertia.mul_motion(&b.v));
    }
    if let Some(ext) = ext {
        subtract_external(model, data, ext);
    }
    let taum = tau.joints();
    for k in (1..model.n_bodies()).rev() {
        let parent = model.bodies[k].parent;
        let b = &mut data.bodies[k];
        let u_col = b.ia.mul_motion(&b.s);
        let d_inv = 1.0 / (b.s.dot(&u_col) + model.bodies[k].armature);
        let u_scalar = taum[k - 1] - b.s.dot(&b.pa);
        b.u = u_col;
        b.d_inv = d_inv;
        b.u_scalar = u_scalar;
        b.ia.sub_outer(&u_col, d_inv);
        let pa =
            b.pa + b.ia.mul_motion(&b.c) + Force::new(u_col.ang, u_col.lin) * (u_scalar * d_inv);
        let ia = b.ia;
        let p = &mut data.bodies[parent];
        p.ia.add_assign(&ia);
        p.pa += pa;
    }
    // Base: IA0 a0 = F0 - pA0, F0 = [R0 n_B; f_I] about o = r0.
    let b0 = &data.bodies[0];
    let f0 = Force::new(data.rot0 * tau.base_angular(), tau.base_linear()) - b0.pa;
    let m: Matrix6<f64> = b0.ia.to_matrix6();
    let rhs = Vector6::new(f0.ang.x, f0.ang.y, f0.ang.z, f0.lin.x, f0.lin.y, f0.lin.z);
    // Positive definite for any valid model at a finite state; otherwise NaN goes on (no
    // panic in a step) and the caller's finiteness check reports it.
    let a0v = match m.cholesky() {
        Some(c) => c.solve(&rhs),
        None => Vector6::repeat(f64::NAN),
    };
    let a0 = Motion::new(a0v.fixed_rows::<3>(0).into(), a0v.fixed_rows::<3>(3).into());
    data.bodies[0].a = a0;
    for k in 1..model.n_bodies() {
        let ap = data.bodies[model.bodies[k].parent].a;
        let b = &mut data.bodies[k];
        let a = ap + b.c;
        let qdd = (b.u_scalar - a.dot(&b.u)) * b.d_inv;
        b.a = a + b.s.scale(qdd);
        data.udot.joints_mut()[k - 1] = qdd;
    }
    // u_dot0 = [R0^T omega_dot_I; r0_ddot], r0_ddot = a0_lin + omega x r0_dot.
    data.udot.set_base_angular(&data.rot0.tr_mul(&a0.ang));
    data.udot.set_base_linear(&(a0.lin + v0.ang.cross(&v0.lin)));
    &data.udot
}
