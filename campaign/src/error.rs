//! Why a campaign could not be run, merged or checked (a failed run is a record, not an
//! error).

use std::fmt;
use std::path::{Path, PathBuf};

use spacehil_config::ConfigError;
use spacehil_plot::PlotError;

#[derive(Clone, Debug, PartialEq)]
pub enum CampaignError {
    /// A file of the campaign could not be read or written, or is not what it should be.
    File { path: PathBuf, error: String },
    /// The options cannot make this campaign.
    Options(String),
    /// The folder holds another campaign, or the shards do not fit together.
    Folder(String),
    /// The campaign's scenario does not load.
    Scenario(ConfigError),
    /// The scenario's robot does not load.
    Robot(String),
    /// A figure could not be drawn.
    Plot(PlotError),
    /// A run again from its record did not give the same run.
    Rerun(String),
}

impl CampaignError {
    /// `path` could not be read, written or understood: `error` says why.
    pub fn file(path: &Path, error: impl fmt::Display) -> Self {
        CampaignError::File {
            path: path.to_path_buf(),
            error: error.to_string(),
        }
    }
}

impl fmt::Display for CampaignError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CampaignError::File { path, error } => write!(f, "{}: {error}", path.display()),
            CampaignError::Options(m)
            | CampaignError::Folder(m)
            | CampaignError::Robot(m)
            | CampaignError::Rerun(m) => f.write_str(m),
            CampaignError::Scenario(e) => write!(f, "{e}"),
            CampaignError::Plot(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for CampaignError {}

impl From<ConfigError> for CampaignError {
    fn from(e: ConfigError) -> Self {
        CampaignError::Scenario(e)
    }
}

impl From<PlotError> for CampaignError {
    fn from(e: PlotError) -> Self {
        CampaignError::Plot(e)
    }
}

/// What the campaign's functions give.
pub type Result<T> = std::result::Result<T, CampaignError>;
