pub mod bench;
pub mod check;
pub mod dynamics;
pub mod model;
