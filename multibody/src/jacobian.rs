//! Geometric Jacobian of a point of a link: `[omega_I; v_I] = J u`.

use nalgebra::{DMatrix, Vector3};

use crate::data::Data;
use crate::kinematics::point_rel;
use crate::model::{LinkId, Model};
use crate::spatial::skew;

/// Writes into `out` (6 x (6+n), rows `[omega; v]`) the Jacobian of the point `p_link`
/// (given in the link's URDF frame) with respect to `u = [omega_B; r0_dot_I; um]`.
/// Needs [`crate::forward_kinematics`].
pub fn point_jacobian(
    model: &Model,
    data: &Data,
    link: LinkId,
    p_link: &Vector3<f64>,
    out: &mut DMatrix<f64>,
) {
    assert_eq!(
        out.shape(),
        (6, model.n_dof()),
        "Jacobian must be 6 x (6+n)"
    );
    out.fill(0.0);
    let p = point_rel(model, data, link, p_link);
    // Base: omega_I = R0 omega_B; v_p = r0_dot + omega_I x p = r0_dot - [p]x R0 omega_B.
    out.fixed_view_mut::<3, 3>(0, 0).copy_from(&data.rot0);
    out.fixed_view_mut::<3, 3>(3, 0)
        .copy_from(&(-(skew(&p) * data.rot0)));
    out.fixed_view_mut::<3, 3>(3, 3)
        .copy_from(&nalgebra::Matrix3::identity());
    let mut k = model.links[link.0].body;
    while k != 0 {
        let s = data.bodies[k].s;
        let col = 6 + k - 1;
        let lin = s.lin + s.ang.cross(&p);
        for r in 0..3 {
            out[(r, col)] = s.ang[r];
            out[(3 + r, col)] = lin[r];
        }
        k = model.bodies[k].parent;
    }
}

/// Jacobian of a link's URDF frame origin.
pub fn link_jacobian(model: &Model, data: &Data, link: LinkId, out: &mut DMatrix<f64>) {
    point_jacobian(model, data, link, &Vector3::zeros(), out);
}
