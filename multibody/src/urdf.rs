//! URDF -> [`Model`]: parsing (urdf-rs), validation with errors that name the element and
//! its line, depth-first numbering, and merging of fixed links into bodies.

use std::collections::HashMap;
use std::path::Path;

use nalgebra::{Matrix3, Rotation3, SymmetricEigen, Vector3};
use quick_xml::events::Event;

use crate::error::{ModelError, ModelErrorKind as K, Subject};
use crate::model::{AxisKind, Body, Joint, JointId, JointLimits, JointType, Link, LinkId, Model};

/// Where each `<link>` / `<joint>` element starts, and which children it has.
#[derive(Default)]
pub(crate) struct ElementInfo {
    pub(crate) line: usize,
    pub(crate) has_inertial: bool,
    pub(crate) has_limit: bool,
    pub(crate) has_mimic: bool,
}

#[derive(Default)]
pub(crate) struct Scan {
    pub(crate) links: HashMap<String, ElementInfo>,
    pub(crate) joints: HashMap<String, ElementInfo>,
    /// Every element under `<robot>`, in document order: line and byte range.
    pub(crate) elements: Vec<(usize, std::ops::Range<usize>)>,
    /// The line of `<robot>`.
    pub(crate) robot_line: usize,
}

fn line_of(text: &str, byte: usize) -> usize {
    text.as_bytes()[..byte.min(text.len())]
        .iter()
        .filter(|&&b| b == b'\n')
        .count()
        + 1
}

/// A first pass with quick-xml: well-formedness (with the line of the first error) and
/// the line of every link and joint, which urdf-rs does not report.
fn scan(text: &str) -> Result<Scan, ModelError> {
    let mut reader = quick_xml::Reader::from_str(text);
    let mut out = Scan::default();
    // (is_link, name) of the open top-level link/joint element
    let mut current: Option<(bool, String)> = None;
    let mut depth = 0usize;
    let mut element_start: Option<(usize, usize)> = None;
    loop {
        let pos = reader.buffer_position() as usize;
        let ev = reader.read_event().map_err(|e| {
            let at = reader.error_position() as usize;
            ModelError::new(K::Xml, Subject::Robot, format!("malformed XML: {e}"))
                .at_line(Some(line_of(text, at)))
        })?;
        let (start, empty) = match &ev {
            Event::Start(s) => (Some(s.clone()), false),
            Event::Empty(s) => (Some(s.clone()), true),
            Event::End(_) => {
                depth = depth.saturating_sub(1);
                if depth == 1 {
                    current = None;
                    if let Some((line, start)) = element_start.take() {
                        out.elements
                            .push((line, start..reader.buffer_position() as usize));
                    }
                }
                continue;
            }
            Event::Eof => break,
            _ => continue,
        };
        let s = start.expect("start event");
        let tag = String::from_utf8_lossy(s.local_name().as_ref()).to_string();
        if depth == 0 && tag == "robot" {
            out.robot_line = line_of(text, pos);
        }
        if depth == 1 {
            let line = line_of(text, pos);
            if empty {
                out.elements
                    .push((line, pos..reader.buffer_position() as usize));
            } else {
                element_start = Some((line, pos));
            }
        }
        if depth == 1 && (tag == "link" || tag == "joint") {
            let name = s
                .try_get_attribute("name")
                .ok()
                .flatten()
                .map(|a| String::from_utf8_lossy(&a.value).to_string())
                .unwrap_or_default();
            let info = ElementInfo {
                line: line_of(text, pos),
                ..Default::default()
            };
            let is_link = tag == "link";
            let map = if is_link {
                &mut out.links
            } else {
                &mut out.joints
            };
            if map.contains_key(&name) {
                let subject = if is_link {
                    Subject::Link(name.clone())
                } else {
                    Subject::Joint(name.clone())
                };
                let first = map[&name].line;
                return Err(ModelError::new(
                    K::DuplicateName,
                    subject,
                    format!("the name is used twice (first on line {first}); names must be unique"),
                )
                .at_line(Some(info.line)));
            }
            map.insert(name.clone(), info);
            if !empty {
                current = Some((is_link, name));
            }
        } else if depth == 2 {
            if let Some((is_link, name)) = &current {
                let map = if *is_link {
                    &mut out.links
                } else {
                    &mut out.joints
                };
                let info = map.get_mut(name).expect("scanned element");
                match tag.as_str() {
                    "inertial" => info.has_inertial = true,
                    "limit" => info.has_limit = true,
                    "mimic" => info.has_mimic = true,
                    _ => {}
                }
            }
        }
        if !empty {
            depth += 1;
        }
    }
    Ok(out)
}

fn rpy_to_matrix(rpy: &[f64; 3]) -> Matrix3<f64> {
    Rotation3::from_euler_angles(rpy[0], rpy[1], rpy[2]).into_inner()
}

fn finite3(v: &[f64; 3]) -> bool {
    v.iter().all(|x| x.is_finite())
}

/// Largest link offset and angle a URDF may give [m, rad]: beyond them f64 cannot resolve
/// a manipulator's geometry (a 1e15 m offset leaves no digits for millimetres).
const MAX_OFFSET_M: f64 = 1e4;
const MAX_ANGLE_RAD: f64 = 1e4;
/// Largest mass [kg] and inertia component [kg m^2] (a 1e12 kg "ground" is a common
/// modelling device; f64 still resolves a 1 kg link against it).
const MAX_MASS_KG: f64 = 1e15;
const MAX_INERTIA: f64 = 1e18;

fn within(v: &[f64], bound: f64) -> bool {
    v.iter().all(|x| x.abs() <= bound)
}

impl Model {
    /// Reads and validates a URDF file.
    pub fn from_urdf_file(path: impl AsRef<Path>) -> Result<Model, ModelError> {
        let path = path.as_ref();
        let text = read_file(path)?;
        Self::from_urdf_str(&text).map_err(|e| e.in_file(&path.display().to_string()))
    }

    /// Parses and validates URDF text.
    pub fn from_urdf_str(text: &str) -> Result<Model, ModelError> {
        let (robot, scan) = parse(text)?;
        build(&robot, &scan)
    }
}

/// Reads a URDF file's text (errors name the file).
pub(crate) fn read_file(path: &Path) -> Result<String, ModelError> {
    std::fs::read_to_string(path).map_err(|e| {
        ModelError::new(
            K::FileMissing,
            Subject::Robot,
            format!("cannot read the URDF file: {e}"),
        )
        .in_file(&path.display().to_string())
    })
}

/// Parses URDF text into urdf-rs's robot and the element lines.
pub(crate) fn parse(text: &str) -> Result<(urdf_rs::Robot, Scan), ModelError> {
    let scan = scan(text)?;
    let robot = urdf_rs::read_from_string(text).map_err(|e| {
        ModelError::new(K::Xml, Subject::Robot, format!("not a valid URDF: {e}"))
            .at_line(Some(failing_line(text, &scan)))
    })?;
    Ok((robot, scan))
}

/// The line of the element urdf-rs refused (it reports none): each element under
/// `<robot>` is parsed alone, and the first that fails is the one; else `<robot>` itself.
fn failing_line(text: &str, scan: &Scan) -> usize {
    scan.elements
        .iter()
        .find(|(_, range)| {
            let probe = format!("<robot name=\"probe\">{}</robot>", &text[range.clone()]);
            urdf_rs::read_from_string(&probe).is_err()
        })
        .map(|(line, _)| *line)
        .unwrap_or(scan.robot_line.max(1))
}

fn link_err(scan: &Scan, kind: K, name: &str, msg: impl Into<String>) -> ModelError {
    ModelError::new(kind, Subject::Link(name.to_string()), msg)
        .at_line(scan.links.get(name).map(|i| i.line))
}

fn joint_err(scan: &Scan, kind: K, name: &str, msg: impl Into<String>) -> ModelError {
    ModelError::new(kind, Subject::Joint(name.to_string()), msg)
        .at_line(scan.joints.get(name).map(|i| i.line))
}

/// Checks mass and inertia of a link that has an `<inertial>` element.
fn check_inertial(scan: &Scan, l: &urdf_rs::Link) -> Result<(), ModelError> {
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

    // Joints: type, references, finiteness, axis.
    let mut parent_joint_of: Vec<Option<usize>> = vec![None; robot.links.len()];
    let mut children_of: Vec<Vec<usize>> = vec![Vec::new(); robot.links.len()];
    for (ji, j) in robot.joints.iter().enumerate() {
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
        let p = link_index
            .get(j.parent.link.as_str())
            .copied()
            .ok_or_else(|| {
                joint_err(
                    scan,
                    K::UnknownLink,
                    name,
                    format!("parent link \"{}\" is not defined", j.parent.link),
                )
            })?;
        let c = link_index
            .get(j.child.link.as_str())
            .copied()
            .ok_or_else(|| {
                joint_err(
                    scan,
                    K::UnknownLink,
                    name,
                    format!("child link \"{}\" is not defined", j.child.link),
                )
            })?;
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
        if p == c {
            return Err(joint_err(
                scan,
                K::Cycle,
                name,
                format!("connects link \"{}\" to itself", j.parent.link),
            ));
        }
        if let Some(prev) = parent_joint_of[c] {
            return Err(link_err(
                scan,
                K::TwoParents,
                &j.child.link,
                format!(
                    "has two parent joints, \"{}\" and \"{}\"; a kinematic tree gives each link one parent",
                    robot.joints[prev].name, name
                ),
            ));
        }
        parent_joint_of[c] = Some(ji);
        children_of[p].push(ji);
    }

    // One root, no cycles, everything reachable.
    let roots: Vec<usize> = (0..robot.links.len())
        .filter(|&i| parent_joint_of[i].is_none())
        .collect();
    if roots.is_empty() {
        return Err(ModelError::new(
            K::Cycle,
            Subject::Robot,
            "every link has a parent joint, so the joints form a cycle; expected one root (base) link",
        ));
    }
    if roots.len() > 1 {
        let connected: Vec<usize> = roots
            .iter()
            .copied()
            .filter(|&r| !children_of[r].is_empty())
            .collect();
        let isolated: Vec<usize> = roots
            .iter()
            .copied()
            .filter(|&r| children_of[r].is_empty())
            .collect();
        if connected.len() <= 1 {
            let l = &robot.links[isolated[if connected.is_empty() { 1 } else { 0 }]].name;
            return Err(link_err(
                scan,
                K::Unreachable,
                l,
                "is not connected to the tree by any joint; every link except the base must be \
                 the child of a joint",
            ));
        }
        let names: Vec<String> = roots
            .iter()
            .map(|&r| format!("\"{}\"", robot.links[r].name))
            .collect();
        return Err(link_err(
            scan,
            K::SeveralRoots,
            &robot.links[roots[1]].name,
            format!(
                "the robot has several root links ({}); expected one base link from which every \
                 other link hangs",
                names.join(", ")
            ),
        ));
    }
    let root = roots[0];

    // Depth-first order, children in document order.
    let mut order: Vec<usize> = Vec::with_capacity(robot.links.len());
    let mut stack = vec![root];
    let mut seen = vec![false; robot.links.len()];
    while let Some(l) = stack.pop() {
        seen[l] = true;
        order.push(l);
        for &ji in children_of[l].iter().rev() {
            let c = link_index[robot.joints[ji].child.link.as_str()];
            stack.push(c);
        }
    }
    if let Some(u) = (0..robot.links.len()).find(|&i| !seen[i]) {
        return Err(link_err(
            scan,
            K::Cycle,
            &robot.links[u].name,
            "lies on a cycle of joints that does not reach the base; a kinematic tree has no cycles",
        ));
    }

    // Inertials.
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

    // Build links in DFS order.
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
            let jid = JointId(joints.len());
            joints.push(Joint {
                name: uj.name.clone(),
                joint_type,
                axis,
                parent_link: parent,
                child_link: LinkId(n),
                limits,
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

/// The file a robot (or a scenario) names as `name`, resolved in `dir`, the folder of the
/// file that names it: a relative path (`file://` and ROS `package://NAME/` prefixes are
/// taken off) that stays inside `dir`'s tree, also through symbolic links. An absolute
/// path, `..` above `dir` or a link out of it is refused, so a file can make the recorder
/// embed, or the plant read, only what lies beside it.
pub fn asset_path(dir: &Path, name: &str) -> Result<std::path::PathBuf, String> {
    use std::path::Component;
    let rel = name.trim_start_matches("file://");
    let rel = match rel.strip_prefix("package://") {
        Some(p) => p.split_once('/').map(|(_, r)| r).unwrap_or(p),
        None => rel,
    };
    let p = Path::new(rel);
    if p.file_name().is_none()
        || !p
            .components()
            .all(|c| matches!(c, Component::Normal(_) | Component::CurDir))
    {
        return Err(format!(
            "{name:?} is not a path inside {}: expected a relative path without '..' (files \
             are read only from the folder of the file that names them, and below)",
            dir.display()
        ));
    }
    let dir = if dir.as_os_str().is_empty() {
        Path::new(".")
    } else {
        dir
    };
    let full = dir.join(p);
    if let (Ok(real), Ok(root)) = (full.canonicalize(), dir.canonicalize()) {
        if !real.starts_with(&root) {
            return Err(format!(
                "{name:?} leads out of {} (a symbolic link to {}): files are read only from \
                 the folder of the file that names them, and below",
                dir.display(),
                real.display()
            ));
        }
    }
    Ok(full)
}

#[cfg(test)]
mod tests {
    use super::asset_path;

    #[test]
    fn asset_paths_stay_in_the_folder_that_names_them() {
        let base = std::env::temp_dir().join(format!("spacehil-assets-{}", std::process::id()));
        let dir = base.join("robot");
        std::fs::create_dir_all(dir.join("meshes")).unwrap();
        std::fs::write(dir.join("meshes/a.stl"), b"solid").unwrap();
        std::fs::write(base.join("secret.stl"), b"solid").unwrap();
        std::os::unix::fs::symlink(base.join("secret.stl"), dir.join("meshes/link.stl")).unwrap();
        assert_eq!(
            asset_path(&dir, "meshes/a.stl").unwrap(),
            dir.join("meshes/a.stl")
        );
        assert_eq!(
            asset_path(&dir, "file://meshes/a.stl").unwrap(),
            dir.join("meshes/a.stl")
        );
        assert_eq!(
            asset_path(&dir, "package://robot/meshes/a.stl").unwrap(),
            dir.join("meshes/a.stl")
        );
        for bad in [
            "/etc/passwd",
            "file:///etc/passwd",
            "../secret.stl",
            "meshes/../../secret.stl",
            "meshes/link.stl",
        ] {
            assert!(asset_path(&dir, bad).is_err(), "{bad} accepted");
        }
        let _ = std::fs::remove_dir_all(&base);
    }
}
