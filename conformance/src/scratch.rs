//! A scratch folder of this process, removed on drop.

use std::path::PathBuf;

/// A scratch folder under the temporary directory, removed on drop.
pub struct Scratch(pub PathBuf);

impl Scratch {
    /// A fresh folder named after `what` and a fresh run id.
    pub fn new(what: &str) -> std::io::Result<Self> {
        let name = format!("spacehil-{what}-{}", spacehil_runtime::fresh_run_id());
        let d = std::env::temp_dir().join(name);
        std::fs::create_dir_all(&d)?;
        Ok(Self(d))
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}
