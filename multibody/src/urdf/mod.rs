//! URDF -> [`Model`]: parsing (urdf-rs), validation with errors that name the element and
//! its line, depth-first numbering, and merging of fixed links into bodies.

use std::collections::HashMap;
use std::path::Path;

use nalgebra::{Matrix3, Rotation3};
use quick_xml::events::Event;

use crate::error::{ModelError, ModelErrorKind as K, Subject};
use crate::model::Model;

mod check;
mod to_model;
mod tree;

pub(crate) use to_model::build;

/// Where each `<link>` / `<joint>` element starts, and which children it has.
#[derive(Default)]
pub(crate) struct ElementInfo {
    pub(crate) line: usize,
    pub(crate) has_inertial: bool,
    pub(crate) has_limit: bool,
    pub(crate) has_mimic: bool,
    /// A joint's `<dynamics armature="...">` as written (spacehil's extension of URDF).
    pub(crate) armature: Option<String>,
}

#[derive(Default)]
pub(crate) struct Scan {
    pub(crate) links: HashMap<String, ElementInfo>,
    pub(crate) joints: HashMap<String, ElementInfo>,
    /// Every element under `<robot>`, in document order: line and byte range.
    pub(crate) elements: Vec<(usize, std::ops::Range<usize>)>,
    /// The line of `<robot>`.
    pub(crate) robot_line: usize,
}

fn line_of(text: &str, byte: usize) -> usize {
    text.as_bytes()[..byte.min(text.len())]
        .iter()
        .filter(|&&b| b == b'\n')
        .count()
        + 1
}

/// A first pass with quick-xml: well-formedness (with the line of the first error) and
/// the line of every link and joint, which urdf-rs does not report.
fn scan(text: &str) -> Result<Scan, ModelError> {
    let mut reader = quick_xml::Reader::from_str(text);
    let mut out = Scan::default();
    // (is_link, name) of the open top-level link/joint element
    let mut current: Option<(bool, String)> = None;
    let mut depth = 0usize;
    let mut element_start: Option<(usize, usize)> = None;
    loop {
        let pos = reader.buffer_position() as usize;
        let ev = reader.read_event().map_err(|e| {
            let at = reader.error_position() as usize;
            ModelError::new(K::Xml, Subject::Robot, format!("malformed XML: {e}"))
                .at_line(Some(line_of(text, at)))
        })?;
        let (start, empty) = match &ev {
            Event::Start(s) => (Some(s.clone()), false),
            Event::Empty(s) => (Some(s.clone()), true),
            Event::End(_) => {
                depth = depth.saturating_sub(1);
                if depth == 1 {
                    current = None;
                    if let Some((line, start)) = element_start.take() {
                        out.elements
                            .push((line, start..reader.buffer_position() as usize));
                    }
                }
                continue;
            }
            Event::Eof => break,
            _ => continue,
        };
        let s = start.expect("start event");
        let tag = String::from_utf8_lossy(s.local_name().as_ref()).to_string();
        if depth == 0 && tag == "robot" {
            out.robot_line = line_of(text, pos);
        }
        if depth == 1 {
            let line = line_of(text, pos);
            if empty {
                out.elements
                    .push((line, pos..reader.buffer_position() as usize));
            } else {
                element_start = Some((line, pos));
            }
        }
        if depth == 1 && (tag == "link" || tag == "joint") {
            let name = s
                .try_get_attribute("name")
                .ok()
                .flatten()
                .map(|a| String::from_utf8_lossy(&a.value).to_string())
                .unwrap_or_default();
            let info = ElementInfo {
                line: line_of(text, pos),
                ..Default::default()
            };
            let is_link = tag == "link";
            let map = if is_link {
                &mut out.links
            } else {
                &mut out.joints
            };
            if map.contains_key(&name) {
                let subject = if is_link {
                    Subject::Link(name.clone())
                } else {
                    Subject::Joint(name.clone())
                };
                let first = map[&name].line;
                return Err(ModelError::new(
                    K::DuplicateName,
                    subject,
                    format!("the name is used twice (first on line {first}); names must be unique"),
                )
                .at_line(Some(info.line)));
            }
            map.insert(name.clone(), info);
            if !empty {
                current = Some((is_link, name));
            }
        } else if depth == 2 {
            if let Some((is_link, name)) = &current {
                let map = if *is_link {
                    &mut out.links
                } else {
                    &mut out.joints
                };
                let info = map.get_mut(name).expect("scanned element");
                match tag.as_str() {
                    "inertial" => info.has_inertial = true,
                    "limit" => info.has_limit = true,
                    "mimic" => info.has_mimic = true,
                    "dynamics" => {
                        info.armature = s
                            .try_get_attribute("armature")
                            .ok()
                            .flatten()
                            .map(|a| String::from_utf8_lossy(&a.value).to_string());
                    }
                    _ => {}
                }
            }
        }
        if !empty {
            depth += 1;
        }
    }
    Ok(out)
}

pub(super) fn rpy_to_matrix(rpy: &[f64; 3]) -> Matrix3<f64> {
    Rotation3::from_euler_angles(rpy[0], rpy[1], rpy[2]).into_inner()
}

pub(super) fn finite3(v: &[f64; 3]) -> bool {
    v.iter().all(|x| x.is_finite())
}

/// Largest link offset and angle a URDF may give [m, rad]: beyond them f64 cannot resolve
/// a manipulator's geometry (a 1e15 m offset leaves no digits for millimetres).
pub(super) const MAX_OFFSET_M: f64 = 1e4;
pub(super) const MAX_ANGLE_RAD: f64 = 1e4;
/// Largest mass [kg] and inertia component [kg m^2] (a 1e12 kg "ground" is a common
/// modelling device; f64 still resolves a 1 kg link against it).
pub(super) const MAX_MASS_KG: f64 = 1e15;
pub(super) const MAX_INERTIA: f64 = 1e18;

pub(super) fn within(v: &[f64], bound: f64) -> bool {
    v.iter().all(|x| x.abs() <= bound)
}

impl Model {
    /// Reads and validates a URDF file.
    pub fn from_urdf_file(path: impl AsRef<Path>) -> Result<Model, ModelError> {
        let path = path.as_ref();
        let text = read_file(path)?;
        Self::from_urdf_str(&text).map_err(|e| e.in_file(&path.display().to_string()))
    }

    /// Parses and validates URDF text.
    pub fn from_urdf_str(text: &str) -> Result<Model, ModelError> {
        let (robot, scan) = parse(text)?;
        build(&robot, &scan)
    }
}

/// Reads a URDF file's text (errors name the file).
pub(crate) fn read_file(path: &Path) -> Result<String, ModelError> {
    std::fs::read_to_string(path).map_err(|e| {
        ModelError::new(
            K::FileMissing,
            Subject::Robot,
            format!("cannot read the URDF file: {e}"),
        )
        .in_file(&path.display().to_string())
    })
}

/// Parses URDF text into urdf-rs's robot and the element lines.
pub(crate) fn parse(text: &str) -> Result<(urdf_rs::Robot, Scan), ModelError> {
    let scan = scan(text)?;
    let robot = urdf_rs::read_from_string(text).map_err(|e| {
        ModelError::new(K::Xml, Subject::Robot, format!("not a valid URDF: {e}"))
            .at_line(Some(failing_line(text, &scan)))
    })?;
    Ok((robot, scan))
}

/// The line of the element urdf-rs refused (it reports none): each element under
/// `<robot>` is parsed alone, and the first that fails is the one; else `<robot>` itself.
fn failing_line(text: &str, scan: &Scan) -> usize {
    scan.elements
        .iter()
        .find(|(_, range)| {
            let probe = format!("<robot name=\"probe\">{}</robot>", &text[range.clone()]);
            urdf_rs::read_from_string(&probe).is_err()
        })
        .map(|(line, _)| *line)
        .unwrap_or(scan.robot_line.max(1))
}

pub(super) fn link_err(scan: &Scan, kind: K, name: &str, msg: impl Into<String>) -> ModelError {
    ModelError::new(kind, Subject::Link(name.to_string()), msg)
        .at_line(scan.links.get(name).map(|i| i.line))
}

pub(super) fn joint_err(scan: &Scan, kind: K, name: &str, msg: impl Into<String>) -> ModelError {
    ModelError::new(kind, Subject::Joint(name.to_string()), msg)
        .at_line(scan.joints.get(name).map(|i| i.line))
}

/// A file name that would lead out of the folder it must stay in (see [`asset_path`]).
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum AssetPathError {
    /// Absolute, or with `..`: not a path inside `dir`.
    NotInside {
        name: String,
        dir: std::path::PathBuf,
    },
    /// Inside `dir` by name, but a symbolic link on the way leads to `target`, outside.
    LinksOut {
        name: String,
        dir: std::path::PathBuf,
        target: std::path::PathBuf,
    },
}

impl std::fmt::Display for AssetPathError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            AssetPathError::NotInside { name, dir } => write!(
                f,
                "{name:?} is not a path inside {}: expected a relative path without '..' (files \
                 are read only from the folder of the file that names them, and below)",
                dir.display()
            ),
            AssetPathError::LinksOut { name, dir, target } => write!(
                f,
                "{name:?} leads out of {} (a symbolic link to {}): files are read only from \
                 the folder of the file that names them, and below",
                dir.display(),
                target.display()
            ),
        }
    }
}

impl std::error::Error for AssetPathError {}

/// The file a robot (or a scenario) names as `name`, resolved in `dir`, the folder of the
/// file that names it: a relative path (`file://` and ROS `package://NAME/` prefixes are
/// taken off) that stays inside `dir`'s tree, also through symbolic links. An absolute
/// path, `..` above `dir` or a link out of it is refused, so a file can make the recorder
/// embed, or the plant read, only what lies beside it.
pub fn asset_path(dir: &Path, name: &str) -> Result<std::path::PathBuf, AssetPathError> {
    use std::path::Component;
    let rel = name.trim_start_matches("file://");
    let rel = match rel.strip_prefix("package://") {
        Some(p) => p.split_once('/').map(|(_, r)| r).unwrap_or(p),
        None => rel,
    };
    let p = Path::new(rel);
    if p.file_name().is_none()
        || !p
            .components()
            .all(|c| matches!(c, Component::Normal(_) | Component::CurDir))
    {
        return Err(AssetPathError::NotInside {
            name: name.to_string(),
            dir: dir.to_path_buf(),
        });
    }
    let dir = if dir.as_os_str().is_empty() {
        Path::new(".")
    } else {
        dir
    };
    let full = dir.join(p);
    if let (Ok(real), Ok(root)) = (full.canonicalize(), dir.canonicalize()) {
        if !real.starts_with(&root) {
            return Err(AssetPathError::LinksOut {
                name: name.to_string(),
                dir: dir.to_path_buf(),
                target: real,
            });
        }
    }
    Ok(full)
}

#[cfg(test)]
mod tests {
    use super::asset_path;

    #[test]
    fn asset_paths_stay_in_the_folder_that_names_them() {
        let base = std::env::temp_dir().join(format!("spacehil-assets-{}", std::process::id()));
        let dir = base.join("robot");
        std::fs::create_dir_all(dir.join("meshes")).unwrap();
        std::fs::write(dir.join("meshes/a.stl"), b"solid").unwrap();
        std::fs::write(base.join("secret.stl"), b"solid").unwrap();
        std::os::unix::fs::symlink(base.join("secret.stl"), dir.join("meshes/link.stl")).unwrap();
        assert_eq!(
            asset_path(&dir, "meshes/a.stl").unwrap(),
            dir.join("meshes/a.stl")
        );
        assert_eq!(
            asset_path(&dir, "file://meshes/a.stl").unwrap(),
            dir.join("meshes/a.stl")
        );
        assert_eq!(
            asset_path(&dir, "package://robot/meshes/a.stl").unwrap(),
            dir.join("meshes/a.stl")
        );
        for bad in [
            "/etc/passwd",
            "file:///etc/passwd",
            "../secret.stl",
            "meshes/../../secret.stl",
            "meshes/link.stl",
        ] {
            assert!(asset_path(&dir, bad).is_err(), "{bad} accepted");
        }
        let _ = std::fs::remove_dir_all(&base);
    }
}
