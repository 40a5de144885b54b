//! URDF -> [`Model`] once the tree is known: links numbered depth-first, joint axes and
//! limits, link frames in their body's frame, fixed links merged into bodies.

use std::collections::HashMap;

use nalgebra::{Matrix3, Vector3};

use super::check::check_inertial;
use super::tree::Tree;
use super::{joint_err, link_err, rpy_to_matrix, Scan};
use crate::error::{ModelError, ModelErrorKind as K, Subject};
use crate::model::{AxisKind, Body, Joint, JointId, JointLimits, JointType, Link, LinkId, Model};

/// The model of a parsed URDF, checked.
pub(crate) fn build(robot: &urdf_rs::Robot, scan: &Scan) -> Result<Model, ModelError> {
    if robot.links.is_empty() {
        return Err(ModelError::new(
            K::NoLinks,
            Subject::Robot,
            "the robot has no <link>; expected a base link and its joints",
        ));
    }
    let link_index: HashMap<&str, usize> = robot
        .links
        .iter()
        .enumerate()
        .map(|(i, l)| (l.name.as_str(), i))
        .collect();

    let tree = Tree::new(robot, scan, &link_index)?;
    check_inertials(robot, scan, tree.root)?;
    let (mut links, joints, mut bodies) = assemble(robot, scan, &link_index, &tree)?;
    // Link mass properties in body frames; merge per body.
    for l in links.iter_mut() {
        l.com_in_body = l.pos_in_body + l.rot_in_body * l.com_in_link;
        l.inertia_com_body = l.rot_in_body * l.inertia_com_link * l.rot_in_body.transpose();
    }
    if let Some(b) = merge_mass_properties(&links, &mut bodies) {
        let l = links
            .iter()
            .find(|l| l.body == b)
            .expect("every body has a link");
        return Err(link_err(
            scan,
            K::MissingInertial,
            &l.name,
            format!(
                "is moved by joint \"{}\" but has no <inertial> and nothing with mass is fixed \
                 to it or beyond it; expected a mass > 0 on every moving body or its descendants",
                l.parent_joint.as_deref().unwrap_or("")
            ),
        ));
    }
    let total_mass = bodies.iter().map(|b| b.mass).sum();
    Ok(Model {
        name: robot.name.clone(),
        links,
        joints,
        bodies,
        total_mass,
    })
}

/// Every `<inertial>` checked, and the base's required.
fn check_inertials(robot: &urdf_rs::Robot, scan: &Scan, root: usize) -> Result<(), ModelError> {
    for l in &robot.links {
        let has_inertial = scan.links.get(&l.name).is_none_or(|i| i.has_inertial);
        if has_inertial {
            check_inertial(scan, l)?;
        }
    }
    let base_urdf = &robot.links[root];
    if !scan
        .links
        .get(&base_urdf.name)
        .is_none_or(|i| i.has_inertial)
    {
        return Err(link_err(
            scan,
            K::MissingInertial,
            &base_urdf.name,
            "the base link has no <inertial>; expected its mass, CoM and inertia (the base \
             frame B is its inertial frame)",
        ));
    }

    Ok(())
}

/// Links, joints and bodies in depth-first order (link mass properties still in link
/// frames).
#[allow(clippy::type_complexity)]
fn assemble(
    robot: &urdf_rs::Robot,
    scan: &Scan,
    link_index: &HashMap<&str, usize>,
    tree: &Tree,
) -> Result<(Vec<Link>, Vec<Joint>, Vec<Body>), ModelError> {
    let (order, parent_joint_of, root) = (&tree.order, &tree.parent_joint_of, tree.root);
    let base_urdf = &robot.links[root];
    let new_index: HashMap<usize, usize> = order.iter().enumerate().map(|(n, &o)| (o, n)).collect();
    let mut links: Vec<Link> = Vec::with_capacity(order.len());
    let mut joints: Vec<Joint> = Vec::new();
    let mut bodies: Vec<Body> = Vec::new();

    let base_rot_in = rpy_to_matrix(&base_urdf.inertial.origin.rpy);
    let base_com = Vector3::from(base_urdf.inertial.origin.xyz.0);
    for (n, &o) in order.iter().enumerate() {
        let ul = &robot.links[o];
        let has_inertial = scan.links.get(&ul.name).is_none_or(|i| i.has_inertial);
        let (mass, com_in_link, inertia_com_link) = if has_inertial {
            let ia = &ul.inertial.inertia;
            let i_in = Matrix3::new(
                ia.ixx, ia.ixy, ia.ixz, ia.ixy, ia.iyy, ia.iyz, ia.ixz, ia.iyz, ia.izz,
            );
            let r = rpy_to_matrix(&ul.inertial.origin.rpy);
            (
                ul.inertial.mass.value,
                Vector3::from(ul.inertial.origin.xyz.0),
                r * i_in * r.transpose(),
            )
        } else {
            (0.0, Vector3::zeros(), Matrix3::zeros())
        };
        if n == 0 {
            // Base body frame B = the base link's inertial frame.
            let rot_in_body = base_rot_in.transpose();
            let pos_in_body = -(rot_in_body * base_com);
            links.push(Link {
                name: ul.name.clone(),
                parent: None,
                parent_joint: None,
                joint_type: JointType::Fixed,
                joint: None,
                body: 0,
                mass,
                com_in_link,
                inertia_com_link,
                rot_in_body,
                pos_in_body,
                com_in_body: Vector3::zeros(),
                inertia_com_body: Matrix3::zeros(),
            });
            bodies.push(Body {
                parent: 0,
                prismatic: false,
                axis: Vector3::zeros(),
                axis_kind: AxisKind::General,
                origin_rot: Matrix3::identity(),
                origin_pos: Vector3::zeros(),
                mass: 0.0,
                com: Vector3::zeros(),
                inertia_com: Matrix3::zeros(),
                armature: 0.0,
            });
            continue;
        }
        let uj = &robot.joints[parent_joint_of[o].expect("non-root has a parent joint")];
        let parent = LinkId(new_index[&link_index[uj.parent.link.as_str()]]);
        let joint_type = match uj.joint_type {
            urdf_rs::JointType::Revolute => JointType::Revolute,
            urdf_rs::JointType::Continuous => JointType::Continuous,
            urdf_rs::JointType::Prismatic => JointType::Prismatic,
            _ => JointType::Fixed,
        };
        let origin_rot = rpy_to_matrix(&uj.origin.rpy);
        let origin_pos = Vector3::from(uj.origin.xyz.0);
        let pl = &links[parent.0];
        // Parent link frame in its body frame, then the joint origin.
        let rot_in_parent_body = pl.rot_in_body * origin_rot;
        let pos_in_parent_body = pl.pos_in_body + pl.rot_in_body * origin_pos;
        let (body, rot_in_body, pos_in_body, joint) = if joint_type.is_moving() {
            let (axis, axis_kind) = joint_axis(scan, uj)?;
            let limits = joint_limits(scan, uj, joint_type)?;
            let armature = joint_armature(scan, &uj.name)?;
            let jid = JointId(joints.len());
            joints.push(Joint {
                name: uj.name.clone(),
                joint_type,
                axis,
                parent_link: parent,
                child_link: LinkId(n),
                limits,
                armature,
            });
            bodies.push(Body {
                parent: pl.body,
                prismatic: joint_type == JointType::Prismatic,
                axis,
                axis_kind,
                origin_rot: rot_in_parent_body,
                origin_pos: pos_in_parent_body,
                mass: 0.0,
                com: Vector3::zeros(),
                inertia_com: Matrix3::zeros(),
                armature,
            });
            (
                bodies.len() - 1,
                Matrix3::identity(),
                Vector3::zeros(),
                Some(jid),
            )
        } else {
            (pl.body, rot_in_parent_body, pos_in_parent_body, None)
        };
        links.push(Link {
            name: ul.name.clone(),
            parent: Some(parent),
            parent_joint: Some(uj.name.clone()),
            joint_type,
            joint,
            body,
            mass,
            com_in_link,
            inertia_com_link,
            rot_in_body,
            pos_in_body,
            com_in_body: Vector3::zeros(),
            inertia_com_body: Matrix3::zeros(),
        });
    }

    Ok((links, joints, bodies))
}

/// A moving joint's unit axis and its kind (a coordinate axis or general).
fn joint_axis(scan: &Scan, uj: &urdf_rs::Joint) -> Result<(Vector3<f64>, AxisKind), ModelError> {
    let axis = Vector3::from(uj.axis.xyz.0);
    let norm = axis.norm();
    if norm < 1e-12 {
        return Err(joint_err(
            scan,
            K::ZeroAxis,
            &uj.name,
            "<axis xyz> is zero; expected a non-zero direction (it is normalised)",
        ));
    }
    let axis = axis / norm;
    let axis_kind = if axis == Vector3::x() {
        AxisKind::X
    } else if axis == Vector3::y() {
        AxisKind::Y
    } else if axis == Vector3::z() {
        AxisKind::Z
    } else {
        AxisKind::General
    };
    Ok((axis, axis_kind))
}

/// A moving joint's armature from `<dynamics armature="...">`: a finite number >= 0.
fn joint_armature(scan: &Scan, joint: &str) -> Result<f64, ModelError> {
    let Some(text) = scan.joints.get(joint).and_then(|i| i.armature.as_deref()) else {
        return Ok(0.0);
    };
    match text.trim().parse::<f64>() {
        Ok(a) if a.is_finite() && a >= 0.0 => Ok(a),
        _ => Err(joint_err(
            scan,
            K::NotFinite,
            joint,
            format!(
                "<dynamics armature=\"{text}\">: expected the reflected rotor inertia, a number >= 0 (kg m^2, kg for a prismatic joint)"
            ),
        )),
    }
}

/// A moving joint's limits: a zero effort or velocity means unlimited; a continuous joint
/// or one without `<limit>` has no position limits.
fn joint_limits(
    scan: &Scan,
    uj: &urdf_rs::Joint,
    joint_type: JointType,
) -> Result<JointLimits, ModelError> {
    let info = scan.joints.get(&uj.name);
    let has_limit = info.is_some_and(|i| i.has_limit);
    let lim = &uj.limit;
    if has_limit
        && (lim.lower.is_nan()
            || lim.upper.is_nan()
            || lim.effort.is_nan()
            || lim.velocity.is_nan())
    {
        return Err(joint_err(
            scan,
            K::NotFinite,
            &uj.name,
            "<limit> contains NaN; expected numbers",
        ));
    }
    let unlimited_if_zero = |v: f64| if v > 0.0 { v } else { f64::INFINITY };
    let limits = if has_limit && joint_type != JointType::Continuous {
        if lim.lower > lim.upper {
            return Err(joint_err(
                scan,
                K::InvalidLimits,
                &uj.name,
                format!(
                    "lower limit {} is above upper limit {}; expected lower <= upper",
                    lim.lower, lim.upper
                ),
            ));
        }
        JointLimits {
            lower: lim.lower,
            upper: lim.upper,
            effort: unlimited_if_zero(lim.effort),
            velocity: unlimited_if_zero(lim.velocity),
        }
    } else {
        JointLimits {
            lower: f64::NEG_INFINITY,
            upper: f64::INFINITY,
            effort: if has_limit {
                unlimited_if_zero(lim.effort)
            } else {
                f64::INFINITY
            },
            velocity: if has_limit {
                unlimited_if_zero(lim.velocity)
            } else {
                f64::INFINITY
            },
        }
    };
    Ok(limits)
}

/// Mass, CoM and inertia of every body from its links. Returns a body that carries no
/// mass, neither its own nor beyond it (a massless body with massive descendants, such as
/// the frame between two joints at one point, is fine).
pub(crate) fn merge_mass_properties(links: &[Link], bodies: &mut [Body]) -> Option<usize> {
    let mut subtree_mass = vec![0.0; bodies.len()];
    for l in links {
        subtree_mass[l.body] += l.mass;
    }
    for b in (1..bodies.len()).rev() {
        let p = bodies[b].parent;
        subtree_mass[p] += subtree_mass[b];
    }
    if let Some(b) = subtree_mass.iter().position(|&m| m <= 0.0) {
        return Some(b);
    }
    for (b, body) in bodies.iter_mut().enumerate() {
        let members: Vec<&Link> = links.iter().filter(|l| l.body == b).collect();
        let mass: f64 = members.iter().map(|l| l.mass).sum();
        if mass <= 0.0 {
            body.mass = 0.0;
            body.com = Vector3::zeros();
            body.inertia_com = Matrix3::zeros();
            continue;
        }
        let com = members
            .iter()
            .fold(Vector3::zeros(), |acc, l| acc + l.com_in_body * l.mass)
            / mass;
        let mut inertia = Matrix3::zeros();
        for l in &members {
            let d = l.com_in_body - com;
            inertia +=
                l.inertia_com_body + (Matrix3::identity() * d.dot(&d) - d * d.transpose()) * l.mass;
        }
        body.mass = mass;
        body.com = com;
        body.inertia_com = inertia;
    }
    None
}

impl Model {
    /// The same robot with joint `joint`'s armature set to `armature` (>= 0) [kg m^2, kg
    /// for a prismatic joint], over the URDF's.
    pub fn with_armature(&self, joint: JointId, armature: f64) -> Model {
        assert!(
            armature.is_finite() && armature >= 0.0,
            "armature must be >= 0"
        );
        let mut m = self.clone();
        m.joints[joint.0].armature = armature;
        let body = m.links[m.joints[joint.0].child_link.0].body;
        m.bodies[body].armature = armature;
        m
    }

    /// The same robot with every link mass scaled by `mass_scale` and every link's
    /// inertia about its CoM by `inertia_scale` (to study model mismatch).
    pub fn scaled(&self, mass_scale: f64, inertia_scale: f64) -> Model {
        assert!(
            mass_scale > 0.0 && inertia_scale > 0.0,
            "scales must be positive"
        );
        let mut m = self.clone();
        for l in m.links.iter_mut() {
            l.mass *= mass_scale;
            l.inertia_com_link *= inertia_scale;
            l.inertia_com_body *= inertia_scale;
        }
        let massless = merge_mass_properties(&m.links, &mut m.bodies);
        debug_assert!(massless.is_none());
        m.total_mass = m.bodies.iter().map(|b| b.mass).sum();
        m
    }
}
