//! The immutable multibody `Model`: a kinematic tree built once from URDF.
//!
//! Links are numbered depth-first from the base, children in URDF document order (SPART's
//! order); `links()[0]` is the base. Moving joints (revolute, continuous, prismatic) are
//! numbered in the same order and define the joint coordinates `qm`. Links behind fixed
//! joints are merged, for the dynamics, into the *body* of their nearest moving ancestor;
//! each keeps its own frame and mass properties for outputs and for SPART's C matrix.

use nalgebra::{Matrix3, Vector3};

/// Index of a link in [`Model::links`] (0 is the base).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct LinkId(pub usize);

/// Index of a moving joint in [`Model::joints`]; also its position in `qm`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct JointId(pub usize);

/// The URDF joint type of a link's parent joint.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JointType {
    Revolute,
    Continuous,
    Prismatic,
    Fixed,
}

impl JointType {
    pub fn as_str(&self) -> &'static str {
        match self {
            JointType::Revolute => "revolute",
            JointType::Continuous => "continuous",
            JointType::Prismatic => "prismatic",
            JointType::Fixed => "fixed",
        }
    }

    pub fn is_moving(&self) -> bool {
        !matches!(self, JointType::Fixed)
    }
}

/// Joint limits from the URDF `<limit>` element (infinite where not given).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointLimits {
    /// Lower position limit [rad or m].
    pub lower: f64,
    /// Upper position limit [rad or m].
    pub upper: f64,
    /// Maximum effort [N m or N].
    pub effort: f64,
    /// Maximum speed [rad/s or m/s].
    pub velocity: f64,
}

/// A URDF link.
#[derive(Clone, Debug)]
pub struct Link {
    pub name: String,
    /// Parent link (None for the base).
    pub parent: Option<LinkId>,
    /// Name of the joint that connects this link to its parent (None for the base).
    pub parent_joint: Option<String>,
    /// Type of that joint (Fixed for the base, by convention).
    pub joint_type: JointType,
    /// Moving joint of this link, if its parent joint moves.
    pub joint: Option<JointId>,
    /// The body this link belongs to (0 = base).
    pub body: usize,
    /// Mass [kg] (0 for a massless frame without `<inertial>`).
    pub mass: f64,
    /// CoM in the link's URDF frame [m].
    pub com_in_link: Vector3<f64>,
    /// Inertia about the CoM, in the link's URDF axes [kg m^2].
    pub inertia_com_link: Matrix3<f64>,
    /// Orientation of the link's URDF frame in its body frame.
    pub(crate) rot_in_body: Matrix3<f64>,
    /// Origin of the link's URDF frame in its body frame [m].
    pub(crate) pos_in_body: Vector3<f64>,
    /// CoM in the body frame [m].
    pub(crate) com_in_body: Vector3<f64>,
    /// Inertia about the CoM in body axes [kg m^2].
    pub(crate) inertia_com_body: Matrix3<f64>,
}

/// A moving joint.
#[derive(Clone, Debug)]
pub struct Joint {
    pub name: String,
    pub joint_type: JointType,
    /// Unit axis in the joint (= child link) frame.
    pub axis: Vector3<f64>,
    pub parent_link: LinkId,
    pub child_link: LinkId,
    pub limits: JointLimits,
    /// Reflected rotor inertia (armature) [kg m^2 revolute, kg prismatic]: a motor's rotor
    /// inertia times its gear ratio squared, added to H's diagonal as Pinocchio's
    /// `armature` is; from `<dynamics armature="...">` (0 without).
    pub armature: f64,
}

/// How a body's joint axis sits in its frame (coordinate axes get cheap rotations).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum AxisKind {
    X,
    Y,
    Z,
    General,
}

/// A rigid group of links moved by one joint (or the floating base).
#[derive(Clone, Debug)]
pub(crate) struct Body {
    /// Parent body (the base is its own parent, index 0).
    pub parent: usize,
    /// Prismatic (true) or revolute.
    pub prismatic: bool,
    pub axis: Vector3<f64>,
    pub axis_kind: AxisKind,
    /// Joint frame at q = 0 in the parent body frame.
    pub origin_rot: Matrix3<f64>,
    pub origin_pos: Vector3<f64>,
    /// Merged mass [kg], CoM in body frame, inertia about that CoM in body axes.
    pub mass: f64,
    pub com: Vector3<f64>,
    pub inertia_com: Matrix3<f64>,
    /// The joint's armature (see [`Joint::armature`]).
    pub armature: f64,
}

/// The multibody model. Build it with [`Model::from_urdf_file`] or [`Model::from_urdf_str`].
#[derive(Clone, Debug)]
pub struct Model {
    pub(crate) name: String,
    pub(crate) links: Vec<Link>,
    pub(crate) joints: Vec<Joint>,
    pub(crate) bodies: Vec<Body>,
    pub(crate) total_mass: f64,
}

impl Model {
    /// Robot name from the URDF.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// All links, depth-first from the base (index 0).
    pub fn links(&self) -> &[Link] {
        &self.links
    }

    /// Moving joints in coordinate order.
    pub fn joints(&self) -> &[Joint] {
        &self.joints
    }

    /// Number of joint coordinates n (the system has 6 + n).
    pub fn n_joints(&self) -> usize {
        self.joints.len()
    }

    /// Number of generalized velocities, 6 + n.
    pub fn n_dof(&self) -> usize {
        6 + self.joints.len()
    }

    pub(crate) fn n_bodies(&self) -> usize {
        self.bodies.len()
    }

    /// Total mass [kg].
    pub fn total_mass(&self) -> f64 {
        self.total_mass
    }

    /// Base link.
    pub fn base(&self) -> &Link {
        &self.links[0]
    }

    pub fn link_id(&self, name: &str) -> Option<LinkId> {
        self.links.iter().position(|l| l.name == name).map(LinkId)
    }

    /// The end-effector link: the one `named`, else `ee_link`, else the last link; None
    /// when `named` is not a link.
    pub fn end_effector(&self, named: Option<&str>) -> Option<LinkId> {
        match named {
            Some(name) => self.link_id(name),
            None => self
                .link_id("ee_link")
                .or(Some(LinkId(self.links.len() - 1))),
        }
    }

    pub fn joint_id(&self, name: &str) -> Option<JointId> {
        self.joints.iter().position(|j| j.name == name).map(JointId)
    }

    pub fn link(&self, id: LinkId) -> &Link {
        &self.links[id.0]
    }

    pub fn joint(&self, id: JointId) -> &Joint {
        &self.joints[id.0]
    }

    /// Joint names in coordinate order.
    pub fn joint_names(&self) -> impl Iterator<Item = &str> {
        self.joints.iter().map(|j| j.name.as_str())
    }

    /// The base link's URDF frame in the base frame B: (rotation, origin) [m].
    pub fn base_link_frame_in_b(&self) -> (Matrix3<f64>, Vector3<f64>) {
        (self.links[0].rot_in_body, self.links[0].pos_in_body)
    }
}
