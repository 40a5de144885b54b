//! Where a command may write: never over one of its inputs, never over an existing file
//! without `--force`, only into a folder that exists.

use std::path::{Path, PathBuf};

/// `path` made absolute (its folder resolved through links) without requiring it to exist.
fn absolute(path: &Path) -> PathBuf {
    if let Ok(p) = std::fs::canonicalize(path) {
        return p;
    }
    let dir = path
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    match (std::fs::canonicalize(dir), path.file_name()) {
        (Ok(d), Some(f)) => d.join(f),
        _ => path.to_path_buf(),
    }
}

/// Refuses to write `out` (named by `flag`) over one of the run's `inputs`, ever, or over
/// an existing file without `force`; its folder must exist.
pub fn check_output(flag: &str, out: &Path, inputs: &[PathBuf], force: bool) -> Result<(), String> {
    let dir = out
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    if !dir.is_dir() {
        return Err(format!(
            "{flag} {}: the folder {} does not exist",
            out.display(),
            dir.display()
        ));
    }
    let target = absolute(out);
    if let Some(input) = inputs.iter().find(|i| absolute(i) == target) {
        return Err(format!(
            "{flag} {}: that is an input of the run ({}); choose another file",
            out.display(),
            input.display()
        ));
    }
    if out.is_dir() {
        return Err(format!(
            "{flag} {}: that is a folder; name a file",
            out.display()
        ));
    }
    if out.exists() && !force {
        let how = if flag.starts_with("--") {
            "add --force"
        } else {
            "pass force=True"
        };
        return Err(format!(
            "{flag} {}: the file exists; {how} to overwrite it",
            out.display()
        ));
    }
    Ok(())
}
