//! spacehil's flight software: navigation ([`nav`]), motion-synchronization guidance and
//! computed-torque control ([`gnc::Gnc`]), and the capture phase after it ([`grasp`]). It sees only measurements, never the plant's
//! truth, and its model of the robot is its own (`multibody::Model` from its own URDF,
//! optionally mis-scaled). [`pd_hold::PdHold`] is a minimal joint-space controller kept for
//! interface checks.

#[allow(clippy::module_inception)]
pub mod gnc;
pub mod grasp;
pub mod nav;
pub mod pd_hold;

pub use gnc::Gnc;
