pub mod bench;
pub mod check;
pub mod dynamics;
pub mod model;
pub mod node;
pub mod run;
