//! spacehil's multibody library: URDF -> an immutable [`Model`] (a kinematic tree with a
//! floating base), a preallocated [`Data`] workspace, and algorithms as plain functions
//! `fn(&Model, &mut Data, ...)` that never allocate.
//!
//! Conventions are SPART's (see [`state`]): `u = [omega_B; r0_dot_I; um]`,
//! `tau = [n_B; f_I; taum]`, twists `[omega; v]` and wrenches `[n; f]` in the inertial frame
//! I, external link wrenches applied at link CoMs. No gravity, no time, no orbit.
//!
//! | algorithm | function |
//! |---|---|
//! | forward kinematics | [`forward_kinematics`], [`link_pose`], [`link_com`] |
//! | twists | [`velocities`], [`link_twist`], [`link_com_twist`] |
//! | accelerations, `J_dot u` | [`accelerations`], [`point_acceleration`] |
//! | Jacobian of a point | [`point_jacobian`] |
//! | H (GIM) | [`crba`] |
//! | C (CIM) | [`cim`] |
//! | inverse dynamics, C u | [`rnea`], [`bias_forces`] |
//! | forward dynamics | [`aba`] |
//! | energy, momentum, CoM | [`system_momentum`] |
//! | flexible links (finite segments) | [`FlexibleModel`] |
//! | collision geometry (URDF `<collision>`) | [`collision_shapes`] |

pub mod aba;
pub mod cim;
pub mod collision;
pub mod crba;
pub mod data;
pub mod error;
pub mod flex;
pub mod jacobian;
pub mod kinematics;
pub mod model;
pub mod momentum;
pub mod quantities;
pub mod rnea;
pub mod spatial;
pub mod state;
mod urdf;

pub use aba::{aba, aba_from_kinematics};
pub use cim::cim;
pub use collision::{collision_shapes, CollisionShape, Geometry};
pub use crba::crba;
pub use data::Data;
pub use error::{ModelError, ModelErrorKind, Subject};
pub use flex::{
    elastic_energy, elastic_modes, tip_deflection, BeamDamping, BeamSpec, ElasticDof, ElasticJoint,
    EndMass, FlexLink, FlexibleModel, TipDeflection,
};
pub use jacobian::{link_jacobian, point_jacobian};
pub use kinematics::{
    accelerations, forward_kinematics, link_com, link_com_twist, link_inertia_inertial, link_pose,
    link_twist, point_acceleration, point_twist, velocities,
};
pub use model::{Joint, JointId, JointLimits, JointType, Link, LinkId, Model};
pub use momentum::{system_momentum, SystemMomentum};
pub use quantities::{quantities, Quantities};
pub use rnea::{bias_forces, rnea};
pub use spatial::{quaternion_of, rpy_deg, skew};
pub use state::{Configuration, GenAcceleration, GenForce, GenVec, GenVelocity, LinkWrench};
pub use urdf::{asset_path, AssetPathError};
