pub mod bench;
pub mod dynamics;
pub mod model;
