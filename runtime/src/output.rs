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

/// Why a command may not write the file it was given.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum OutputError {
    /// Its folder does not exist.
    NoFolder {
        flag: String,
        out: PathBuf,
        dir: PathBuf,
    },
    /// It is one of the run's inputs.
    IsInput {
        flag: String,
        out: PathBuf,
        input: PathBuf,
    },
    /// It is a folder.
    IsFolder { flag: String, out: PathBuf },
    /// It exists and overwriting was not asked for.
    Exists { flag: String, out: PathBuf },
}

impl std::fmt::Display for OutputError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            OutputError::NoFolder { flag, out, dir } => write!(
                f,
                "{flag} {}: the folder {} does not exist",
                out.display(),
                dir.display()
            ),
            OutputError::IsInput { flag, out, input } => write!(
                f,
                "{flag} {}: that is an input of the run ({}); choose another file",
                out.display(),
                input.display()
            ),
            OutputError::IsFolder { flag, out } => {
                write!(f, "{flag} {}: that is a folder; name a file", out.display())
            }
            OutputError::Exists { flag, out } => {
                let how = if flag.starts_with("--") {
                    "add --force"
                } else {
                    "pass force=True"
                };
                write!(
                    f,
                    "{flag} {}: the file exists; {how} to overwrite it",
                    out.display()
                )
            }
        }
    }
}

impl std::error::Error for OutputError {}

/// Refuses to write `out` (named by `flag`) over one of the run's `inputs`, ever, or over
/// an existing file without `force`; its folder must exist.
pub fn check_output(
    flag: &str,
    out: &Path,
    inputs: &[PathBuf],
    force: bool,
) -> Result<(), OutputError> {
    let (flag, out_path) = (flag.to_string(), out.to_path_buf());
    let dir = out
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    if !dir.is_dir() {
        return Err(OutputError::NoFolder {
            flag,
            out: out_path,
            dir: dir.to_path_buf(),
        });
    }
    let target = absolute(out);
    if let Some(input) = inputs.iter().find(|i| absolute(i) == target) {
        return Err(OutputError::IsInput {
            flag,
            out: out_path,
            input: input.clone(),
        });
    }
    if out.is_dir() {
        return Err(OutputError::IsFolder {
            flag,
            out: out_path,
        });
    }
    if out.exists() && !force {
        return Err(OutputError::Exists {
            flag,
            out: out_path,
        });
    }
    Ok(())
}
