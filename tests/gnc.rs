//! The GNC in closed loop with the plant (in-process): the control law's analytic response,
//! convergence from several initial conditions and tumble rates, noise and model mismatch,
//! actuator limits never needed, both base modes; all judged on the plant's truth.

#[path = "common/gnc_run.rs"]
mod common;

use spacehil_interface::Command;
use spacehil_interface::Controller;
use spacehil_testkit::Edit;

fn check_success(tag: &str, edit: &dyn Fn(String) -> String) {
    let s = common::scenario(tag, edit);
    let (summary, gnc) = common::run(&s);
    eprintln!(
        "{tag}: success {} settle {:?} final axial {:+.4} normal {:.4} m att {:.3} deg, saturations {}, limit events {}",
        summary.success,
        summary.settle_time_s,
        summary.final_error.axial_m,
        summary.final_error.normal_m,
        summary.final_error.attitude_deg,
        gnc.saturations(),
        summary.limit_events
    );
    assert!(summary.success, "{tag}: Eq. 7 not met: {summary:?}");
    assert_eq!(
        gnc.saturations(),
        0,
        "{tag}: a command had to be clipped at an actuator limit"
    );
    assert_eq!(summary.limit_events, 0, "{tag}: the plant saw a limit hit");
}

#[test]
fn default_scenario_meets_eq7() {
    check_success("default", &|t| t);
}

#[test]
fn converges_from_other_initial_conditions_and_tumble_rates() {
    type Edit = Box<dyn Fn(String) -> String>;
    let cases: Vec<(&str, Edit)> = vec![
        (
            "spin3",
            Box::new(|t: String| {
                t.edit(
                    "angular_velocity_body_deg_s = [0.3, -0.2, 2.0]",
                    "angular_velocity_body_deg_s = [0.5, -0.5, 3.0]",
                )
            }),
        ),
        (
            "tumble3",
            Box::new(|t: String| {
                t.edit(
                    "angular_velocity_body_deg_s = [0.3, -0.2, 2.0]",
                    "angular_velocity_body_deg_s = [-0.4, 0.45, 2.9]",
                )
            }),
        ),
        (
            "nutating",
            Box::new(|t: String| {
                t.edit(
                    "angular_velocity_body_deg_s = [0.3, -0.2, 2.0]",
                    "angular_velocity_body_deg_s = [0.8, -0.6, 2.5]",
                )
            }),
        ),
        (
            "joints",
            Box::new(|t: String| {
                t.edit("joint2 = 30.0", "joint2 = 20.0")
                    .edit("joint4 = -60.0", "joint4 = -75.0")
                    .edit("joint7 = 0.0", "joint7 = -40.0")
            }),
        ),
        (
            "base",
            Box::new(|t: String| {
                t.edit(
                    "position_lvlh_m = [-4.6, 0.0, 0.0]",
                    "position_lvlh_m = [-4.8, 0.3, -0.2]",
                )
                .edit(
                    "attitude_lvlh_rpy_deg = [0.0, 0.0, 0.0]",
                    "attitude_lvlh_rpy_deg = [3.0, -2.0, 5.0]",
                )
            }),
        ),
    ];
    for (tag, edit) in cases {
        check_success(tag, &*edit);
    }
}

#[test]
fn meets_eq7_with_noise_and_ten_percent_model_mismatch() {
    check_success("mismatch", &|t| {
        t.edit("mass_scale = 1.0", "mass_scale = 1.1")
            .edit("inertia_scale = 1.0", "inertia_scale = 0.9")
    });
}

#[test]
fn free_floating_base_meets_eq7() {
    check_success("free", &|t| {
        t.edit("base = \"flying\"", "base = \"free_floating\"")
    });
}

#[test]
fn joint_error_follows_the_analytic_second_order_response() {
    // Perfect sensors and model, no orbital dynamics, control at the plant step: the
    // computed-torque law makes every joint error obey e'' + 2 zeta w e' + w^2 e = 0; with
    // zeta = 1, e(t) = e0 (1 + w t) exp(-w t).
    let s = common::scenario("analytic", &|t| {
        let t = t[..t.find("[sensors.joint_encoders]").unwrap()].to_string();
        t.edit("dynamics = true", "dynamics = false")
            .edit("base_force_max_n = 50.0\n", "")
            .edit("base_torque_max_nm = 20.0\n", "")
            .edit(
                "control_period_ns = 10_000_000",
                "control_period_ns = 1_000_000",
            )
            .edit("duration_s = 60.0", "duration_s = 4.0")
            .edit(
                "base = \"flying\"",
                "base = \"flying\"\ntask = \"joint\"\njoint_bandwidth_hz = 0.5\n\
                 joint_target = { joint2 = 35.0, joint4 = -55.0, joint6 = 25.0 }",
            )
    });
    let mut plant = spacehil_plant::Plant::new(&s).unwrap();
    let mut gnc = spacehil_gnc::Gnc::new(&s).unwrap();
    let n = plant.model().n_joints();
    let w = std::f64::consts::PI;
    let targets = [
        (1usize, 35f64.to_radians()),
        (3, (-55f64).to_radians()),
        (5, 25f64.to_radians()),
    ];
    let e0: Vec<f64> = targets
        .iter()
        .map(|(i, q)| plant.truth().joint_position[*i] - q)
        .collect();
    let mut cmd = Command::zero(0, n);
    let mut worst: f64 = 0.0;
    for k in 0..4000u64 {
        let m = *plant.measurement();
        cmd.header.tick = k;
        gnc.on_measurement(&m, &mut cmd);
        let t = k as f64 * 1e-3;
        for (j, (i, q)) in targets.iter().enumerate() {
            let e = plant.truth().joint_position[*i] - q;
            let analytic = e0[j] * (1.0 + w * t) * (-w * t).exp();
            worst = worst.max((e - analytic).abs() / e0[j].abs());
        }
        plant.step(&cmd);
    }
    eprintln!(
        "largest deviation from the analytic response: {:.3}% of the initial error",
        worst * 100.0
    );
    assert_eq!(gnc.saturations(), 0, "the law needed no clipping");
    assert!(
        worst < 0.01,
        "joint error departs from e0 (1 + wt) exp(-wt) by {worst} of e0"
    );
}

#[test]
fn a_gnc_cycle_does_not_allocate() {
    let s = common::scenario("alloc", &|t| t);
    let mut plant = spacehil_plant::Plant::new(&s).unwrap();
    let mut gnc = spacehil_gnc::Gnc::new(&s).unwrap();
    let n = plant.model().n_joints();
    let mut cmd = Command::zero(0, n);
    for k in 0..300u64 {
        let m = *plant.measurement();
        let before = common::allocations();
        gnc.on_measurement(&m, &mut cmd);
        let after = common::allocations();
        assert_eq!(after - before, 0, "heap allocations in GNC cycle {k}");
        plant.step(&cmd);
    }
}

#[test]
fn a_gnc_cycle_does_not_allocate_in_any_capture_phase() {
    use spacehil_gnc::grasp::Phase;
    let path = common::repo().join("config/scenarios/capture_grasp.toml");
    let s = spacehil_config::Scenario::from_file(&path).unwrap();
    let mut plant = spacehil_plant::Plant::new(&s).unwrap();
    let mut gnc = spacehil_gnc::Gnc::new(&s).unwrap();
    let mut cmd = Command::zero(0, plant.model().n_joints());
    let mut seen = [false; 3];
    // The grasp is detected near 51 s; 2 s of holding and detumbling after it.
    for k in 0..5400u64 {
        let m = *plant.measurement();
        let before = common::allocations();
        gnc.on_measurement(&m, &mut cmd);
        let after = common::allocations();
        assert_eq!(after - before, 0, "heap allocations in GNC cycle {k}");
        match gnc.grasp_phase().expect("[gnc.grasp]") {
            Phase::Sync => seen[0] = true,
            Phase::Closing { .. } => seen[1] = true,
            Phase::Grasped { .. } => seen[2] = true,
            Phase::Missed { at_s } => panic!("missed the grasp at {at_s} s"),
        }
        plant.step(&cmd);
    }
    assert_eq!(seen, [true; 3], "synchronized, closed and grasped");
}

/// End-effector poses: position in O [m] and quaternion `[x, y, z, w]`, one per tick.
type Trajectory = Vec<([f64; 3], [f64; 4])>;

/// The end-effector's pose at every tick of a closed-loop run of `s`, and the plant.
fn ee_trajectory(s: &spacehil_config::Scenario) -> (Trajectory, spacehil_plant::Plant) {
    let mut plant = spacehil_plant::Plant::new(s).unwrap();
    let mut gnc = spacehil_gnc::Gnc::new(s).unwrap();
    let mut cmd = Command::zero(0, plant.robot().n_joints());
    let mut out = Vec::new();
    for _ in 0..s.control_ticks() {
        let m = *plant.measurement();
        gnc.on_measurement(&m, &mut cmd);
        plant.step(&cmd);
        let t = plant.truth();
        out.push((t.ee_position_o, t.ee_q_to_o));
    }
    (out, plant)
}

/// The largest distance [m] and angle [rad] between two end-effector trajectories, and
/// the tick of each.
fn largest_difference(
    a: &[([f64; 3], [f64; 4])],
    b: &[([f64; 3], [f64; 4])],
) -> ((f64, usize), (f64, usize)) {
    let mut worst = ((0.0, 0), (0.0, 0));
    for (k, ((pa, qa), (pb, qb))) in a.iter().zip(b).enumerate() {
        let dp = (0..3).map(|i| (pa[i] - pb[i]).powi(2)).sum::<f64>().sqrt();
        let qa = nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
            qa[3], qa[0], qa[1], qa[2],
        ));
        let qb = nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
            qb[3], qb[0], qb[1], qb[2],
        ));
        let da = qa.angle_to(&qb);
        if dp > worst.0 .0 {
            worst.0 = (dp, k + 1);
        }
        if da > worst.1 .0 {
            worst.1 = (da, k + 1);
        }
    }
    worst
}

/// The default scenario in closed loop, the end-effector at every tick: Dormand-Prince at
/// the default tolerances (the default) and Bogacki-Shampine against RK4 at 0.1 ms, and the
/// fixed 1 ms RK4 step beside them.
#[test]
fn adaptive_steps_follow_a_fine_fixed_step_reference_over_the_default_run() {
    let with = |line: &str| {
        let line = format!("[run]\n{line}\n");
        move |t: String| t.edit("[run]\n", &line)
    };
    let reference = common::scenario("ref-rk4", &|t| {
        t.edit(
            "dt_ns = 1_000_000 ",
            "integrator = \"rk4\"\ndt_ns = 100_000 ",
        )
    });
    let (r, _) = ee_trajectory(&reference);
    let (fixed, _) = ee_trajectory(&common::scenario("rk4", &with("integrator = \"rk4\"")));
    let (f_m, f_rad) = largest_difference(&fixed, &r);
    eprintln!(
        "RK4 at 1 ms: {:.2e} m (tick {}), {:.2e} rad (tick {})",
        f_m.0, f_m.1, f_rad.0, f_rad.1
    );
    for (name, s) in [
        ("Dormand-Prince (default)", common::scenario("dp", &|t| t)),
        (
            "Bogacki-Shampine",
            common::scenario("bs", &with("integrator = \"bogacki_shampine\"")),
        ),
    ] {
        let (a, plant) = ee_trajectory(&s);
        let st = plant.adaptive_stats().expect("adaptive");
        let (est_m, est_rad) = plant.ee_error_estimate().unwrap();
        let ((dp, kp), (da, ka)) = largest_difference(&a, &r);
        eprintln!(
            "{name}: {} steps, {} rejected; against RK4 at 0.1 ms at most {dp:.2e} m (tick {kp}), \
             {da:.2e} rad (tick {ka}); estimate at the end {est_m:.1e} m, {est_rad:.1e} rad",
            st.steps, st.rejected
        );
        assert!(
            dp < 1e-6 && da < 1e-6,
            "{name} against 0.1 ms RK4: {dp:.3e} m, {da:.3e} rad"
        );
    }
}
