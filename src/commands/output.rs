//! Where a command may write (see `spacehil_runtime::output`).

use std::path::{Path, PathBuf};

use anyhow::{anyhow, Result};

/// Refuses to write `out` (named by `flag`) over one of the run's `inputs`, ever, or over
/// an existing file without `force`; its folder must exist.
pub fn check_output(flag: &str, out: &Path, inputs: &[PathBuf], force: bool) -> Result<()> {
    spacehil_runtime::output::check_output(flag, out, inputs, force).map_err(|e| anyhow!(e))
}
