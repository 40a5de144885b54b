//! spacehil's plant: the simulated world (the truth). A free-floating servicer and a
//! tumbling target in frame O, stepped deterministically (an embedded Runge-Kutta pair with
//! error control by default, fixed-step RK4, or implicit generalized-alpha for flexible
//! links), seen by the flight software only through sensor models. Knows
//! nothing of IPC or logs.

mod checks;
pub mod contact;
mod dynamics;
mod error_estimate;
mod faults;
pub mod flex;
mod from_scenario;
pub mod integrator;
mod model;
pub mod orbit;
mod plant;
pub mod rng;
pub mod sensors;
mod state;
mod step;
mod truth;

pub use model::PlantModel;
pub use plant::Plant;
pub use state::PlantState;

use std::fmt;

/// Why a plant could not be built.
#[derive(Debug)]
pub enum PlantError {
    Robot(spacehil_multibody::ModelError),
    Scenario(spacehil_config::ConfigError),
    /// Collision geometry that cannot be used (file and what is wrong).
    Geometry(String),
}

impl fmt::Display for PlantError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            PlantError::Robot(e) => write!(f, "{e}"),
            PlantError::Scenario(e) => write!(f, "{e}"),
            PlantError::Geometry(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for PlantError {}

impl From<spacehil_multibody::ModelError> for PlantError {
    fn from(e: spacehil_multibody::ModelError) -> Self {
        PlantError::Robot(e)
    }
}

impl From<spacehil_config::ConfigError> for PlantError {
    fn from(e: spacehil_config::ConfigError) -> Self {
        PlantError::Scenario(e)
    }
}
