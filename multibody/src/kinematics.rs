//! Forward kinematics (body and link frames, CoMs), body inertias and twists.

use nalgebra::{Matrix3, Vector3};

use crate::data::Data;
use crate::model::{AxisKind, Body, LinkId, Model};
use crate::spatial::{Inertia, Motion};
use crate::state::{Configuration, GenVelocity};

/// `r_o * Rot(axis, q)` given `(sin q, cos q)`.
#[inline(always)]
fn rotate_about_axis(r_o: &Matrix3<f64>, body: &Body, s: f64, c: f64) -> Matrix3<f64> {
    let (c0, c1, c2) = (r_o.column(0), r_o.column(1), r_o.column(2));
    match body.axis_kind {
        AxisKind::Z => Matrix3::from_columns(&[c0 * c + c1 * s, c1 * c - c0 * s, c2.into()]),
        AxisKind::Y => Matrix3::from_columns(&[c0 * c - c2 * s, c1.into(), c0 * s + c2 * c]),
        AxisKind::X => Matrix3::from_columns(&[c0.into(), c1 * c + c2 * s, c2 * c - c1 * s]),
        AxisKind::General => {
            let a = body.axis;
            let k = crate::spatial::skew(&a);
            let rot = Matrix3::identity() + k * s + k * k * (1.0 - c);
            r_o * rot
        }
    }
}

/// Body frames and joint motion subspaces for configuration `q`.
pub fn forward_kinematics(model: &Model, data: &mut Data, q: &Configuration) {
    debug_assert_eq!(q.joint_positions.len(), model.n_joints());
    data.r0 = q.base_com_inertial;
    data.rot0 = q.rot_base_to_inertial;
    let b0 = &mut data.bodies[0];
    b0.rot = q.rot_base_to_inertial;
    b0.pos_rel = Vector3::zeros();
    for k in 1..model.n_bodies() {
        let body = &model.bodies[k];
        let (p_rot, p_pos) = {
            let p = &data.bodies[body.parent];
            (p.rot, p.pos_rel)
        };
        let r_o = p_rot * body.origin_rot;
        let mut pos = p_pos + p_rot * body.origin_pos;
        let axis_w = r_o * body.axis;
        let qk = q.joint_positions[k - 1];
        let b = &mut data.bodies[k];
        if body.prismatic {
            pos += axis_w * qk;
            b.rot = r_o;
            b.s = Motion::new(Vector3::zeros(), axis_w);
        } else {
            let (s, c) = qk.sin_cos();
            b.rot = rotate_about_axis(&r_o, body, s, c);
            b.s = Motion::new(axis_w, pos.cross(&axis_w));
        }
        b.pos_rel = pos;
    }
}

/// Body inertias at `o` (needs [`forward_kinematics`]).
pub(crate) fn update_inertias(model: &Model, data: &mut Data) {
    for (body, b) in model.bodies.iter().zip(data.bodies.iter_mut()) {
        let c_rel = b.pos_rel + b.rot * body.com;
        let ri = b.rot * body.inertia_com;
        let i_world = ri * b.rot.transpose();
        b.inertia = Inertia::from_com(body.mass, &c_rel, &i_world);
    }
}

/// Base twist at `o = r0` from `u0 = [omega_B; r0_dot_I]`.
#[inline]
pub(crate) fn base_twist(data: &Data, u: &GenVelocity) -> Motion {
    Motion::new(data.rot0 * u.base_angular(), u.base_linear())
}

/// Body twists (needs [`forward_kinematics`]).
pub fn velocities(model: &Model, data: &mut Data, u: &GenVelocity) {
    debug_assert_eq!(u.len(), model.n_dof());
    data.bodies[0].v = base_twist(data, u);
    let um = u.joints();
    for k in 1..model.n_bodies() {
        let vp = data.bodies[model.bodies[k].parent].v;
        let b = &mut data.bodies[k];
        b.v = vp + b.s.scale(um[k - 1]);
    }
}

/// Pose of a link's URDF frame in I: (rotation link -> I, origin position) [m].
pub fn link_pose(model: &Model, data: &Data, link: LinkId) -> (Matrix3<f64>, Vector3<f64>) {
    let l = &model.links[link.0];
    let b = &data.bodies[l.body];
    (
        b.rot * l.rot_in_body,
        data.r0 + b.pos_rel + b.rot * l.pos_in_body,
    )
}

/// Position of a point given in a link's URDF frame, relative to `r0`, in I.
pub(crate) fn point_rel(
    model: &Model,
    data: &Data,
    link: LinkId,
    p_link: &Vector3<f64>,
) -> Vector3<f64> {
    let l = &model.links[link.0];
    let b = &data.bodies[l.body];
    b.pos_rel + b.rot * (l.pos_in_body + l.rot_in_body * p_link)
}

/// CoM of a link in I [m].
pub fn link_com(model: &Model, data: &Data, link: LinkId) -> Vector3<f64> {
    let l = &model.links[link.0];
    let b = &data.bodies[l.body];
    data.r0 + b.pos_rel + b.rot * l.com_in_body
}

/// Twist `[omega_I; v_I]` of the point `p_link` (in the link's URDF frame) of a link
/// (needs [`velocities`]).
pub fn point_twist(model: &Model, data: &Data, link: LinkId, p_link: &Vector3<f64>) -> Motion {
    let v = data.bodies[model.links[link.0].body].v;
    let p = point_rel(model, data, link, p_link);
    Motion::new(v.ang, v.point_velocity(&p))
}

/// Twist `[omega_I; v_I]` of a link's URDF frame origin (needs [`velocities`]).
pub fn link_twist(model: &Model, data: &Data, link: LinkId) -> Motion {
    point_twist(model, data, link, &Vector3::zeros())
}

/// Twist `[omega_I; v_I]` of a link's CoM (needs [`velocities`]).
pub fn link_com_twist(model: &Model, data: &Data, link: LinkId) -> Motion {
    let l = &model.links[link.0];
    point_twist(model, data, link, &l.com_in_link)
}

/// Inertia of a link about its own CoM, in inertial axes [kg m^2] (needs [`forward_kinematics`]).
pub fn link_inertia_inertial(model: &Model, data: &Data, link: LinkId) -> Matrix3<f64> {
    let l = &model.links[link.0];
    let b = &data.bodies[l.body];
    b.rot * l.inertia_com_body * b.rot.transpose()
}

/// Body spatial accelerations at `o` for `udot` (needs [`forward_kinematics`] and
/// [`velocities`]); with `udot = 0` they are the velocity-product terms `J_dot u`.
pub fn accelerations(model: &Model, data: &mut Data, udot: &crate::state::GenAcceleration) {
    let v0 = data.bodies[0].v;
    data.bodies[0].a = Motion::new(
        data.rot0 * udot.base_angular(),
        udot.base_linear() - v0.ang.cross(&v0.lin),
    );
    let umd = udot.joints();
    for k in 1..model.n_bodies() {
        let p = &data.bodies[model.bodies[k].parent];
        let (vp, ap) = (p.v, p.a);
        let b = &mut data.bodies[k];
        // s qdot = v - v_parent.
        let sq = Motion::new(b.v.ang - vp.ang, b.v.lin - vp.lin);
        b.a = ap + b.s.scale(umd[k - 1]) + vp.cross_motion(&sq);
    }
}

/// Classical acceleration `[alpha_I; a_I]` of the point `p_link` (in the link's URDF
/// frame) of a link (needs [`accelerations`]): `a_p = a_o + alpha x p + omega x v_p`.
pub fn point_acceleration(
    model: &Model,
    data: &Data,
    link: LinkId,
    p_link: &Vector3<f64>,
) -> Motion {
    let b = &data.bodies[model.links[link.0].body];
    let p = point_rel(model, data, link, p_link);
    let vp = b.v.point_velocity(&p);
    Motion::new(b.a.ang, b.a.lin + b.a.ang.cross(&p) + b.v.ang.cross(&vp))
}
