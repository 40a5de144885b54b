//! Why the flight software cannot be built for a scenario.

use std::fmt;

use spacehil_config::ConfigError;
use spacehil_multibody::ModelError;

#[derive(Debug)]
pub enum GncError {
    /// The scenario asks for what the GNC's robot does not have (file, line, key).
    Scenario(ConfigError),
    /// The GNC's own robot model does not load.
    Model(ModelError),
}

impl fmt::Display for GncError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            GncError::Scenario(e) => write!(f, "{e}"),
            GncError::Model(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for GncError {}

impl From<ConfigError> for GncError {
    fn from(e: ConfigError) -> Self {
        GncError::Scenario(e)
    }
}

impl From<ModelError> for GncError {
    fn from(e: ModelError) -> Self {
        GncError::Model(e)
    }
}
