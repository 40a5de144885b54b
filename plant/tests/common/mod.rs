//! Test scenarios written to a temporary folder.
#![allow(dead_code)]

use std::path::PathBuf;

use nalgebra::{Matrix3, Quaternion, UnitQuaternion, Vector3};
use spacehil_config::Scenario;
use spacehil_interface::Truth;

/// A single rigid body (1 m cube, 100 kg), for orbit checks.
pub const BODY_URDF: &str = r#"<?xml version="1.0"?>
<robot name="body">
  <link name="body">
    <inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="100"/>
      <inertia ixx="16" ixy="0" ixz="0" iyy="18" iyz="0" izz="20"/></inertial>
  </link>
</robot>
"#;

pub fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .unwrap()
        .to_path_buf()
}

pub fn tempdir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("spacehil-plant-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Writes `toml` (with `ROBOT` replaced by the robot path) and loads it.
pub fn scenario(tag: &str, robot_urdf: Option<&str>, toml: &str) -> Scenario {
    let dir = tempdir(tag);
    let robot = match robot_urdf {
        Some(text) => {
            let p = dir.join("robot.urdf");
            std::fs::write(&p, text).unwrap();
            p
        }
        None => repo().join("config/robots/servicer.urdf"),
    };
    let path = dir.join("scenario.toml");
    std::fs::write(&path, toml.replace("ROBOT", &robot.display().to_string())).unwrap();
    Scenario::from_file(&path).unwrap_or_else(|e| panic!("{e}"))
}

/// The shipped default scenario, with `edit` applied to its text.
pub fn default_scenario(tag: &str, edit: &dyn Fn(String) -> String) -> Scenario {
    let text = std::fs::read_to_string(repo().join("config/scenarios/motion_sync.toml")).unwrap();
    let text = edit(text).replace(
        "robot = \"../robots/servicer.urdf\"",
        &format!(
            "robot = \"{}\"",
            repo().join("config/robots/servicer.urdf").display()
        ),
    );
    let dir = tempdir(tag);
    let path = dir.join("scenario.toml");
    std::fs::write(&path, text).unwrap();
    Scenario::from_file(&path).unwrap_or_else(|e| panic!("{e}"))
}

/// Servicer + target linear momentum and angular momentum about O's origin, in O, for a
/// target of `target_mass` and principal inertia `target_inertia`.
pub fn total_momentum(
    tr: &Truth,
    target_mass: f64,
    target_inertia: [f64; 3],
) -> (Vector3<f64>, Vector3<f64>) {
    let q = tr.target_q_t_to_o;
    let rot = UnitQuaternion::from_quaternion(Quaternion::new(q[3], q[0], q[1], q[2]));
    let inertia = Matrix3::from_diagonal(&Vector3::from(target_inertia));
    let w = Vector3::from(tr.target_rate_t);
    let (r, v) = (
        Vector3::from(tr.target_position_o),
        Vector3::from(tr.target_velocity_o),
    );
    let p = Vector3::from(tr.linear_momentum_o) + v * target_mass;
    let l =
        Vector3::from(tr.angular_momentum_o) + rot * (inertia * w) + r.cross(&(v * target_mass));
    (p, l)
}
