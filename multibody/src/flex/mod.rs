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
use crate::error::ModelError;
use crate::kinematics::link_pose;
use crate::model::{JointId, LinkId, Model};
use crate::urdf::{build, parse, read_file};

mod discretise;

use discretise::discretise;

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
    let q = crate::state::Configuration::neutral(model);
    let (l_inv, reduced) =
        elastic_modes(model, &mut data, &q, elastic).expect("the mass matrix is positive definite");
    let eig = reduced.symmetric_eigen();
    let mut out = [0.0; 4];
    for c in 0..elastic.len() {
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

/// The elastic coordinates' modes at configuration `q`, every other coordinate held:
/// `L^-1`, with `L L^T` the elastic block of `H`, and `L^-1 K L^-T` (symmetric; its
/// eigenvalues are the squared mode frequencies [rad^2/s^2], and `L^-T v` maps its
/// eigenvectors back to elastic coordinates). None when the block is not positive
/// definite (numbers beyond what f64 resolves).
pub fn elastic_modes(
    model: &Model,
    data: &mut Data,
    q: &crate::state::Configuration,
    elastic: &[ElasticJoint],
) -> Option<(DMatrix<f64>, DMatrix<f64>)> {
    let h = crate::crba::crba(model, data, q);
    let ne = elastic.len();
    let m = DMatrix::from_fn(ne, ne, |r, c| {
        h[(6 + elastic[r].joint.0, 6 + elastic[c].joint.0)]
    });
    let l_inv = m.cholesky().and_then(|c| c.l().try_inverse())?;
    let k = DMatrix::from_diagonal(&DVector::from_iterator(
        ne,
        elastic.iter().map(|e| e.stiffness),
    ));
    let reduced = &l_inv * k * l_inv.transpose();
    Some((l_inv, reduced))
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
