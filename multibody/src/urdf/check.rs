//! Checks of one URDF element on its own: a joint's type, origin, axis and limits; a
//! link's mass and inertia.

use nalgebra::{Matrix3, SymmetricEigen};

use super::{
    finite3, joint_err, link_err, within, Scan, MAX_ANGLE_RAD, MAX_INERTIA, MAX_MASS_KG,
    MAX_OFFSET_M,
};
use crate::error::{ModelError, ModelErrorKind as K};

/// Checks what kind of joint it is: a supported type, no mimic.
pub(super) fn check_joint_kind(scan: &Scan, j: &urdf_rs::Joint) -> Result<(), ModelError> {
    let name = &j.name;
    let info = scan.joints.get(name);
    if info.is_some_and(|i| i.has_mimic) {
        return Err(joint_err(
            scan,
            K::MimicJoint,
            name,
            "mimic joints are not supported; model the joint as independent and couple it in \
             the controller",
        ));
    }
    match j.joint_type {
        urdf_rs::JointType::Revolute
        | urdf_rs::JointType::Continuous
        | urdf_rs::JointType::Prismatic
        | urdf_rs::JointType::Fixed => {}
        ref t => {
            let t = match t {
                urdf_rs::JointType::Floating => "floating",
                urdf_rs::JointType::Planar => "planar",
                _ => "spherical",
            };
            return Err(joint_err(
                scan,
                K::UnsupportedJoint,
                name,
                format!(
                    "type \"{t}\" is not supported; expected revolute, continuous, prismatic \
                     or fixed (only the base floats, with 6 DOF)"
                ),
            ));
        }
    }
    Ok(())
}

/// Checks a joint's numbers: finite origin and axis, origin and limits within range.
pub(super) fn check_joint_values(scan: &Scan, j: &urdf_rs::Joint) -> Result<(), ModelError> {
    let name = &j.name;
    if !finite3(&j.origin.xyz) || !finite3(&j.origin.rpy) || !finite3(&j.axis.xyz) {
        return Err(joint_err(
            scan,
            K::NotFinite,
            name,
            "<origin> or <axis> contains a NaN or infinite value; expected finite numbers",
        ));
    }
    if !within(&j.origin.xyz.0, MAX_OFFSET_M) || !within(&j.origin.rpy.0, MAX_ANGLE_RAD) {
        return Err(joint_err(
            scan,
            K::NotFinite,
            name,
            format!(
                "<origin> is out of range (xyz {:?}, rpy {:?}); expected offsets within \
                 {MAX_OFFSET_M:e} m and angles within {MAX_ANGLE_RAD:e} rad",
                j.origin.xyz.0, j.origin.rpy.0
            ),
        ));
    }
    let lim = &j.limit;
    if ![lim.lower, lim.upper, lim.effort, lim.velocity]
        .iter()
        .all(|v| v.is_finite() && v.abs() <= MAX_INERTIA)
    {
        return Err(joint_err(
            scan,
            K::NotFinite,
            name,
            format!(
                "<limit> is not finite or out of range (lower {}, upper {}, effort {}, \
                 velocity {}); expected finite numbers up to {MAX_INERTIA:e}",
                lim.lower, lim.upper, lim.effort, lim.velocity
            ),
        ));
    }
    Ok(())
}

/// Checks mass and inertia of a link that has an `<inertial>` element.
pub(super) fn check_inertial(scan: &Scan, l: &urdf_rs::Link) -> Result<(), ModelError> {
    let n = &l.name;
    let i = &l.inertial;
    let ia = &i.inertia;
    let values = [i.mass.value, ia.ixx, ia.ixy, ia.ixz, ia.iyy, ia.iyz, ia.izz];
    if !values.iter().all(|v| v.is_finite()) || !finite3(&i.origin.xyz) || !finite3(&i.origin.rpy) {
        return Err(link_err(
            scan,
            K::NotFinite,
            n,
            "<inertial> contains a NaN or infinite value; expected finite numbers",
        ));
    }
    if i.mass.value > MAX_MASS_KG
        || !within(&values[1..], MAX_INERTIA)
        || !within(&i.origin.xyz.0, MAX_OFFSET_M)
        || !within(&i.origin.rpy.0, MAX_ANGLE_RAD)
    {
        return Err(link_err(
            scan,
            K::NotFinite,
            n,
            format!(
                "<inertial> is out of range; expected a mass up to {MAX_MASS_KG:e} kg, inertias \
                 up to {MAX_INERTIA:e} kg m^2, an origin within {MAX_OFFSET_M:e} m and angles \
                 within {MAX_ANGLE_RAD:e} rad"
            ),
        ));
    }
    if i.mass.value <= 0.0 {
        return Err(link_err(
            scan,
            K::NonPositiveMass,
            n,
            format!(
                "mass is {}; expected a mass > 0 kg (remove <inertial> for a massless frame)",
                i.mass.value
            ),
        ));
    }
    let m = Matrix3::new(
        ia.ixx, ia.ixy, ia.ixz, ia.ixy, ia.iyy, ia.iyz, ia.ixz, ia.iyz, ia.izz,
    );
    let eig = SymmetricEigen::new(m).eigenvalues;
    let (l0, l1, l2) = (eig[0], eig[1], eig[2]);
    let max = l0.max(l1).max(l2);
    if l0.min(l1).min(l2) <= 0.0 {
        return Err(link_err(
            scan,
            K::InertiaNotPositiveDefinite,
            n,
            format!(
                "inertia is not positive definite (principal moments {l0:.6e}, {l1:.6e}, {l2:.6e}); \
                 expected all principal moments > 0"
            ),
        ));
    }
    let tol = 1e-9 * max;
    if l0 + l1 < l2 - tol || l1 + l2 < l0 - tol || l0 + l2 < l1 - tol {
        return Err(link_err(
            scan,
            K::TriangleInequality,
            n,
            format!(
                "principal moments {l0:.6e}, {l1:.6e}, {l2:.6e} violate the triangle inequality \
                 (each must be <= the sum of the other two): no physical body has this inertia"
            ),
        ));
    }
    Ok(())
}
