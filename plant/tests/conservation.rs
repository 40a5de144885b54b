//! Conservation with orbital dynamics off and no actuation (100 s of the default
//! scenario): servicer momentum and energy, target energy and angular momentum.

mod common;

use nalgebra::{Matrix3, Quaternion, UnitQuaternion, Vector3};
use spacehil_interface::Command;
use spacehil_plant::Plant;
use spacehil_testkit::Edit;

fn free_default(tag: &str) -> spacehil_config::Scenario {
    common::default_scenario(tag, &free_default_text)
}

/// The default scenario's text with orbital dynamics off, joints and target moving.
fn free_default_text(t: String) -> String {
    t.edit("dynamics = true", "dynamics = false")
            .edit("base_force_max_n = 50.0", "base_force_max_n = 50.0\n")
            .edit("[servicer.joint_positions]", "[servicer.joint_rates]\njoint1 = 1.0\njoint2 = -1.0\njoint4 = 1.0\njoint7 = 1.0\n\n[servicer.joint_positions]")
            .edit("angular_velocity_body_deg_s = [0.0, 0.0, 0.0]", "angular_velocity_body_deg_s = [0.5, -0.3, 0.2]")
        .edit("mass_kg = 1000.0", "mass_kg = 1000.0\ninertia_kg_m2 = [1200.0, 900.0, 500.0]")
}

#[test]
fn momentum_and_energy_are_conserved_for_100_s() {
    conserves_for_100_s(&free_default("conserve"));
}

/// The same with a reflected rotor inertia (armature) on every joint: the energy includes
/// the rotors' spin energy; the momentum is the links' (armature adds inertia to the joint
/// coordinates only: the rotors' angular momentum reacts on nothing, as in Pinocchio).
#[test]
fn momentum_and_energy_with_armature_are_conserved_for_100_s() {
    let urdf = std::fs::read_to_string(common::repo().join("config/robots/servicer.urdf")).unwrap();
    let mut with_rotors = String::new();
    for (i, part) in urdf.split("</joint>").enumerate() {
        with_rotors.push_str(part);
        if part.contains("type=\"revolute\"") {
            with_rotors.push_str(&format!(
                "  <dynamics armature=\"{}\"/>\n  ",
                0.2 * (i + 1) as f64
            ));
        }
        with_rotors.push_str("</joint>");
    }
    let with_rotors = with_rotors.trim_end_matches("</joint>").to_string();
    let dir = common::tempdir("armature");
    let robot = dir.join("servicer_rotors.urdf");
    std::fs::write(&robot, &with_rotors).unwrap();
    let s = common::default_scenario("armature", &|t| {
        free_default_text(t).edit(
            "robot = \"../robots/servicer.urdf\"",
            &format!("robot = \"{}\"", robot.display()),
        )
    });
    let plant = Plant::new(&s).unwrap();
    let armature: Vec<f64> = plant.model().joints().iter().map(|j| j.armature).collect();
    assert_eq!(
        armature,
        (1..=7).map(|i| 0.2 * i as f64).collect::<Vec<_>>()
    );
    conserves_for_100_s(&s);
    // The same armature from the scenario's [servicer.armature] on the plain URDF: the
    // same plant, bit for bit.
    let table: String = (1..=7)
        .map(|i| format!("joint{i} = {:?}\n", 0.2 * i as f64))
        .collect();
    let from_scenario = common::default_scenario("armature-scenario", &|t| {
        free_default_text(t).edit(
            "[servicer.joint_positions]",
            &format!("[servicer.armature]\n{table}[servicer.joint_positions]"),
        )
    });
    let (mut a, mut b) = (Plant::new(&s).unwrap(), Plant::new(&from_scenario).unwrap());
    let cmd = spacehil_interface::Command::zero(0, 7);
    for _ in 0..200 {
        a.step(&cmd);
        b.step(&cmd);
    }
    let state = |p: &Plant| {
        let t = p.truth();
        (
            t.joint_position,
            t.joint_rate,
            t.base_q_b_to_o,
            t.base_rate_b,
            t.kinetic_energy,
        )
    };
    assert_eq!(
        state(&a),
        state(&b),
        "URDF and scenario armature give the same plant"
    );
}

fn conserves_for_100_s(s: &spacehil_config::Scenario) {
    let mut plant = Plant::new(s).unwrap();
    let n = plant.model().n_joints();
    let t0 = *plant.truth();
    let cmd = Command::zero(0, n);
    let ticks = (100.0 / 0.01) as usize;
    let (mut dp, mut dl, mut de): (f64, f64, f64) = (0.0, 0.0, 0.0);
    let inertia = Matrix3::from_diagonal(&Vector3::new(1200.0, 900.0, 500.0));
    let target = |tr: &spacehil_interface::Truth| {
        let w = Vector3::from(tr.target_rate_t);
        let q = tr.target_q_t_to_o;
        let r = UnitQuaternion::from_quaternion(Quaternion::new(q[3], q[0], q[1], q[2]));
        (0.5 * w.dot(&(inertia * w)), r * (inertia * w))
    };
    let (te0, tl0) = target(&t0);
    let (mut dte, mut dtl): (f64, f64) = (0.0, 0.0);
    for _ in 0..ticks {
        plant.step(&cmd);
        let tr = plant.truth();
        let p = Vector3::from(tr.linear_momentum_o) - Vector3::from(t0.linear_momentum_o);
        let l = Vector3::from(tr.angular_momentum_o) - Vector3::from(t0.angular_momentum_o);
        dp = dp.max(p.norm() / Vector3::from(t0.linear_momentum_o).norm().max(1.0));
        dl = dl.max(l.norm() / Vector3::from(t0.angular_momentum_o).norm().max(1.0));
        de = de.max((tr.kinetic_energy - t0.kinetic_energy).abs() / t0.kinetic_energy);
        let (te, tl) = target(tr);
        dte = dte.max((te - te0).abs() / te0);
        dtl = dtl.max((tl - tl0).norm() / tl0.norm());
    }
    eprintln!("100 s free: servicer P {dp:.2e}, L {dl:.2e}, KE {de:.2e}; target KE {dte:.2e}, L {dtl:.2e} (relative drift)");
    assert_eq!(plant.limit_count(), 0, "no limit was touched");
    for (what, d) in [
        ("P", dp),
        ("L", dl),
        ("KE", de),
        ("target KE", dte),
        ("target L", dtl),
    ] {
        assert!(d < 1e-9, "{what} drifts by {d:e} relative");
    }
    // The asymmetric target really tumbles (polhode motion): its body rate changes.
    let w0 = Vector3::from(t0.target_rate_t);
    let w1 = Vector3::from(plant.truth().target_rate_t);
    assert!(
        (w1 - w0).norm() > 1e-3 * w0.norm(),
        "body rate should wander: {w0} -> {w1}"
    );
}

#[test]
fn scheduled_inertial_force_changes_momentum_by_impulse() {
    let s = common::default_scenario("impulse", &|t| {
        t.edit("dynamics = true", "dynamics = false")
            + "\n[[disturbances]]\nlink = \"base_link\"\nframe = \"inertial\"\nforce_n = [3.0, -2.0, 1.0]\nstart_s = 1.0\nend_s = 3.0\n\n[[disturbances]]\nlink = \"link4\"\nframe = \"body\"\nforce_n = [0.0, 0.5, 0.0]\nstart_s = 10.0\n"
    });
    let mut plant = Plant::new(&s).unwrap();
    let n = plant.model().n_joints();
    let p0 = Vector3::from(plant.truth().linear_momentum_o);
    for _ in 0..500 {
        plant.step(&Command::zero(0, n));
    }
    let p = Vector3::from(plant.truth().linear_momentum_o);
    let expect = p0 + Vector3::new(3.0, -2.0, 1.0) * 2.0;
    assert!(
        (p - expect).norm() < 1e-9 * expect.norm(),
        "P = {p}, expected {expect}"
    );
}
