//! The Foxglove scene of a robot: every URDF visual becomes a primitive on its link's
//! frame, meshes are embedded with their media type, and a mesh that cannot be read is a
//! warning (shown in the log), not a silent gap.

use std::path::Path;

use spacehil_config::Scenario;
use spacehil_recorder::scene::Scene;
use spacehil_testkit::Edit;

fn root() -> &'static Path {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/.."))
}

#[test]
fn visuals_become_primitives_and_meshes_are_embedded() {
    let dir = std::env::temp_dir().join(format!("spacehil-scene-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let stl = "solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\nendloop\nendfacet\nendsolid t\n";
    std::fs::write(dir.join("bus.stl"), stl).unwrap();
    let urdf = std::fs::read_to_string(root().join("config/robots/servicer.urdf")).unwrap();
    // The bus's visual box becomes a mesh; link1's visual cylinder a mesh that is missing.
    let urdf = urdf.replacen(
        "<visual>\n      <origin xyz=\"0 0 0\" rpy=\"0 0 0\"/>\n      <geometry><box size=\"2 2 2\"/></geometry>",
        "<visual>\n      <origin xyz=\"0 0 0\" rpy=\"0 0 0\"/>\n      <geometry><mesh filename=\"bus.stl\" scale=\"2 2 2\"/></geometry>",
        1,
    );
    let urdf = urdf.replacen(
        "<geometry><cylinder radius=\"0.07\" length=\"0.45\"/></geometry>",
        "<geometry><mesh filename=\"nowhere.stl\"/></geometry>",
        1,
    );
    assert!(urdf.contains("bus.stl") && urdf.contains("nowhere.stl"));
    std::fs::write(dir.join("robot.urdf"), urdf).unwrap();
    let text = std::fs::read_to_string(root().join("config/scenarios/motion_sync.toml"))
        .unwrap()
        .edit(
            "robot = \"../robots/servicer.urdf\"",
            "robot = \"robot.urdf\"",
        );
    let s = Scenario::from_str_at(&text, &dir.join("s.toml")).unwrap();
    let mut scene = Scene::new(&s).unwrap();
    assert_eq!(scene.warnings.len(), 1, "{:?}", scene.warnings);
    assert!(scene.warnings[0].contains("link1") && scene.warnings[0].contains("nowhere.stl"));
    let v: serde_json::Value = serde_json::from_slice(scene.scene_update(5)).unwrap();
    let entities = v["entities"].as_array().unwrap();
    let by_id = |id: &str| {
        entities
            .iter()
            .find(|e| e["id"] == id)
            .unwrap_or_else(|| panic!("{id}"))
    };
    let bus = by_id("link/base_link");
    let model = &bus["models"][0];
    assert_eq!(model["media_type"], "model/stl");
    assert_eq!(model["scale"]["x"], 2.0);
    assert!(bus["cubes"].as_array().unwrap().is_empty());
    let data = model["data"].as_str().unwrap();
    assert_eq!(data.len(), stl.len().div_ceil(3) * 4, "base64 of the file");
    assert!(
        entities.iter().all(|e| e["id"] != "link/link1"),
        "no primitive for the missing mesh"
    );
    let link2 = by_id("link/link2");
    let c = &link2["cylinders"][0]["size"];
    assert_eq!(
        (c["x"].as_f64(), c["z"].as_f64()),
        (Some(0.13), Some(0.42)),
        "diameter, length"
    );
    assert_eq!(by_id("target")["cylinders"][0]["size"]["z"], 3.0);
    assert_eq!(bus["timestamp"]["nsec"], 5);
    let _ = std::fs::remove_dir_all(&dir);
}
