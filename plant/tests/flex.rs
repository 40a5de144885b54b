//! Flexible links in the plant: statics under a tip load through the whole integrator,
//! energy with damping off, generalized-alpha against RK4, determinism, and the refusal
//! of RK4 where it cannot carry the beam modes.

mod common;

use spacehil_interface::Command;
use spacehil_plant::Plant;
use spacehil_testkit::Edit;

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

/// The `[[flex]]` table of the link "beam": 8 elements of the aluminium tube.
fn beam() -> String {
    format!(
        r#"[[flex]]
link = "beam"
elements = 8
youngs_modulus_pa = {E:e}
shear_modulus_pa = {G:e}
density_kg_m3 = 2700.0
tube = {{ outer_radius_m = {R_O}, inner_radius_m = {R_I} }}
"#
    )
}

fn cantilever(tag: &str, extra: &str) -> spacehil_config::Scenario {
    let beam = beam();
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

{beam}{extra}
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
    let text = std::fs::read_to_string(&s.path).unwrap().edit(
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
        .edit("dynamics = true", "dynamics = false")
        .edit("damping_ratio = 0.05 ", "damping_ratio = 0.0 ")
        .edit(
            "dt_ns = 1_000_000",
            &format!("dt_ns = {dt_ns}\nintegrator = \"{integrator}\"\nrho_infinity = 1.0"),
        )
        .edit(
            "[servicer.joint_positions]",
            "[servicer.joint_rates]\njoint1 = 5.0\njoint2 = -5.0\njoint4 = 5.0\njoint5 = 10.0\n\
             joint7 = 5.0\n\n[servicer.joint_positions]",
        )
        .edit(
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
    let text = std::fs::read_to_string(&s.path).unwrap().edit(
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
        .edit("link = \"beam\"", "link = \"forearm\"");
    std::fs::write(&s.path, text).unwrap();
    let s = spacehil_config::Scenario::from_file(&s.path).unwrap();
    let err = Plant::new(&s).err().expect("refused").to_string();
    assert!(err.contains("key `flex[0].link`"), "{err}");
    assert!(
        err.contains("no link \"forearm\"; the robot's links are base, beam, tip"),
        "{err}"
    );
}

/// A 2 m tube on a free 50 kg base, a 0.1 m sphere of 0.5 kg at its tip.
const STRIKER_URDF: &str = r#"<?xml version="1.0"?>
<robot name="striker">
  <link name="base"><inertial><mass value="50"/><inertia ixx="5" iyy="5" izz="5" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="clamp" type="fixed"><parent link="base"/><child link="beam"/><origin xyz="0 0 0" rpy="0 0 0"/></joint>
  <link name="beam"><inertial><mass value="1"/><inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="tip_joint" type="fixed"><parent link="beam"/><child link="tip"/><origin xyz="0 0 2" rpy="0 0 0"/></joint>
  <link name="tip">
    <inertial><mass value="0.5"/><inertia ixx="2e-3" iyy="2e-3" izz="2e-3" ixy="0" ixz="0" iyz="0"/></inertial>
    <collision><geometry><sphere radius="0.1"/></geometry></collision>
  </link>
</robot>
"#;
const STRUCK_MASS: f64 = 100.0;
const STRUCK_INERTIA: [f64; 3] = [120.0, 90.0, 50.0];

/// The striker turned over (the tube pointing down, -z in O) above the end face (z = 1.5)
/// of a free 100 kg target, its sphere 2 cm off it and off the axis, moving down at
/// 0.1 m/s and turning; undamped beam, elastic frictionless contact (`law`), `integrator`
/// at `dt_ns` with `substeps` while contact is near.
fn striker(tag: &str, integrator: &str, dt_ns: u64, substeps: u32, law: &str) -> Plant {
    let beam = beam();
    let toml = format!(
        r#"
[run]
robot = "ROBOT"
dt_ns = {dt_ns}
control_period_ns = 10_000_000
duration_s = 1.0
integrator = "{integrator}"
rho_infinity = 1.0

[orbit]
perigee_altitude_m = 500_000.0
dynamics = false

[servicer]
position_lvlh_m = [0.3, 0.2, 3.62]
velocity_lvlh_m_s = [0.0, 0.0, -0.1]
attitude_lvlh_rpy_deg = [180.0, 0.0, 0.0]
angular_velocity_body_deg_s = [1.0, -0.5, 2.0]

[target]
radius_m = 1.0
length_m = 3.0
mass_kg = {STRUCK_MASS:?}
inertia_kg_m2 = {STRUCK_INERTIA:?}
angular_velocity_body_deg_s = [0.2, 0.1, -0.3]
[target.capture]
position_m = [0.0, 0.0, 1.5]

{beam}damping_ratio = 0.0

[contact]
substeps = {substeps}
law = {law}
"#
    );
    Plant::new(&common::scenario(tag, Some(STRIKER_URDF), &toml)).unwrap_or_else(|e| panic!("{e}"))
}

/// Kinetic energy of the target [J].
fn struck_energy(plant: &Plant) -> f64 {
    let tr = plant.truth();
    let (v, w) = (tr.target_velocity_o, tr.target_rate_t);
    (0..3)
        .map(|i| 0.5 * STRUCK_MASS * v[i] * v[i] + 0.5 * STRUCK_INERTIA[i] * w[i] * w[i])
        .sum()
}

/// What one strike did, over 0.5 s (contact at about 0.2 s, for a few ms).
struct Strike {
    /// Largest relative change of the total linear and angular momentum.
    momentum: f64,
    angular_momentum: f64,
    /// Relative change of the total energy from before the impact to after it.
    energy: f64,
    /// The target's velocity at the end [m/s], and the beam's elastic energy [J].
    target_velocity: [f64; 3],
    beam_energy: f64,
    /// The servicer's contact impulse against the target's momentum gained (relative).
    impulse_mismatch: f64,
}

fn strike(mut plant: Plant) -> Strike {
    let cmd = Command::zero(0, 0);
    let total = |p: &Plant| common::total_momentum(p.truth(), STRUCK_MASS, STRUCK_INERTIA);
    let (p0, l0) = total(&plant);
    let p_target0 = nalgebra::Vector3::from(plant.truth().target_velocity_o) * STRUCK_MASS;
    let e0 = plant.state_energy() + struck_energy(&plant);
    let (mut dp, mut dl) = (0.0f64, 0.0f64);
    // The truth names the robot's links (the interface's), not the beam's segments.
    let tip = plant.robot().link_id("tip").unwrap().0 as u32;
    assert_ne!(
        Some(tip as usize),
        plant.model().link_id("tip").map(|l| l.0)
    );
    let mut touched = false;
    for _ in 0..50 {
        plant.step(&cmd);
        let tr = plant.truth();
        for i in 0..tr.n_contacts as usize {
            assert_eq!(tr.contact_body_a[i], tip, "the sphere's link in the truth");
            touched = true;
        }
        let (p, l) = total(&plant);
        dp = dp.max((p - p0).norm() / p0.norm());
        dl = dl.max((l - l0).norm() / l0.norm());
    }
    let st = &plant.contact().unwrap().stats()[0];
    assert_eq!(st.begins, 1, "one strike");
    assert!(touched, "the truth shows the contact");
    let newton = plant.integrator_stats();
    assert_eq!(
        newton.unconverged, 0,
        "every Newton loop converged: {newton:?}"
    );
    assert_eq!(plant.truth().n_contacts, 0, "separated");
    let e1 = plant.state_energy() + struck_energy(&plant);
    let tr = plant.truth();
    let gained = nalgebra::Vector3::from(tr.target_velocity_o) * STRUCK_MASS - p_target0;
    let (impulse, _) = plant.contact_impulse();
    Strike {
        momentum: dp,
        angular_momentum: dl,
        energy: (e1 / e0 - 1.0).abs(),
        target_velocity: tr.target_velocity_o,
        beam_energy: tr.flex_elastic_energy_j[0],
        impulse_mismatch: (impulse + gained).norm() / gained.norm(),
    }
}

const ELASTIC: &str = "{ restitution = 1.0, friction_static = 0.0, friction_dynamic = 0.0 }";

#[test]
fn a_flexible_arm_striking_the_target_conserves_momentum_and_energy() {
    // Generalized-alpha without numerical damping (the trapezoidal rule) with the target
    // and the contact in the implicit system: 1 ms steps (100 us while touching), then
    // both halved. A second-order method conserves neither momentum nor energy exactly on
    // a nonlinear system: their errors fall with the square of the step.
    let coarse = strike(striker(
        "strike-1ms",
        "generalized_alpha",
        1_000_000,
        10,
        ELASTIC,
    ));
    let fine = strike(striker(
        "strike-05ms",
        "generalized_alpha",
        500_000,
        10,
        ELASTIC,
    ));
    for (name, s) in [("1 ms (100 us)", &coarse), ("0.5 ms (50 us)", &fine)] {
        println!(
            "strike at {name}: |dP|/|P| {:.2e}, |dL|/|L| {:.2e}, |dE|/E {:.2e}; target pushed to {:.4e} m/s; beam rings with {:.3e} J; impulse vs target momentum {:.1e}",
            s.momentum,
            s.angular_momentum,
            s.energy,
            nalgebra::Vector3::from(s.target_velocity).norm(),
            s.beam_energy,
            s.impulse_mismatch
        );
    }
    assert!(
        fine.target_velocity[2].abs() > 1e-3,
        "the target was pushed"
    );
    assert!(fine.beam_energy > 1e-6, "the strike set the beam ringing");
    for (what, c, f) in [
        ("energy", coarse.energy, fine.energy),
        ("momentum", coarse.momentum, fine.momentum),
        (
            "angular momentum",
            coarse.angular_momentum,
            fine.angular_momentum,
        ),
    ] {
        assert!(c / f > 3.0, "{what}: not second order: {c:e} -> {f:e}");
        assert!(f < 1e-8, "{what}: {f:e}");
    }
    // The servicer's impulse is the target's momentum change to the Newton tolerance.
    assert!(fine.impulse_mismatch < 1e-9, "{}", fine.impulse_mismatch);
}

#[test]
fn a_flexible_arm_striking_the_target_agrees_with_rk4() {
    // RK4 at 10 us (1 us while touching) resolves every beam mode and the contact;
    // generalized-alpha at 1 ms and finer, sub-stepped 10 times while touching. The
    // target's velocity after a lossy strike converges at second order without friction;
    // with it at first order: the bristles move between sub-steps (a return map, like
    // plasticity's), for either integrator.
    let error = |law: &str, tag: &str, dt_ns: u64, reference: &[f64; 3]| {
        let s = strike(striker(tag, "generalized_alpha", dt_ns, 10, law));
        let (a, b) = (
            nalgebra::Vector3::from(s.target_velocity),
            nalgebra::Vector3::from(*reference),
        );
        (a - b).norm() / b.norm()
    };
    // (case, law, the finer step, the least error ratio, the bound on the finer's error)
    let cases = [
        (
            "frictionless",
            "{ restitution = 0.6, friction_static = 0.0, friction_dynamic = 0.0 }",
            500_000,
            3.0,
            1e-6,
        ),
        // First order, irregularly (stick and slip change hands): 4x the steps for 2x.
        (
            "with friction",
            "{ restitution = 0.6, friction_static = 0.4, friction_dynamic = 0.3 }",
            250_000,
            2.0,
            1e-5,
        ),
    ];
    for (name, law, fine_ns, least, bound) in cases {
        let tag = |t: &str| format!("strike-{}-{t}", name.replace(' ', "-"));
        let reference = strike(striker(&tag("rk4"), "rk4", 10_000, 10, law)).target_velocity;
        let e1 = error(law, &tag("coarse"), 1_000_000, &reference);
        let e2 = error(law, &tag("fine"), fine_ns, &reference);
        println!(
            "{name}: target velocity after the strike against RK4: 1 ms steps (100 us touching) {e1:.2e}, {} ms ({} us) {e2:.2e}",
            fine_ns as f64 * 1e-6,
            fine_ns / 10_000
        );
        assert!(
            e1 / e2 > least,
            "{name}: converges too slowly: {e1:e} -> {e2:e}"
        );
        assert!(e2 < bound, "{name}: {e2:e}");
    }
}
