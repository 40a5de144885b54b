//! Flexible links as finite-segment beams, built into an ordinary [`Model`].
//!
//! A flexible link is a uniform beam from its URDF frame origin to its one child joint.
//! The beam frame has z along the beam and x the link's x axis made normal to z. The beam
//! of length `L` is cut into `n` elements of length `dl = L / n`; each element is
//! represented by one set of elastic joints at its midpoint `s_i = (i + 1/2) dl`: bending
//! about x, bending about y, twist about z and (optionally) stretch along z, in that order,
//! joined by massless frames. Between consecutive joint sets lies a rigid segment of length
//! `dl` (half segments at the root, which stays the original link, and at the tip) with
//! the beam's distributed mass and rotary inertia. Stiffnesses are the element's:
//! `EI/dl`, `GJ/dl`, `EA/dl`. With these, the static tip deflection under a tip load is
//! `P L^3 / 3EI (1 - 1/(4 n^2))` and the twist under a tip torque `T L / GJ` exactly.
//!
//! The multibody algorithms handle the result as they are: the elastic joints are joints;
//! the plant applies their spring and damper torques.

use std::path::Path;

use nalgebra::{DMatrix, DVector, Matrix3, Rotation3, Vector3};

use crate::data::Data;
use crate::error::{ModelError, ModelErrorKind as K, Subject};
use crate::kinematics::link_pose;
use crate::model::{JointId, LinkId, Model};
use crate::urdf::{build, parse, read_file, ElementInfo};

/// Eigenvalue parameters `lambda_k L` of a clamped-free Euler-Bernoulli beam.
pub const CANTILEVER_LAMBDA: [f64; 3] = [
    1.875_104_068_711_961,
    4.694_091_132_974_175,
    7.854_757_438_237_613,
];

/// How a flexible link is damped.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum BeamDamping {
    /// Damping ratio of the link's first mode of each kind (bending about x and y, twist,
    /// stretch) as mounted: with the rest of the arm held rigid at zero joint positions.
    /// Stiffness-proportional within each kind, so higher modes damp more.
    Ratio(f64),
    /// Kelvin-Voigt coefficient beta [s]: every elastic joint's damping is beta times its
    /// stiffness.
    KelvinVoigt(f64),
}

/// A rigid mass at one end of a beam (an actuator housing, a fitting).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EndMass {
    pub mass_kg: f64,
    /// Principal inertia about its own centre, in beam axes [kg m^2].
    pub inertia_kg_m2: [f64; 3],
}

/// A flexible link's beam: section stiffnesses in the beam frame, mass, discretisation.
#[derive(Clone, Debug, PartialEq)]
pub struct BeamSpec {
    pub link: String,
    pub elements: usize,
    /// Axial stiffness EA [N].
    pub ea_n: f64,
    /// Bending stiffnesses about the beam's x and y axes [N m^2].
    pub ei_x_n_m2: f64,
    pub ei_y_n_m2: f64,
    /// Torsion stiffness GJ [N m^2].
    pub gj_n_m2: f64,
    /// Mass per length [kg/m] (None: the URDF link's mass, less the end masses, over its
    /// length). The rotary inertias per length follow as `mu EI / EA` (homogeneous
    /// section).
    pub mass_per_length_kg_m: Option<f64>,
    /// Rigid masses at the root (on the link's frame origin) and at the tip (on the child
    /// joint), carried by the root and tip segments.
    pub root_mass: Option<EndMass>,
    pub tip_mass: Option<EndMass>,
    pub damping: BeamDamping,
    /// Whether the beam can stretch along its axis.
    pub extension: bool,
}

/// Which deformation an elastic joint carries.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ElasticDof {
    BendX,
    BendY,
    Twist,
    Stretch,
}

/// An elastic joint: a spring and damper on one joint coordinate.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ElasticJoint {
    pub joint: JointId,
    pub dof: ElasticDof,
    /// [N m/rad or N/m].
    pub stiffness: f64,
    /// [N m s/rad or N s/m].
    pub damping: f64,
}

/// A flexible link as discretised.
#[derive(Clone, Debug)]
pub struct FlexLink {
    pub name: String,
    /// The root segment (the original link).
    pub root: LinkId,
    /// The tip segment, whose frame sits at the last joint set, in beam axes.
    pub tip_segment: LinkId,
    pub length_m: f64,
    pub elements: usize,
    /// Beam axes in the link's URDF frame (z along the beam).
    pub rot_beam_in_link: Matrix3<f64>,
    /// Distance from the tip segment's frame to the beam's tip, along z [m].
    pub tip_offset_m: f64,
    /// Indices into [`FlexibleModel::elastic`].
    pub elastic: std::ops::Range<usize>,
    pub mass_per_length_kg_m: f64,
    /// First cantilever frequencies of the beam alone [rad/s], in [`ElasticDof`] order:
    /// bending about x and y (Euler-Bernoulli), twist (Saint-Venant), stretch.
    pub cantilever_rad_s: [f64; 4],
    /// First frequencies of each kind as mounted [rad/s] (the rest of the arm held rigid at
    /// zero joint positions; 0 for a kind the link does not have).
    pub mounted_rad_s: [f64; 4],
}

impl ElasticDof {
    /// Index in per-kind arrays.
    pub fn index(&self) -> usize {
        match self {
            ElasticDof::BendX => 0,
            ElasticDof::BendY => 1,
            ElasticDof::Twist => 2,
            ElasticDof::Stretch => 3,
        }
    }
}

/// A model with flexible links and the table of its elastic joints.
#[derive(Clone, Debug)]
pub struct FlexibleModel {
    pub model: Model,
    pub links: Vec<FlexLink>,
    /// Every elastic joint, link by link, in joint order within a link.
    pub elastic: Vec<ElasticJoint>,
}

/// Tip deflection of a flexible link against its rigid shape, in beam axes of its root.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TipDeflection {
    /// Tip displacement [m] (x, y transverse; z along the beam).
    pub position_m: Vector3<f64>,
    /// Tip rotation vector [rad] (z is the twist).
    pub rotation_rad: Vector3<f64>,
}

impl FlexibleModel {
    /// Reads a URDF file and makes the named links flexible.
    pub fn from_urdf_file(
        path: impl AsRef<Path>,
        beams: &[BeamSpec],
    ) -> Result<FlexibleModel, ModelError> {
        let path = path.as_ref();
        let text = read_file(path)?;
        Self::from_urdf_str(&text, beams).map_err(|e| e.in_file(&path.display().to_string()))
    }

    /// Parses URDF text and makes the named links flexible.
    pub fn from_urdf_str(text: &str, beams: &[BeamSpec]) -> Result<FlexibleModel, ModelError> {
        let (mut robot, mut scan) = parse(text)?;
        let mut plans = Vec::with_capacity(beams.len());
        for b in beams {
            plans.push(discretise(&mut robot, &mut scan, b)?);
        }
        let model = build(&robot, &scan)?;
        let mut links = Vec::with_capacity(plans.len());
        let mut elastic = Vec::new();
        for p in plans {
            let start = elastic.len();
            for (name, dof, k, c) in &p.joints {
                let joint = model.joint_id(name).expect("elastic joint was built");
                elastic.push(ElasticJoint {
                    joint,
                    dof: *dof,
                    stiffness: *k,
                    damping: *c,
                });
            }
            let root = model.link_id(&p.link.name).expect("root segment");
            let tip_segment = model.link_id(&p.tip_segment).expect("tip segment");
            links.push(FlexLink {
                root,
                tip_segment,
                elastic: start..elastic.len(),
                ..p.link
            });
        }
        for (l, b) in links.iter_mut().zip(beams) {
            l.mounted_rad_s = mounted_frequencies(&model, &elastic[l.elastic.clone()]);
            for e in &mut elastic[l.elastic.clone()] {
                let beta = match b.damping {
                    BeamDamping::Ratio(z) => 2.0 * z / l.mounted_rad_s[e.dof.index()],
                    BeamDamping::KelvinVoigt(beta) => beta,
                };
                e.damping = beta * e.stiffness;
            }
        }
        Ok(FlexibleModel {
            model,
            links,
            elastic,
        })
    }
}

/// The lowest frequency of each kind of one link's elastic modes [rad/s], with every
/// other coordinate held, at zero joint positions: `K x = omega^2 H_ee x`, a mode's kind
/// being the one holding most of its strain energy.
fn mounted_frequencies(model: &Model, elastic: &[ElasticJoint]) -> [f64; 4] {
    let mut data = Data::new(model);
    let h = crate::crba::crba(
        model,
        &mut data,
        &crate::state::Configuration::neutral(model),
    );
    let ne = elastic.len();
    let m = DMatrix::from_fn(ne, ne, |r, c| {
        h[(6 + elastic[r].joint.0, 6 + elastic[c].joint.0)]
    });
    let l_inv = m
        .cholesky()
        .expect("the mass matrix is positive definite")
        .l()
        .try_inverse()
        .expect("a Cholesky factor is invertible");
    let k = DMatrix::from_diagonal(&DVector::from_iterator(
        ne,
        elastic.iter().map(|e| e.stiffness),
    ));
    let eig = (&l_inv * k * l_inv.transpose()).symmetric_eigen();
    let mut out = [0.0; 4];
    for c in 0..ne {
        let x = l_inv.transpose() * eig.eigenvectors.column(c);
        let mut energy = [0.0; 4];
        for (r, e) in elastic.iter().enumerate() {
            energy[e.dof.index()] += e.stiffness * x[r] * x[r];
        }
        let kind = (0..4).fold(0, |best, i| if energy[i] > energy[best] { i } else { best });
        let w = eig.eigenvalues[c].max(0.0).sqrt();
        if out[kind] == 0.0 || w < out[kind] {
            out[kind] = w;
        }
    }
    out
}

/// Elastic energy of a flexible link [J] at joint positions `qm`.
pub fn elastic_energy(elastic: &[ElasticJoint], link: &FlexLink, qm: &[f64]) -> f64 {
    elastic[link.elastic.clone()]
        .iter()
        .map(|e| 0.5 * e.stiffness * qm[e.joint.0] * qm[e.joint.0])
        .sum()
}

/// Tip deflection of a flexible link; needs [`crate::forward_kinematics`] first.
pub fn tip_deflection(model: &Model, data: &Data, link: &FlexLink) -> TipDeflection {
    let (r_root, p_root) = link_pose(model, data, link.root);
    let (r_tip, p_tip_frame) = link_pose(model, data, link.tip_segment);
    let r_beam = r_root * link.rot_beam_in_link;
    let p_tip = p_tip_frame + r_tip.column(2) * link.tip_offset_m;
    let position_m = r_beam.transpose() * (p_tip - p_root) - Vector3::new(0.0, 0.0, link.length_m);
    let rel = Rotation3::from_matrix_unchecked(r_beam.transpose() * r_tip);
    TipDeflection {
        position_m,
        rotation_rad: rel.scaled_axis(),
    }
}

/// What [`discretise`] added, resolved to names until the model is built.
struct Plan {
    link: FlexLink,
    tip_segment: String,
    joints: Vec<(String, ElasticDof, f64, f64)>,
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

/// Replaces link `b.link` of `robot` by its segment chain.
fn discretise(
    robot: &mut urdf_rs::Robot,
    scan: &mut crate::urdf::Scan,
    b: &BeamSpec,
) -> Result<Plan, ModelError> {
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
    let has_inertial = scan.links.get(name).is_none_or(|i| i.has_inertial);
    let ends: f64 = [b.root_mass, b.tip_mass]
        .iter()
        .flatten()
        .map(|e| e.mass_kg)
        .sum();
    let mu = match b.mass_per_length_kg_m {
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
    };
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
                    segment_inertial(seg_len, mu, &rotary, &Matrix3::identity(), Vector3::zeros());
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
