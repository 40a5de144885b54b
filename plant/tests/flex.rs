//! Flexible links in the plant: statics under a tip load through the whole integrator,
//! energy with damping off, generalized-alpha against RK4, determinism, and the refusal
//! of RK4 where it cannot carry the beam modes.

mod common;

use spacehil_interface::Command;
use spacehil_plant::Plant;

/// A 2 m aluminium tube cantilevered on a base that does not move (1e12 kg).
const CANTILEVER_URDF: &str = r#"<?xml version="1.0"?>
<robot name="cantilever">
  <link name="base"><inertial><mass value="1e12"/><inertia ixx="1e12" iyy="1e12" izz="1e12" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="clamp" type="fixed"><parent link="base"/><child link="beam"/><origin xyz="0 0 0" rpy="0 0 0"/></joint>
  <link name="beam"><inertial><mass value="1"/><inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="tip_joint" type="fixed"><parent link="beam"/><child link="tip"/><origin xyz="0 0 2" rpy="0 0 0"/></joint>
  <link name="tip"/>
</robot>
"#;
const E: f64 = 70e9;
const G: f64 = 26e9;
const R_O: f64 = 0.03;
const R_I: f64 = 0.027;
const L: f64 = 2.0;

fn cantilever(tag: &str, extra: &str) -> spacehil_config::Scenario {
    let toml = format!(
        r#"
[run]
robot = "ROBOT"
dt_ns = 1_000_000
control_period_ns = 10_000_000
duration_s = 10.0

[orbit]
perigee_altitude_m = 500_000.0
eccentricity = 0.0
true_anomaly_deg = 0.0
dynamics = false

[servicer]
position_lvlh_m = [-10.0, 0.0, 0.0]

[target]
radius_m = 1.0
length_m = 3.0
mass_kg = 1000.0
[target.capture]
position_m = [0.0, 0.0, 1.5]

[[flex]]
link = "beam"
elements = 8
youngs_modulus_pa = {E:e}
shear_modulus_pa = {G:e}
density_kg_m3 = 2700.0
tube = {{ outer_radius_m = {R_O}, inner_radius_m = {R_I} }}
{extra}
"#
    );
    common::scenario(tag, Some(CANTILEVER_URDF), &toml)
}

fn second_moment() -> f64 {
    std::f64::consts::FRAC_PI_4 * (R_O.powi(4) - R_I.powi(4))
}

/// Runs `ticks` control periods with no command; returns the plant.
fn settle(s: &spacehil_config::Scenario, ticks: u64) -> Plant {
    let mut plant = Plant::new(s).unwrap_or_else(|e| panic!("{e}"));
    let mut cmd = Command::zero(0, 0);
    for _ in 0..ticks {
        cmd.header.tick = plant.tick();
        plant.step(&cmd);
    }
    plant
}

#[test]
fn a_tip_load_settles_to_the_static_deflection_and_a_tip_torque_to_the_twist() {
    let n = 8.0;
    // Heavily damped (Kelvin-Voigt 2 ms), so 5 s settle every mode.
    let load = |force: &str, torque: &str| {
        format!(
            "kelvin_voigt_s = 2e-3\n\n[[disturbances]]\nlink = \"tip\"\nframe = \"inertial\"\n\
             force_n = {force}\ntorque_nm = {torque}\n"
        )
    };
    let p = 20.0;
    let plant = settle(
        &cantilever(
            "static",
            &load(&format!("[{p}, 0.0, 0.0]"), "[0.0, 0.0, 0.0]"),
        ),
        500,
    );
    let tr = plant.truth();
    let exact = p * L.powi(3) / (3.0 * E * second_moment());
    let discrete = exact * (1.0 - 1.0 / (4.0 * n * n));
    let d = tr.flex_tip_deflection_m[0];
    println!("tip deflection {d:.9e} m; P L^3/3EI {exact:.9e} m; discrete {discrete:.9e} m");
    assert!((d / exact - 1.0).abs() < 0.01, "{d} vs {exact}");
    // Small deflection (~1e-3 L): the geometric nonlinearity is below 1e-5.
    assert!((d / discrete - 1.0).abs() < 1e-5, "{d} vs {discrete}");
    assert!(tr.flex_tip_deflection_m[1].abs() < 1e-9 * exact);
    assert!(tr.flex_elastic_energy_j[0] > 0.0);
    assert_eq!((tr.n_flex_links, tr.n_elastic), (1, 24));

    let t = 10.0;
    let plant = settle(
        &cantilever(
            "twist",
            &load("[0.0, 0.0, 0.0]", &format!("[0.0, 0.0, {t}]")),
        ),
        500,
    );
    let twist = plant.truth().flex_tip_rotation_rad[2];
    let exact = t * L / (G * 2.0 * second_moment());
    println!("tip twist {twist:.9e} rad; T L/GJ {exact:.9e} rad");
    assert!((twist / exact - 1.0).abs() < 1e-6, "{twist} vs {exact}");
}

/// The cantilever without damping, to be plucked.
fn undamped(tag: &str, integrator: &str, dt_ns: u64) -> spacehil_config::Scenario {
    let s = cantilever(tag, "damping_ratio = 0.0\n");
    let text = std::fs::read_to_string(&s.path).unwrap().replace(
        "dt_ns = 1_000_000",
        &format!("dt_ns = {dt_ns}\nintegrator = \"{integrator}\"\nrho_infinity = 1.0"),
    );
    std::fs::write(&s.path, text).unwrap();
    spacehil_config::Scenario::from_file(&s.path).unwrap()
}

/// The plant with every elastic coordinate given a rate (a smooth start: the beam swings
/// and twists in every mode, the first ones most).
fn plucked(s: &spacehil_config::Scenario) -> Plant {
    let mut plant = Plant::new(s).unwrap();
    let mut state = plant.state().clone();
    let n = plant.elastic_joints().len() as f64;
    for (i, e) in plant.elastic_joints().iter().enumerate() {
        let shape = (1.0 - i as f64 / n) * (1.0 + 0.3 * e.joint.0 as f64 % 3.0);
        state.u.joints_mut()[e.joint.0] = 0.02 * shape;
    }
    plant.set_state(&state);
    plant
}

/// Largest relative change of kinetic + elastic energy over 0.5 s.
fn energy_drift(s: &spacehil_config::Scenario) -> f64 {
    let mut plant = plucked(s);
    let mut cmd = Command::zero(0, 0);
    let e0 = plant.state_energy();
    assert!(e0 > 1e-4, "the pluck put energy in: {e0}");
    let mut worst: f64 = 0.0;
    for _ in 0..50 {
        cmd.header.tick = plant.tick();
        plant.step(&cmd);
        worst = worst.max((plant.state_energy() / e0 - 1.0).abs());
    }
    worst
}

#[test]
fn energy_is_conserved_with_damping_off() {
    // The cantilever (linear, constant mass matrix): RK4 at a step that resolves every
    // beam mode, and generalized-alpha without numerical damping (the trapezoidal rule,
    // which conserves a linear system's energy exactly) at the run's step.
    let rk4 = energy_drift(&undamped("e-rk4", "rk4", 10_000));
    let ga = energy_drift(&undamped("e-ga", "generalized_alpha", 1_000_000));
    println!("cantilever: energy drift RK4 at 10 us {rk4:.3e}, generalized-alpha at 1 ms {ga:.3e}");
    assert!(rk4 < 1e-11, "{rk4}");
    assert!(ga < 1e-11, "{ga}");

    // The free-floating servicer with its flexible forearm, every joint moving (nonlinear).
    let arm = |tag: &str, integrator: &str, dt_ns: u64| {
        let text = std::fs::read_to_string(
            common::repo().join("config/scenarios/motion_sync_flexible.toml"),
        )
        .unwrap()
        .replace("dynamics = true", "dynamics = false")
        .replace("damping_ratio = 0.05 ", "damping_ratio = 0.0 ")
        .replace(
            "dt_ns = 1_000_000",
            &format!("dt_ns = {dt_ns}\nintegrator = \"{integrator}\"\nrho_infinity = 1.0"),
        )
        .replace(
            "[servicer.joint_positions]",
            "[servicer.joint_rates]\njoint1 = 5.0\njoint2 = -5.0\njoint4 = 5.0\njoint5 = 10.0\n\
             joint7 = 5.0\n\n[servicer.joint_positions]",
        )
        .replace(
            "robot = \"../robots/servicer.urdf\"",
            &format!(
                "robot = \"{}\"",
                common::repo().join("config/robots/servicer.urdf").display()
            ),
        );
        let dir = common::tempdir(tag);
        std::fs::write(dir.join("s.toml"), text).unwrap();
        let s = spacehil_config::Scenario::from_file(dir.join("s.toml")).unwrap();
        let mut plant = Plant::new(&s).unwrap();
        let mut cmd = Command::zero(0, 7);
        let e0 = plant.state_energy();
        let mut worst: f64 = 0.0;
        for _ in 0..20 {
            cmd.header.tick = plant.tick();
            plant.step(&cmd);
            worst = worst.max((plant.state_energy() / e0 - 1.0).abs());
        }
        worst
    };
    let rk4 = arm("a-rk4", "rk4", 10_000);
    let (ga1, ga2) = (
        arm("a-ga1", "generalized_alpha", 1_000_000),
        arm("a-ga2", "generalized_alpha", 100_000),
    );
    println!("arm: energy drift RK4 at 10 us {rk4:.3e}; generalized-alpha 1 ms {ga1:.3e}, 100 us {ga2:.3e}");
    assert!(rk4 < 1e-11, "{rk4}");
    assert!(ga1 < 1e-7, "{ga1}");
    assert!(ga1 / ga2 > 30.0, "not second order: {ga1} -> {ga2}");
}

#[test]
fn generalized_alpha_converges_to_rk4_at_second_order() {
    // The tip's motion over 0.3 s after the pluck, against RK4 at 10 us.
    let run = |s: &spacehil_config::Scenario| -> Vec<f64> {
        let mut plant = plucked(s);
        let mut cmd = Command::zero(0, 0);
        (0..30)
            .map(|_| {
                cmd.header.tick = plant.tick();
                plant.step(&cmd);
                plant.truth().flex_tip_deflection_m[0]
            })
            .collect()
    };
    let reference = run(&undamped("c-rk4", "rk4", 10_000));
    let peak = reference.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    let error = |dt_ns: u64| {
        let ga = run(&undamped(
            &format!("c-ga{dt_ns}"),
            "generalized_alpha",
            dt_ns,
        ));
        reference
            .iter()
            .zip(&ga)
            .fold(0.0_f64, |m, (a, b)| m.max((a - b).abs()))
            / peak
    };
    let (e1, e2) = (error(1_000_000), error(100_000));
    println!("tip deflection error against RK4 (of the peak {peak:.3e} m): 1 ms {e1:.3e}, 100 us {e2:.3e}");
    assert!(e1 / e2 > 30.0, "not second order: {e1} -> {e2}");
    assert!(e2 < 1e-3, "{e2}");
}

#[test]
fn flexible_runs_are_deterministic() {
    let s = common::default_scenario("flexdet", &|t| t);
    let text =
        std::fs::read_to_string(common::repo().join("config/scenarios/motion_sync_flexible.toml"))
            .unwrap();
    let start = text.find("[[flex]]").unwrap();
    let end = start + text[start..].find("\n[montecarlo]").unwrap();
    let flex = text[start..end].to_string();
    let rigid = std::fs::read_to_string(&s.path).unwrap();
    std::fs::write(&s.path, format!("{rigid}\n{flex}")).unwrap();
    let s = spacehil_config::Scenario::from_file(&s.path).unwrap();
    let run = || {
        let mut plant = Plant::new(&s).unwrap();
        let mut cmd = Command::zero(0, 7);
        let mut bytes = Vec::new();
        for k in 0..100 {
            cmd.header.tick = plant.tick();
            cmd.joint_effort[3] = (k as f64 * 0.1).sin();
            cmd.joint_effort[4] = 0.5 * (k as f64 * 0.05).cos();
            plant.step(&cmd);
            bytes.extend_from_slice(spacehil_interface::bytes_of(plant.truth()));
            bytes.extend_from_slice(spacehil_interface::bytes_of(plant.measurement()));
        }
        (bytes, plant.integrator_stats())
    };
    let (a, stats) = run();
    let (b, _) = run();
    assert!(a == b, "two runs differ");
    assert!(stats.steps == 1000 && stats.unconverged == 0, "{stats:?}");
    println!(
        "Newton iterations per step: {:.2}",
        stats.iterations as f64 / stats.steps as f64
    );
}

#[test]
fn rk4_is_refused_where_it_cannot_carry_the_beam() {
    let s = cantilever("rk4-refused", "");
    let text = std::fs::read_to_string(&s.path).unwrap().replace(
        "dt_ns = 1_000_000",
        "dt_ns = 1_000_000\nintegrator = \"rk4\"",
    );
    std::fs::write(&s.path, text).unwrap();
    let s = spacehil_config::Scenario::from_file(&s.path).unwrap();
    let err = Plant::new(&s).err().expect("refused").to_string();
    assert!(err.contains("key `run.integrator`"), "{err}");
    assert!(
        err.contains("expected integrator = \"generalized_alpha\" or run.dt_ns <="),
        "{err}"
    );
}

#[test]
fn a_flexible_link_that_is_not_in_the_robot_is_named() {
    let s = cantilever("nolink", "");
    let text = std::fs::read_to_string(&s.path)
        .unwrap()
        .replace("link = \"beam\"", "link = \"forearm\"");
    std::fs::write(&s.path, text).unwrap();
    let s = spacehil_config::Scenario::from_file(&s.path).unwrap();
    let err = Plant::new(&s).err().expect("refused").to_string();
    assert!(err.contains("key `flex[0].link`"), "{err}");
    assert!(
        err.contains("no link \"forearm\"; the robot's links are base, beam, tip"),
        "{err}"
    );
}
