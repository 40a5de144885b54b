//! What replay needs of a log: its logged inputs, decoded ([`Recorded`]), and the files
//! the run read ([`extract_inputs`]: the scenario and robots it attached), written where
//! asked and nowhere else.

use std::path::{Component, Path, PathBuf};

use spacehil_interface::{Command, Hello, Measurement, Truth};

use crate::error::LogError;
use crate::reader::Log;

/// The logged inputs of a run, decoded.
pub struct Recorded {
    pub hello: Hello,
    pub measurements: Vec<Measurement>,
    pub truths: Vec<Truth>,
    pub commands: Vec<Command>,
}

impl Recorded {
    pub fn from_log(log: &Log) -> Result<Recorded, LogError> {
        let hello = *log
            .decoded::<Hello>("/hello")?
            .first()
            .ok_or_else(|| LogError::Malformed("the log has no Hello".into()))?;
        Ok(Recorded {
            hello,
            measurements: log.decoded("/measurement")?,
            truths: log.decoded("/truth")?,
            commands: log.decoded("/command")?,
        })
    }
}

/// Writes the log's scenario and robot files under `dir` (keeping their relative
/// layout) and returns the scenario's path there.
pub fn extract_inputs(log: &Log, dir: &Path) -> Result<PathBuf, LogError> {
    let bad = LogError::Malformed;
    let run = log
        .run()
        .ok_or_else(|| bad("the log has no run metadata".into()))?;
    let name = run
        .get("scenario")
        .ok_or_else(|| bad("the run metadata names no scenario".into()))?;
    // Names come from the file: the scenario's must be a plain file name, the robots'
    // relative paths that stay inside `dir` (never absolute, never above it).
    if Path::new(name).components().count() != 1
        || !matches!(
            Path::new(name).components().next(),
            Some(Component::Normal(_))
        )
    {
        return Err(bad(format!(
            "the log names its scenario {name:?}: expected a plain file name; the log is \
             damaged or was not written by spacehil"
        )));
    }
    let scenario = log
        .attachment(name)
        .ok_or_else(|| bad(format!("the log has no attachment {name}")))?;
    let robots: Vec<&str> = ["robot", "gnc_robot"]
        .iter()
        .filter_map(|k| run.get(*k).map(|s| s.as_str()))
        .collect();
    let mut depth = 0;
    for r in &robots {
        let p = Path::new(r);
        if p.is_absolute() {
            return Err(bad(format!(
                "the scenario names its robot by an absolute path ({r}); replay needs paths relative to the scenario"
            )));
        }
        if !p.components().all(|c| {
            matches!(
                c,
                Component::Normal(_) | Component::ParentDir | Component::CurDir
            )
        }) || p.file_name().is_none()
        {
            return Err(bad(format!(
                "the log names its robot {r:?}: expected a relative file path"
            )));
        }
        depth = depth.max(
            p.components()
                .filter(|c| *c == Component::ParentDir)
                .count(),
        );
    }
    let mut sdir = dir.to_path_buf();
    for _ in 0..depth.max(1) {
        sdir.push("s");
    }
    std::fs::create_dir_all(&sdir).map_err(|e| LogError::io(&sdir, e))?;
    let spath = sdir.join(name);
    std::fs::write(&spath, &scenario.data).map_err(|e| LogError::io(&spath, e))?;
    for r in robots {
        let a = log
            .attachment(r)
            .ok_or_else(|| bad(format!("the log has no attachment {r}")))?;
        let p = sdir.join(r);
        if let Some(parent) = p.parent() {
            std::fs::create_dir_all(parent).map_err(|e| LogError::io(parent, e))?;
        }
        std::fs::write(&p, &a.data).map_err(|e| LogError::io(&p, e))?;
    }
    Ok(spath)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::reader::LogAttachment;
    use std::collections::BTreeMap;

    fn crafted(scenario: &str, robot: &str) -> Log {
        let mut log = Log::default();
        let mut run = BTreeMap::new();
        run.insert("scenario".to_string(), scenario.to_string());
        run.insert("robot".to_string(), robot.to_string());
        log.metadata.insert("spacehil.run".to_string(), run);
        for name in [scenario, robot] {
            log.attachments.push(LogAttachment {
                name: name.to_string(),
                media_type: "text/plain".into(),
                data: b"written by a crafted log".to_vec(),
            });
        }
        log
    }

    #[test]
    fn names_from_a_crafted_log_cannot_leave_the_scratch_folder() {
        let base = std::env::temp_dir().join(format!("spacehil-crafted-{}", std::process::id()));
        let dir = base.join("scratch");
        std::fs::create_dir_all(&dir).unwrap();
        let outside = base.join("evil.toml");
        for (scenario, robot) in [
            ("../evil.toml", "robots/r.urdf"),
            (outside.to_str().unwrap(), "robots/r.urdf"),
            ("a/b.toml", "robots/r.urdf"),
            ("s.toml", "/tmp/evil.urdf"),
        ] {
            let err = extract_inputs(&crafted(scenario, robot), &dir).unwrap_err();
            assert!(
                err.to_string().contains("expected") || err.to_string().contains("absolute path"),
                "{scenario} {robot}: {err}"
            );
        }
        assert!(!outside.exists());
        // Parent steps in a robot path stay inside: each is matched by a folder level.
        let s = extract_inputs(&crafted("s.toml", "../../robots/r.urdf"), &dir).unwrap();
        assert!(s.starts_with(&dir));
        assert!(dir.join("s/s/../../robots/r.urdf").exists());
        let _ = std::fs::remove_dir_all(&base);
    }
}
