//! Contact in the implicit step: the stiffness and damping of the touching points mapped
//! onto the coordinates `x = [u; omega_T; v_T]` (the servicer's velocities, then the
//! target's angular velocity in T and CoM velocity in O).
//!
//! Each point's force on b is linearised as `-K_p d - D_p d_dot` in the relative
//! displacement `d` of b against a at the point, with `K_p = k_n n n^T + k_t (I - n n^T)`
//! (and `D_p` alike, see [`crate::contact::Linearised`]). With `J_p` the Jacobian of b's
//! velocity relative to a's at the point, the generalized stiffness and damping are
//! `J_p^T K_p J_p` and `J_p^T D_p J_p`: symmetric and positive semi-definite, so the
//! iteration matrix stays positive definite.

use nalgebra::{DMatrix, Matrix3, Vector3};
use spacehil_multibody as mb;

use crate::contact::ContactPoint;

/// The Jacobians' buffers, sized once.
#[derive(Clone, Debug)]
pub(crate) struct Buffers {
    /// A link point's `[omega; v]` Jacobian (6 x (6+n)).
    link: DMatrix<f64>,
    /// `J_p` (3 x N).
    relative: DMatrix<f64>,
    /// `S J_p` (3 x N).
    weighted: DMatrix<f64>,
}

impl Buffers {
    pub(crate) fn new(n_servicer: usize) -> Self {
        let n = n_servicer + 6;
        Self {
            link: DMatrix::zeros(6, n_servicer),
            relative: DMatrix::zeros(3, n),
            weighted: DMatrix::zeros(3, n),
        }
    }
}

/// The target's pose in O: what its points' Jacobians need.
#[derive(Clone, Copy, Debug)]
pub(crate) struct TargetPose {
    pub rot: Matrix3<f64>,
    pub position: Vector3<f64>,
}

/// Adds `kq K + kd D` of the points to `w` (N x N; needs forward kinematics in `data` at
/// the points' state).
pub(crate) fn add_contact_stiffness(
    w: &mut DMatrix<f64>,
    points: &[ContactPoint],
    model: &mb::Model,
    data: &mb::Data,
    target: &TargetPose,
    (kq, kd): (f64, f64),
    buf: &mut Buffers,
) {
    let n_servicer = buf.link.ncols();
    for c in points {
        buf.relative.fill(0.0);
        for (body, sign) in [(c.body_a, -1.0), (c.body_b, 1.0)] {
            match body {
                Some(link) => {
                    let (rot, origin) = mb::link_pose(model, data, link);
                    let p_link = rot.tr_mul(&(c.point_o - origin));
                    mb::point_jacobian(model, data, link, &p_link, &mut buf.link);
                    for col in 0..n_servicer {
                        for r in 0..3 {
                            buf.relative[(r, col)] += sign * buf.link[(3 + r, col)];
                        }
                    }
                }
                None => {
                    // v_p = v_T + R_T (omega_T x r_T) = v_T - [r]x R_T omega_T, r = p - x_T.
                    let by_omega = -mb::skew(&(c.point_o - target.position)) * target.rot;
                    for r in 0..3 {
                        for k in 0..3 {
                            buf.relative[(r, n_servicer + k)] += sign * by_omega[(r, k)];
                        }
                        buf.relative[(r, n_servicer + 3 + r)] += sign;
                    }
                }
            }
        }
        let l = &c.linearised;
        let nn = c.normal_o * c.normal_o.transpose();
        let tangent = Matrix3::identity() - nn;
        let s = nn * (kq * l.normal_stiffness + kd * l.normal_damping)
            + tangent * (kq * l.tangent_stiffness + kd * l.tangent_damping);
        buf.weighted.gemm(1.0, &s, &buf.relative, 0.0);
        w.gemm_tr(1.0, &buf.relative, &buf.weighted, 1.0);
    }
}
