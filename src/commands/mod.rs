pub mod bench;
pub mod check;
pub mod dynamics;
pub mod log;
pub mod model;
pub mod node;
pub mod replay;
pub mod run;
