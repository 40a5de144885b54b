//! Recursive Newton-Euler inverse dynamics: `tau = H u_dot + C u - J^T w_ext`.

use crate::data::Data;
use crate::kinematics::{forward_kinematics, update_inertias};
use crate::model::Model;
use crate::spatial::{Force, Motion};
use crate::state::{Configuration, GenAcceleration, GenForce, GenVelocity, LinkWrench};

/// Subtracts the external link wrenches (in I at link CoMs), moved to `o`, from the body
/// forces in `data.bodies[*].pa`.
pub(crate) fn subtract_external(model: &Model, data: &mut Data, ext: &[LinkWrench]) {
    assert_eq!(ext.len(), model.links.len(), "one external wrench per link");
    for (link, w) in model.links.iter().zip(ext) {
        let b = &mut data.bodies[link.body];
        let c = b.pos_rel + b.rot * link.com_in_body;
        b.pa -= Force::applied_at(w.torque_inertial, w.force_inertial, &c);
    }
}

/// Inverse dynamics into `data.tau`: the generalized forces that produce `udot` at state
/// `(q, u)` under the external link wrenches `ext` (one per link, base first; `None` = none).
pub fn rnea<'d>(
    model: &Model,
    data: &'d mut Data,
    q: &Configuration,
    u: &GenVelocity,
    udot: &GenAcceleration,
    ext: Option<&[LinkWrench]>,
) -> &'d GenForce {
    forward_kinematics(model, data, q);
    update_inertias(model, data);
    let v0 = crate::kinematics::base_twist(data, u);
    // Spatial acceleration of the base at the fixed point o = r0: [R0 omega_dot_B; r0_ddot - omega x r0_dot].
    let a0 = Motion::new(
        data.rot0 * udot.base_angular(),
        udot.base_linear() - v0.ang.cross(&v0.lin),
    );
    {
        let b = &mut data.bodies[0];
        b.v = v0;
        b.a = a0;
        b.pa = b.inertia.mul_motion(&a0) + v0.cross_force(&b.inertia.mul_motion(&v0));
    }
    let um = u.joints();
    let umd = udot.joints();
    for k in 1..model.n_bodies() {
        let (vp, ap) = {
            let p = &data.bodies[model.bodies[k].parent];
            (p.v, p.a)
        };
        let b = &mut data.bodies[k];
        let sq = b.s.scale(um[k - 1]);
        b.v = vp + sq;
        b.a = ap + b.s.scale(umd[k - 1]) + vp.cross_motion(&sq);
        let iv = b.inertia.mul_motion(&b.v);
        b.pa = b.inertia.mul_motion(&b.a) + b.v.cross_force(&iv);
    }
    if let Some(ext) = ext {
        subtract_external(model, data, ext);
    }
    let tau = &mut data.tau;
    for k in (1..model.n_bodies()).rev() {
        let f = data.bodies[k].pa;
        tau.joints_mut()[k - 1] = data.bodies[k].s.dot(&f) + model.bodies[k].armature * umd[k - 1];
        data.bodies[model.bodies[k].parent].pa += f;
    }
    let f0 = data.bodies[0].pa;
    tau.set_base_angular(&data.rot0.tr_mul(&f0.ang));
    tau.set_base_linear(&f0.lin);
    &data.tau
}

/// Velocity-product forces `C(q, u) u` into `data.tau` (no gravity, no external wrench).
pub fn bias_forces<'d>(
    model: &Model,
    data: &'d mut Data,
    q: &Configuration,
    u: &GenVelocity,
    zero_udot: &GenAcceleration,
) -> &'d GenForce {
    debug_assert!(zero_udot.as_slice().iter().all(|&x| x == 0.0));
    rnea(model, data, q, u, zero_udot, None)
}
