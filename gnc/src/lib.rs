//! spacehil's flight software. Until the GNC chain lands, [`pd_hold::PdHold`] (a joint-space
//! PD hold of the first measured joint positions, base uncontrolled) stands in for it.
//! It sees only measurements, never the plant's truth.

pub mod pd_hold;
