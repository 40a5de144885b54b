//! A flexible link's beam cut into segments: the URDF gains, per element, a set of
//! elastic joints joined by massless frames and a rigid segment with the beam's mass.

use nalgebra::{Matrix3, Rotation3, Vector3};

use super::{BeamSpec, ElasticDof, EndMass, FlexLink, CANTILEVER_LAMBDA};
use crate::error::{ModelError, ModelErrorKind as K, Subject};
use crate::model::LinkId;
use crate::urdf::ElementInfo;

/// What [`discretise`] added, resolved to names until the model is built.
pub(super) struct Plan {
    pub(super) link: FlexLink,
    pub(super) tip_segment: String,
    pub(super) joints: Vec<(String, ElasticDof, f64, f64)>,
}

fn flex_err(line: Option<usize>, link: &str, msg: impl Into<String>) -> ModelError {
    ModelError::new(K::FlexibleLink, Subject::Link(link.to_string()), msg).at_line(line)
}

fn pose(xyz: Vector3<f64>, rot: &Matrix3<f64>) -> urdf_rs::Pose {
    let (r, p, y) = Rotation3::from_matrix_unchecked(*rot).euler_angles();
    urdf_rs::Pose {
        xyz: urdf_rs::Vec3([xyz.x, xyz.y, xyz.z]),
        rpy: urdf_rs::Vec3([r, p, y]),
    }
}

/// Inertial of a uniform beam segment of length `len` from its frame origin along z.
fn segment_inertial(
    len: f64,
    mu: f64,
    rotary: &Vector3<f64>,
    rot: &Matrix3<f64>,
    origin: Vector3<f64>,
) -> urdf_rs::Inertial {
    let transverse = mu * len.powi(3) / 12.0;
    let i_beam = Matrix3::from_diagonal(&Vector3::new(
        transverse + rotary.x * len,
        transverse + rotary.y * len,
        rotary.z * len,
    ));
    let i = rot * i_beam * rot.transpose();
    urdf_rs::Inertial {
        origin: pose(
            origin + rot * Vector3::new(0.0, 0.0, len / 2.0),
            &Matrix3::identity(),
        ),
        mass: urdf_rs::Mass { value: mu * len },
        inertia: urdf_rs::Inertia {
            ixx: i[(0, 0)],
            ixy: i[(0, 1)],
            ixz: i[(0, 2)],
            iyy: i[(1, 1)],
            iyz: i[(1, 2)],
            izz: i[(2, 2)],
        },
    }
}

/// `inertial` with a rigid mass added at `at` (link frame), inertia in axes `rot`.
fn with_end_mass(
    inertial: urdf_rs::Inertial,
    end: &EndMass,
    at: Vector3<f64>,
    rot: &Matrix3<f64>,
) -> urdf_rs::Inertial {
    let (m1, m2) = (inertial.mass.value, end.mass_kg);
    let c1 = Vector3::from(inertial.origin.xyz.0);
    let m = m1 + m2;
    let c = (c1 * m1 + at * m2) / m;
    let ia = &inertial.inertia;
    let i1 = Matrix3::new(
        ia.ixx, ia.ixy, ia.ixz, ia.ixy, ia.iyy, ia.iyz, ia.ixz, ia.iyz, ia.izz,
    );
    let i2 = rot * Matrix3::from_diagonal(&Vector3::from(end.inertia_kg_m2)) * rot.transpose();
    let shift =
        |d: Vector3<f64>, mass: f64| (Matrix3::identity() * d.dot(&d) - d * d.transpose()) * mass;
    let i = i1 + shift(c1 - c, m1) + i2 + shift(at - c, m2);
    urdf_rs::Inertial {
        origin: pose(c, &Matrix3::identity()),
        mass: urdf_rs::Mass { value: m },
        inertia: urdf_rs::Inertia {
            ixx: i[(0, 0)],
            ixy: i[(0, 1)],
            ixz: i[(0, 2)],
            iyy: i[(1, 1)],
            iyz: i[(1, 2)],
            izz: i[(2, 2)],
        },
    }
}

fn new_link(name: String, inertial: Option<urdf_rs::Inertial>) -> urdf_rs::Link {
    urdf_rs::Link {
        name,
        inertial: inertial.unwrap_or_default(),
        visual: Vec::new(),
        collision: Vec::new(),
    }
}

fn new_joint(
    name: String,
    parent: &str,
    child: &str,
    origin: urdf_rs::Pose,
    axis: [f64; 3],
    prismatic: bool,
) -> urdf_rs::Joint {
    urdf_rs::Joint {
        name,
        joint_type: if prismatic {
            urdf_rs::JointType::Prismatic
        } else {
            urdf_rs::JointType::Continuous
        },
        origin,
        parent: urdf_rs::LinkName {
            link: parent.to_string(),
        },
        child: urdf_rs::LinkName {
            link: child.to_string(),
        },
        axis: urdf_rs::Axis {
            xyz: urdf_rs::Vec3(axis),
        },
        limit: urdf_rs::JointLimit::default(),
        calibration: None,
        dynamics: None,
        mimic: None,
        safety_controller: None,
    }
}

/// Where a flexible link's beam lies in the URDF.
struct Beam<'a> {
    name: &'a str,
    /// The line of its `<link>`.
    line: Option<usize>,
    /// Its index in `robot.links`, and the index of its one child joint.
    link: usize,
    child: usize,
    /// The child joint's origin in the link frame [m], the beam's length and axis.
    tip: Vector3<f64>,
    length: f64,
    axis: Vector3<f64>,
    /// Beam axes (z along the beam) in the link frame.
    rot_beam: Matrix3<f64>,
}

/// The beam of link `b.link`: an arm link with exactly one child joint, away from its
/// origin.
fn beam<'a>(
    robot: &urdf_rs::Robot,
    scan: &crate::urdf::Scan,
    b: &'a BeamSpec,
) -> Result<Beam<'a>, ModelError> {
    let name = b.link.as_str();
    let line = scan.links.get(name).map(|i| i.line);
    let li = robot
        .links
        .iter()
        .position(|l| l.name == name)
        .ok_or_else(|| {
            ModelError::new(
                K::FlexibleLink,
                Subject::Robot,
                format!("no link \"{name}\" to make flexible"),
            )
        })?;
    if !robot.joints.iter().any(|j| j.child.link == name) {
        return Err(flex_err(
            line,
            name,
            "is the base; only arm links can be flexible",
        ));
    }
    let children: Vec<usize> = (0..robot.joints.len())
        .filter(|&j| robot.joints[j].parent.link == name)
        .collect();
    if children.len() != 1 {
        return Err(flex_err(
            line,
            name,
            format!(
                "has {} child joints; a flexible link needs exactly one, at the beam's tip",
                children.len()
            ),
        ));
    }
    let child = children[0];
    let tip = Vector3::from(robot.joints[child].origin.xyz.0);
    let length = tip.norm();
    if length.is_nan() || length <= 0.0 {
        return Err(flex_err(
            line,
            name,
            "its child joint sits at its origin; expected a beam of length > 0",
        ));
    }
    let axis = tip / length;
    let mut x = Vector3::x() - axis * axis.x;
    if x.norm() < 0.1 {
        x = Vector3::y() - axis * axis.y;
    }
    let x = x.normalize();
    let rot_beam = Matrix3::from_columns(&[x, axis.cross(&x), axis]);
    Ok(Beam {
        name,
        line,
        link: li,
        child,
        tip,
        length,
        axis,
        rot_beam,
    })
}

/// The beam's mass per length [kg/m]: given, or the link's mass less its end masses.
fn mass_per_length(
    robot: &urdf_rs::Robot,
    scan: &crate::urdf::Scan,
    b: &BeamSpec,
    beam: &Beam,
) -> Result<f64, ModelError> {
    let (name, line, li, length) = (beam.name, beam.line, beam.link, beam.length);
    let has_inertial = scan.links.get(name).is_none_or(|i| i.has_inertial);
    let ends: f64 = [b.root_mass, b.tip_mass]
        .iter()
        .flatten()
        .map(|e| e.mass_kg)
        .sum();
    Ok(match b.mass_per_length_kg_m {
        Some(mu) => mu,
        None if has_inertial => {
            let m = robot.links[li].inertial.mass.value;
            if m - ends <= 0.0 {
                return Err(flex_err(
                    line,
                    name,
                    format!(
                        "has a mass of {m} kg, not more than its end masses ({ends} kg); \
                         expected a density for the beam, or lighter end masses"
                    ),
                ));
            }
            (m - ends) / length
        }
        None => {
            return Err(flex_err(
                line,
                name,
                "has no <inertial> and no density; expected a mass for the beam",
            ))
        }
    })
}

/// Replaces link `b.link` of `robot` by its segment chain.
pub(super) fn discretise(
    robot: &mut urdf_rs::Robot,
    scan: &mut crate::urdf::Scan,
    b: &BeamSpec,
) -> Result<Plan, ModelError> {
    let beam = beam(robot, scan, b)?;
    let mu = mass_per_length(robot, scan, b, &beam)?;
    let (name, li, child) = (beam.name, beam.link, beam.child);
    let (tip, length, rot_beam) = (beam.tip, beam.length, beam.rot_beam);
    let rotary = Vector3::new(
        mu * b.ei_x_n_m2 / b.ea_n,
        mu * b.ei_y_n_m2 / b.ea_n,
        mu * (b.ei_x_n_m2 + b.ei_y_n_m2) / b.ea_n,
    );
    let n = b.elements;
    let dl = length / n as f64;
    let l4 = length.powi(4);
    let lam = CANTILEVER_LAMBDA[0] * CANTILEVER_LAMBDA[0];
    let w_bx = lam * (b.ei_x_n_m2 / (mu * l4)).sqrt();
    let w_by = lam * (b.ei_y_n_m2 / (mu * l4)).sqrt();
    let w_t = std::f64::consts::FRAC_PI_2 / length * (b.gj_n_m2 / rotary.z).sqrt();
    let w_s = std::f64::consts::FRAC_PI_2 / length * (b.ea_n / mu).sqrt();

    // The root half segment replaces the link's own mass.
    let mut root_inertial = segment_inertial(dl / 2.0, mu, &rotary, &rot_beam, Vector3::zeros());
    if let Some(end) = &b.root_mass {
        root_inertial = with_end_mass(root_inertial, end, Vector3::zeros(), &rot_beam);
    }
    robot.links[li].inertial = root_inertial;
    scan.links.entry(name.to_string()).or_default().has_inertial = true;

    let (parent, joints) = segment_chain(robot, scan, b, &beam, mu, &rotary)?;
    // The tip joint moves to the last segment.
    let s_last = (n as f64 - 0.5) * dl;
    let cj = &mut robot.joints[child];
    let r_c = Rotation3::from_euler_angles(cj.origin.rpy[0], cj.origin.rpy[1], cj.origin.rpy[2])
        .into_inner();
    cj.origin = pose(
        rot_beam.transpose() * tip - Vector3::new(0.0, 0.0, s_last),
        &(rot_beam.transpose() * r_c),
    );
    cj.parent.link = parent.clone();
    Ok(Plan {
        link: FlexLink {
            name: name.to_string(),
            root: LinkId(0),
            tip_segment: LinkId(0),
            length_m: length,
            elements: n,
            rot_beam_in_link: rot_beam,
            tip_offset_m: length - s_last,
            elastic: 0..0,
            mass_per_length_kg_m: mu,
            cantilever_rad_s: [w_bx, w_by, w_t, w_s],
            mounted_rad_s: [0.0; 4],
        },
        tip_segment: parent,
        joints,
    })
}

/// The chain of elastic joints and rigid segments after the root half segment: the last
/// segment's name and the elastic joints `(name, kind, stiffness, damping)`.
#[allow(clippy::type_complexity)]
fn segment_chain(
    robot: &mut urdf_rs::Robot,
    scan: &mut crate::urdf::Scan,
    b: &BeamSpec,
    beam: &Beam,
    mu: f64,
    rotary: &Vector3<f64>,
) -> Result<(String, Vec<(String, ElasticDof, f64, f64)>), ModelError> {
    let (name, line, axis, rot_beam) = (beam.name, beam.line, beam.axis, beam.rot_beam);
    let n = b.elements;
    let dl = beam.length / n as f64;
    let mut joints = Vec::new();
    let mut parent = name.to_string();
    let dofs: &[(ElasticDof, &str, [f64; 3], f64)] = &[
        (ElasticDof::BendX, "bend_x", [1.0, 0.0, 0.0], b.ei_x_n_m2),
        (ElasticDof::BendY, "bend_y", [0.0, 1.0, 0.0], b.ei_y_n_m2),
        (ElasticDof::Twist, "twist", [0.0, 0.0, 1.0], b.gj_n_m2),
        (ElasticDof::Stretch, "stretch", [0.0, 0.0, 1.0], b.ea_n),
    ];
    let used = if b.extension { 4 } else { 3 };
    for i in 0..n {
        let seg_len = if i + 1 == n { dl / 2.0 } else { dl };
        let segment = format!("{name}__seg{}", i + 1);
        for (d, (dof, tag, ax, stiffness)) in dofs[..used].iter().enumerate() {
            let child_name = if d + 1 == used {
                segment.clone()
            } else {
                format!("{name}__{tag}{i}_frame")
            };
            let origin = match (i, d) {
                (0, 0) => pose(axis * (dl / 2.0), &rot_beam),
                (_, 0) => pose(Vector3::new(0.0, 0.0, dl), &Matrix3::identity()),
                _ => pose(Vector3::zeros(), &Matrix3::identity()),
            };
            let joint_name = format!("{name}__{tag}{i}");
            for existing in [&joint_name, &child_name] {
                if scan.joints.contains_key(existing.as_str())
                    || scan.links.contains_key(existing.as_str())
                {
                    return Err(flex_err(
                        line,
                        name,
                        format!("the URDF already has an element named \"{existing}\", the name of a beam part"),
                    ));
                }
            }
            let inertial = (d + 1 == used).then(|| {
                let seg =
                    segment_inertial(seg_len, mu, rotary, &Matrix3::identity(), Vector3::zeros());
                match (&b.tip_mass, i + 1 == n) {
                    (Some(end), true) => with_end_mass(
                        seg,
                        end,
                        Vector3::new(0.0, 0.0, seg_len),
                        &Matrix3::identity(),
                    ),
                    _ => seg,
                }
            });
            scan.links.insert(
                child_name.clone(),
                ElementInfo {
                    line: line.unwrap_or(0),
                    has_inertial: inertial.is_some(),
                    ..ElementInfo::default()
                },
            );
            robot.links.push(new_link(child_name.clone(), inertial));
            robot.joints.push(new_joint(
                joint_name.clone(),
                &parent,
                &child_name,
                origin,
                *ax,
                *dof == ElasticDof::Stretch,
            ));
            let k = stiffness / dl;
            joints.push((joint_name, *dof, k, 0.0));
            parent = child_name;
        }
    }
    Ok((parent, joints))
}
