//! Actuator saturation and joint limits: clipped, counted, reported as events.

mod common;

use spacehil_interface::{Command, EventKind};
use spacehil_plant::Plant;
use spacehil_testkit::Edit;

#[test]
fn commands_beyond_the_actuators_are_saturated_and_reported() {
    let s = common::default_scenario("sat", &|t| t.edit("dynamics = true", "dynamics = false"));
    let mut plant = Plant::new(&s).unwrap();
    let n = plant.model().n_joints();
    let mut cmd = Command::zero(0, n);
    cmd.joint_effort[1] = 500.0; // URDF effort 200
    cmd.base_force_b = [80.0, 0.0, -10.0]; // limit 50 N
    cmd.base_torque_b = [0.0, -30.0, 0.0]; // limit 20 N m
    plant.step(&cmd);
    let ev = plant.events();
    let has = |k: EventKind, i: u32| ev.iter().any(|e| e.kind == k as u32 && e.index == i);
    assert!(has(EventKind::JointEffortSaturated, 1));
    assert!(has(EventKind::BaseForceSaturated, 0));
    assert!(
        !has(EventKind::BaseForceSaturated, 2),
        "-10 N is within the limit"
    );
    assert!(has(EventKind::BaseTorqueSaturated, 1));
    let tr = plant.truth();
    assert_eq!(tr.joint_effort_applied[1], 200.0);
    assert_eq!(tr.base_force_applied_b, [50.0, 0.0, -10.0]);
    assert_eq!(tr.base_torque_applied_b, [0.0, -20.0, 0.0]);
    assert_eq!(tr.limit_events, 3);
}

#[test]
fn joints_stop_at_their_position_limits() {
    let s = common::default_scenario("poslim", &|t| t.edit("dynamics = true", "dynamics = false"));
    let mut plant = Plant::new(&s).unwrap();
    let n = plant.model().n_joints();
    let mut cmd = Command::zero(0, n);
    cmd.joint_effort[6] = 2.0; // drive the wrist roll into its upper limit (2.96 rad)
    let mut worst: f64 = 0.0;
    let mut hit = false;
    for _ in 0..3000 {
        plant.step(&cmd);
        worst = worst.max(plant.state().qm[6]);
        hit |= plant
            .events()
            .iter()
            .any(|e| e.kind == EventKind::JointPositionLimit as u32 && e.index == 6);
    }
    assert!(hit, "the limit hit is reported");
    let upper = plant.model().joints()[6].limits.upper;
    assert!(worst > upper, "it reached the limit");
    assert!(
        worst < upper + 0.01,
        "penetration stays small: {}",
        worst - upper
    );
    let v_limit = plant.model().joints()[6].limits.velocity;
    assert!(plant.state().u.joints()[6].abs() <= v_limit * 1.05);
}

#[test]
fn too_stiff_limits_for_the_step_are_refused() {
    let text =
        std::fs::read_to_string(common::repo().join("config/scenarios/motion_sync.toml")).unwrap();
    let text = text.edit(
        "joint_velocity = true",
        "joint_velocity = true\nvelocity_damping = 500.0",
    );
    let s = common::default_scenario("stiff", &|_| text.clone());
    let err = Plant::new(&s).err().expect("refused").to_string();
    assert!(
        err.contains("key `limits.velocity_damping`") && err.contains("too stiff"),
        "{err}"
    );
    let line = text
        .lines()
        .position(|l| l.starts_with("velocity_damping"))
        .unwrap()
        + 1;
    assert!(err.contains(&format!(":{line}: ")), "{err}");
}

#[test]
fn names_the_scenario_does_not_match_are_refused_with_their_line() {
    for (edit, key) in [
        (
            "joint2 = 30.0",
            (
                "joint_two = 30.0",
                "key `servicer.joint_positions.joint_two`: no joint of that name",
            ),
        ),
        (
            "end_effector = \"ee_link\"",
            (
                "end_effector = \"hand\"",
                "key `servicer.end_effector`: no link \"hand\"",
            ),
        ),
    ] {
        let text =
            std::fs::read_to_string(common::repo().join("config/scenarios/motion_sync.toml"))
                .unwrap();
        let text = text.edit(edit, key.0);
        let line = text.lines().position(|l| l.starts_with(key.0)).unwrap() + 1;
        let s = common::default_scenario("names", &|_| text.clone());
        let err = Plant::new(&s).err().expect("refused").to_string();
        assert!(err.contains(key.1), "{err}");
        assert!(err.contains(&format!(":{line}: ")), "line {line}: {err}");
    }
    let s = common::default_scenario("dist", &|t| {
        t + "\n[[disturbances]]\nlink = \"link9\"\nframe = \"body\"\n"
    });
    let err = Plant::new(&s).err().expect("refused").to_string();
    assert!(
        err.contains("key `disturbances[0].link`: no link \"link9\""),
        "{err}"
    );
}
