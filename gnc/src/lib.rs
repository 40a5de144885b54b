//! spacehil's flight software: navigation ([`nav`]), motion-synchronization guidance and
//! computed-torque control ([`flight::Gnc`], one cycle per measurement), and the capture phase after it ([`grasp`]). It sees only measurements, never the plant's
//! truth, and its model of the robot is its own (`multibody::Model` from its own URDF,
//! optionally mis-scaled). [`pd_hold::PdHold`] is a minimal joint-space controller kept for
//! interface checks.

mod error;
pub mod flight;
pub mod grasp;
pub mod nav;
pub mod pd_hold;

pub use error::GncError;
pub use flight::Gnc;
