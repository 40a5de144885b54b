//! Composite-rigid-body algorithm: the generalized inertia matrix H (SPART's GIM),
//! `KE = 0.5 u^T H u` in `u = [omega_B; r0_dot_I; um]`.

use nalgebra::DMatrix;

use crate::data::Data;
use crate::kinematics::{forward_kinematics, update_inertias};
use crate::model::Model;
use crate::spatial::{skew, Inertia};
use crate::state::Configuration;

/// Subtree (composite) inertias at `o` into `data.composite` (needs kinematics and inertias).
pub(crate) fn composite_inertias(model: &Model, data: &mut Data) {
    for k in 0..model.n_bodies() {
        data.composite[k] = data.bodies[k].inertia;
    }
    for k in (1..model.n_bodies()).rev() {
        let c = data.composite[k];
        data.composite[model.bodies[k].parent] += c;
    }
}

/// Computes H into `data.h` and returns it.
pub fn crba<'d>(model: &Model, data: &'d mut Data, q: &Configuration) -> &'d DMatrix<f64> {
    forward_kinematics(model, data, q);
    update_inertias(model, data);
    composite_inertias(model, data);
    let rot0 = data.rot0;
    let h = &mut data.h;
    for k in 1..model.n_bodies() {
        let col = 5 + k;
        let f = data.composite[k].mul_motion(&data.bodies[k].s);
        h[(col, col)] = data.bodies[k].s.dot(&f) + model.bodies[k].armature;
        let mut j = model.bodies[k].parent;
        while j != 0 {
            let v = data.bodies[j].s.dot(&f);
            h[(5 + j, col)] = v;
            h[(col, 5 + j)] = v;
            j = model.bodies[j].parent;
        }
        let n_b = rot0.tr_mul(&f.ang);
        for r in 0..3 {
            h[(r, col)] = n_b[r];
            h[(col, r)] = n_b[r];
            h[(3 + r, col)] = f.lin[r];
            h[(col, 3 + r)] = f.lin[r];
        }
    }
    // Base block: P^T M0 P with P = blkdiag(R0, E).
    let Inertia {
        mass,
        h: first,
        ibar,
    } = data.composite[0];
    let a = rot0.tr_mul(&ibar) * rot0;
    let b = rot0.tr_mul(&skew(&first));
    for r in 0..3 {
        for c in 0..3 {
            h[(r, c)] = a[(r.min(c), r.max(c))];
            h[(r, 3 + c)] = b[(r, c)];
            h[(3 + c, r)] = b[(r, c)];
            h[(3 + r, 3 + c)] = if r == c { mass } else { 0.0 };
        }
    }
    &data.h
}
