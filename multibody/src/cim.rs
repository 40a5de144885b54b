//! SPART's convective inertia matrix C (CIM): `H u_dot + C u = tau`, with
//! `C = sum_l N_l^T (M_l N_l_dot + Mdot_l N_l)` over every URDF link l, `N_l` the link's
//! CoM twist Jacobian, `M_l = blkdiag(I_l, m_l E)` and `Mdot_l = blkdiag([omega_l]x I_l, 0)`.
//! It satisfies `H_dot = C + C^T`. C is not unique; this is SPART's, which depends on the
//! split into links, so links merged into bodies for the other algorithms are kept apart here.
//!
//! Written about the fixed point `o` at `r0`, each link contributes
//! `N^T (M_o N_dot + K N)` with `K = [[omega]x I_c - m [c]x [v_c]x, 0; -m [v_c]x, 0]`
//! (c, v_c: CoM relative to `o` and its velocity), so
//! `C_jk = S_j^T (Mc_d S_dot_k + Kc_d S_k)` with d the deeper of the two columns' bodies and
//! `Mc`, `Kc` subtree sums.

use nalgebra::{DMatrix, Matrix3, Vector3};

use crate::crba::composite_inertias;
use crate::data::Data;
use crate::kinematics::{forward_kinematics, update_inertias, velocities};
use crate::model::Model;
use crate::spatial::{skew, Force, Motion};
use crate::state::{Configuration, GenVelocity};

/// Columns of the spatial Jacobian owned by body `d`: (column, S, S_dot).
fn columns(data: &Data, d: usize, out: &mut [(usize, Motion, Motion); 6]) -> usize {
    if d == 0 {
        let v0 = data.bodies[0].v;
        for i in 0..3 {
            let e = data.rot0.column(i).into_owned();
            out[i] = (
                i,
                Motion::new(e, Vector3::zeros()),
                Motion::new(v0.ang.cross(&e), v0.lin.cross(&e)),
            );
            out[3 + i] = (
                3 + i,
                Motion::new(Vector3::zeros(), Vector3::ith(i, 1.0)),
                Motion::ZERO,
            );
        }
        6
    } else {
        let b = &data.bodies[d];
        out[0] = (5 + d, b.s, b.v.cross_motion(&b.s));
        1
    }
}

/// Computes C into `data.c` and returns it.
pub fn cim<'d>(
    model: &Model,
    data: &'d mut Data,
    q: &Configuration,
    u: &GenVelocity,
) -> &'d DMatrix<f64> {
    forward_kinematics(model, data, q);
    update_inertias(model, data);
    velocities(model, data, u);
    composite_inertias(model, data);
    for k in data.cim_k.iter_mut() {
        *k = (Matrix3::zeros(), Matrix3::zeros());
    }
    for link in &model.links {
        let b = &data.bodies[link.body];
        let c = b.pos_rel + b.rot * link.com_in_body;
        let vc = b.v.point_velocity(&c);
        let ic = b.rot * link.inertia_com_body * b.rot.transpose();
        let vx = skew(&vc);
        let k11 = skew(&b.v.ang) * ic - skew(&c) * vx * link.mass;
        let k21 = -vx * link.mass;
        let acc = &mut data.cim_k[link.body];
        acc.0 += k11;
        acc.1 += k21;
    }
    for k in (1..model.n_bodies()).rev() {
        let (k11, k21) = data.cim_k[k];
        let p = &mut data.cim_k[model.bodies[k].parent];
        p.0 += k11;
        p.1 += k21;
    }
    // Columns on different branches couple through nothing: they stay zero.
    data.c.fill(0.0);
    let mut cols_d = [(0usize, Motion::ZERO, Motion::ZERO); 6];
    let mut cols_a = [(0usize, Motion::ZERO, Motion::ZERO); 6];
    for d in 0..model.n_bodies() {
        let nd = columns(data, d, &mut cols_d);
        let m = data.composite[d];
        let (k11, k21) = data.cim_k[d];
        for &(j, s_j, sdot_j) in &cols_d[..nd] {
            let a_j = m.mul_motion(&s_j);
            let b_j = Force::new(
                k11.tr_mul(&s_j.ang) + k21.tr_mul(&s_j.lin),
                Vector3::zeros(),
            );
            let w_j = m.mul_motion(&sdot_j) + Force::new(k11 * s_j.ang, k21 * s_j.ang);
            let mut a = d;
            loop {
                let na = columns(data, a, &mut cols_a);
                for &(k, s_k, sdot_k) in &cols_a[..na] {
                    data.c[(j, k)] = sdot_k.dot(&a_j) + s_k.dot(&b_j);
                    if a != d {
                        data.c[(k, j)] = s_k.dot(&w_j);
                    }
                }
                if a == 0 {
                    break;
                }
                a = model.bodies[a].parent;
            }
        }
    }
    &data.c
}
