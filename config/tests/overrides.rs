//! Scenario overrides (what a Monte Carlo run changes): exact, in place, validated.

use std::collections::BTreeMap;
use std::path::Path;

use spacehil_config::{Override, Scenario};

fn default_scenario() -> Scenario {
    Scenario::from_file(Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/motion_sync.toml"))
        .unwrap()
}

#[test]
fn overrides_are_exact_keep_the_text_and_create_missing_keys() {
    let s = default_scenario();
    let x = 0.1 + 0.2; // not a short decimal
    let mut o = BTreeMap::new();
    o.insert(
        "servicer.joint_positions.joint2".to_string(),
        Override::Float(x),
    );
    o.insert(
        "servicer.position_lvlh_m".to_string(),
        Override::Floats(vec![-4.6, 1e-17, 3.0]),
    );
    o.insert(
        "sensors.gyro.noise_std".to_string(),
        Override::Float(2.5e-5),
    );
    o.insert(
        "sensors.joint_rates.bias".to_string(),
        Override::Float(1e-6),
    );
    o.insert("run.seed".to_string(), Override::Integer(123));
    let d = s.with_overrides(&o).unwrap();
    assert_eq!(
        d.spec.servicer.joint_positions["joint2"].to_bits(),
        x.to_bits()
    );
    assert_eq!(d.spec.servicer.position_lvlh_m, [-4.6, 1e-17, 3.0]);
    assert_eq!(d.spec.sensors.gyro.noise_std, 2.5e-5);
    assert_eq!(d.spec.sensors.joint_rates.bias, 1e-6);
    assert_eq!(d.spec.run.seed, 123);
    assert!(d.text.contains("# plant step: 1 ms"), "comments kept");
    assert_eq!(d.spec.target, s.spec.target, "the rest unchanged");
    assert_eq!(d.robot_path, s.robot_path);
}

#[test]
fn an_override_that_breaks_the_scenario_is_refused_with_its_key() {
    let s = default_scenario();
    let mut o = BTreeMap::new();
    o.insert("run.duration_s".to_string(), Override::Float(-1.0));
    let e = s.with_overrides(&o).unwrap_err().to_string();
    assert!(
        e.contains("run.duration_s") && e.contains("expected"),
        "{e}"
    );
    let mut o = BTreeMap::new();
    o.insert("run.seed.x".to_string(), Override::Float(1.0));
    let e = s.with_overrides(&o).unwrap_err().to_string();
    assert!(e.contains("not a table"), "{e}");
}

#[test]
fn overrides_reach_the_entries_of_arrays_of_tables_and_inline_tables() {
    let s = Scenario::from_file(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/motion_sync_flexible.toml"),
    )
    .unwrap();
    let mut o = BTreeMap::new();
    o.insert(
        "flex[0].youngs_modulus_pa".to_string(),
        Override::Float(90e9),
    );
    o.insert(
        "flex[0].tube.outer_radius_m".to_string(),
        Override::Float(0.031),
    );
    o.insert("flex[0].damping_ratio".to_string(), Override::Float(0.07));
    let d = s.with_overrides(&o).unwrap();
    let f = &d.spec.flex[0];
    assert_eq!(f.youngs_modulus_pa, Some(90e9));
    assert_eq!(f.tube.as_ref().unwrap().outer_radius_m, 0.031);
    assert_eq!(f.tube.as_ref().unwrap().inner_radius_m, 0.0285);
    assert_eq!(f.damping_ratio, Some(0.07));
    // The comments stay.
    assert!(d.text.contains("# quasi-isotropic CFRP"));
    for (key, says) in [
        ("flex[1].damping_ratio", "`flex` has 1 entries, not 2"),
        ("disturbances[0].start_s", "no `disturbances` entries"),
        ("flex[x].damping_ratio", "expected name[index]"),
        ("flex[0].link.x", "`link` is not a table"),
    ] {
        let mut o = BTreeMap::new();
        o.insert(key.to_string(), Override::Float(1.0));
        let err = s.with_overrides(&o).unwrap_err().to_string();
        assert!(err.contains(says), "{key}: {err}");
    }
}
