//! The adaptive integrators (`integrator/embedded.rs`) in open loop: the end-effector's
//! error estimate against runs at a tenth of the tolerance and a 0.1 ms RK4 reference,
//! steps ending on disturbance edges and sensor sample times between ticks, no allocation.

mod common;

use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use spacehil_interface::{Command, Truth};
use spacehil_plant::Plant;
use spacehil_testkit::Edit;

/// The default scenario with orbital dynamics on, no GNC: joints (deg/s) and base moving, control
/// periods of `period_ms`, `integrator` with every tolerance `tol` (unless rk4), and
/// `extra` appended.
fn moving(
    tag: &str,
    integrator: &str,
    dt_ns: u64,
    tol: f64,
    period_ms: u64,
    extra: &str,
) -> spacehil_config::Scenario {
    common::default_scenario(tag, &|t| {
        let g = format!("{{ abs = {tol:e}, rel = {tol:e} }}");
        t.edit(
            "dt_ns = 1_000_000 ",
            &format!(
                "integrator = \"{integrator}\"\ntolerance = {{ position = {g}, attitude = {g}, rate = {g} }}\ndt_ns = {dt_ns} "
            ),
        )
        .edit("control_period_ns = 10_000_000", &format!("control_period_ns = {}", period_ms * 1_000_000))
        .edit("duration_s = 60.0", "duration_s = 20.0")
        .edit("joint_position = true\njoint_velocity = true", "joint_position = false\njoint_velocity = false")
        .edit(
            "[servicer.joint_positions]",
            "[servicer.joint_rates]\njoint1 = 20.0\njoint2 = -15.0\njoint4 = 25.0\njoint6 = 10.0\njoint7 = 30.0\n\n[servicer.joint_positions]",
        )
        .edit("angular_velocity_body_deg_s = [0.0, 0.0, 0.0]", "angular_velocity_body_deg_s = [0.5, -0.3, 0.2]")
            + extra
    })
}

/// Runs `s` under zero commands for its duration.
fn run(s: &spacehil_config::Scenario) -> Plant {
    let mut plant = Plant::new(s).unwrap();
    let cmd = Command::zero(0, plant.robot().n_joints());
    for _ in 0..s.control_ticks() {
        plant.step(&cmd);
    }
    plant
}

/// Distance [m] and angle [rad] between two truths' end-effector poses.
fn ee_distance(a: &Truth, b: &Truth) -> (f64, f64) {
    let q = |t: &Truth| {
        let q = t.ee_q_to_o;
        UnitQuaternion::from_quaternion(Quaternion::new(q[3], q[0], q[1], q[2]))
    };
    let dp = Vector3::from(a.ee_position_o) - Vector3::from(b.ee_position_o);
    (dp.norm(), q(a).angle_to(&q(b)))
}

#[test]
fn the_error_estimate_is_the_order_of_the_error_against_a_tenth_of_the_tolerance() {
    // One-second control periods: the steps are the controller's, not the ticks'.
    let reference = run(&moving("ref", "rk4", 100_000, 1e-9, 1000, ""));
    for (integrator, tol) in [
        ("dormand_prince", 1e-12),
        ("dormand_prince", 1e-11),
        ("dormand_prince", 1e-10),
        ("dormand_prince", 1e-9),
        ("bogacki_shampine", 1e-10),
        ("bogacki_shampine", 1e-9),
        ("bogacki_shampine", 1e-8),
    ] {
        let plant = run(&moving(integrator, integrator, 1_000_000, tol, 1000, ""));
        let tenth = run(&moving(
            integrator,
            integrator,
            1_000_000,
            tol / 10.0,
            1000,
            "",
        ));
        let st = plant.adaptive_stats().unwrap();
        let (est_m, est_rad) = plant.ee_error_estimate().unwrap();
        let (m, rad) = ee_distance(plant.truth(), tenth.truth());
        let (ref_m, ref_rad) = ee_distance(plant.truth(), reference.truth());
        eprintln!(
            "{integrator} at {tol:e}: {} steps ({} rejected, {} to {} ms); end-effector at the end: \
             estimate {est_m:.2e} m {est_rad:.2e} rad, against a tenth of the tolerance \
             {m:.2e} m {rad:.2e} rad, against RK4 at 0.1 ms {ref_m:.2e} m {ref_rad:.2e} rad",
            st.steps,
            st.rejected,
            st.smallest_step_ns as f64 * 1e-6,
            st.largest_step_ns as f64 * 1e-6
        );
        assert!(st.largest_step_ns > 1_000_000, "the steps grew past dt");
        // An estimate of the order of the error: within a factor of 30 either way.
        for (what, est, err) in [("position", est_m, m), ("angle", est_rad, rad)] {
            let ratio = est / err;
            assert!(
                (1.0 / 30.0..=30.0).contains(&ratio),
                "{integrator} at {tol:e}: the {what} estimate is {ratio:.3} x the error"
            );
        }
    }
}

#[test]
fn steps_end_on_disturbance_edges_between_ticks() {
    // Edges at 1.0033 s and 2.5071 s, inside control periods and plant steps: the impulse
    // is exact only if steps end on them.
    let disturbance = "\n[[disturbances]]\nlink = \"base_link\"\nframe = \"inertial\"\nforce_n = [3.0, -2.0, 1.0]\nstart_s = 1.0033\nend_s = 2.5071\n";
    for integrator in ["dormand_prince", "bogacki_shampine"] {
        let s = moving(integrator, integrator, 1_000_000, 1e-9, 10, disturbance);
        let s = common::default_scenario(integrator, &|_| {
            std::fs::read_to_string(&s.path)
                .unwrap()
                .edit("dynamics = true", "dynamics = false")
        });
        let mut plant = Plant::new(&s).unwrap();
        let cmd = Command::zero(0, plant.robot().n_joints());
        let p0 = Vector3::from(plant.truth().linear_momentum_o);
        for _ in 0..300 {
            plant.step(&cmd);
        }
        let p = Vector3::from(plant.truth().linear_momentum_o);
        let expect = p0 + Vector3::new(3.0, -2.0, 1.0) * (2.5071 - 1.0033);
        eprintln!(
            "{integrator}: impulse off by {:.2e} relative",
            (p - expect).norm() / expect.norm()
        );
        assert!(
            (p - expect).norm() < 1e-9 * expect.norm(),
            "{integrator}: P = {p}, expected {expect}"
        );
    }
}

#[test]
fn sensors_sample_at_their_times_between_ticks() {
    // Encoders at 250 Hz (every 4 ms) under 10 ms ticks, noise-free: each tick's sample (the
    // newest, 2 ms before the tick or on it) equals the 0.1 ms RK4 reference's.
    let encoders = |t: String| {
        t.edit(
            "[sensors.joint_encoders]       # rad\nnoise_std = 1e-5\nquantization = 1e-5",
            "[sensors.joint_encoders]\nnoise_std = 0.0\nrate_hz = 250.0",
        )
    };
    let text = |s: &spacehil_config::Scenario| encoders(std::fs::read_to_string(&s.path).unwrap());
    let a = moving("enc-dp", "dormand_prince", 1_000_000, 1e-9, 10, "");
    let r = moving("enc-ref", "rk4", 100_000, 1e-9, 10, "");
    let a = common::default_scenario("enc-dp", &|_| text(&a));
    let r = common::default_scenario("enc-ref", &|_| text(&r));
    let (mut pa, mut pr) = (Plant::new(&a).unwrap(), Plant::new(&r).unwrap());
    let cmd = Command::zero(0, pa.robot().n_joints());
    let mut worst: f64 = 0.0;
    for _ in 0..100 {
        pa.step(&cmd);
        pr.step(&cmd);
        for i in 0..7 {
            let d = pa.measurement().joint_position[i] - pr.measurement().joint_position[i];
            worst = worst.max(d.abs());
        }
    }
    let st = pa.adaptive_stats().unwrap();
    eprintln!(
        "250 Hz encoders: largest difference {worst:.2e} rad; steps {} (smallest {} ms)",
        st.steps,
        st.smallest_step_ns as f64 * 1e-6
    );
    assert!(worst < 1e-9, "samples off their times: {worst:e} rad");
    assert!(
        st.steps >= 300,
        "at least the 4 ms sample steps and ticks: {}",
        st.steps
    );
}

#[test]
fn a_state_gone_nan_ends_the_period_in_a_few_rejections() {
    // The error estimate is NaN: each retry cuts the step fivefold down to the 1 us floor,
    // where the rest of the interval is taken at once; the state is not finite and the run
    // ends at the tick.
    let s = moving("nan", "dormand_prince", 1_000_000, 1e-9, 10, "");
    let mut plant = Plant::new(&s).unwrap();
    let mut state = plant.state().clone();
    state.u.as_vector_mut()[7] = f64::NAN;
    plant.set_state(&state);
    plant.step(&Command::zero(0, plant.robot().n_joints()));
    let st = plant.adaptive_stats().unwrap();
    eprintln!("NaN state: {st:?}");
    assert!(!plant.is_finite());
    assert!(
        st.rejected <= 10 && st.forced == 1 && st.evaluations < 100,
        "{st:?}"
    );
}

#[test]
fn the_error_reference_is_the_run_at_a_tenth_of_the_tolerance() {
    let tol = 1e-11;
    let s = moving("with-ref", "dormand_prince", 1_000_000, tol, 1000, "");
    let with_reference = common::default_scenario("with-ref", &|_| {
        std::fs::read_to_string(&s.path)
            .unwrap()
            .edit("[run]\n", "[run]\nerror_reference = true\n")
    });
    let plant = run(&with_reference);
    let tenth = run(&moving(
        "tenth",
        "dormand_prince",
        1_000_000,
        tol / 10.0,
        1000,
        "",
    ));
    let alone = run(&s);
    let r = plant
        .integration_summary()
        .unwrap()
        .reference
        .expect("a reference");
    let (m, rad) = ee_distance(plant.truth(), tenth.truth());
    eprintln!("reference at the end {:.3e} m {:.3e} rad (largest {:.3e} m {:.3e} rad); a tenth of the tolerance run apart: {m:.3e} m {rad:.3e} rad", r.end_m, r.end_rad, r.largest_m, r.largest_rad);
    assert!((r.end_m - m).abs() <= 0.01 * m && (r.end_rad - rad).abs() <= 0.01 * rad);
    assert!(r.largest_m >= r.end_m && r.largest_rad >= r.end_rad);
    // The reference does not touch the run itself.
    assert_eq!(plant.truth().ee_position_o, alone.truth().ee_position_o);
}

#[test]
fn an_error_reference_needs_an_adaptive_integrator() {
    let s = moving("ref-rk4", "rk4", 1_000_000, 1e-9, 10, "");
    let s = common::default_scenario("ref-rk4", &|_| {
        std::fs::read_to_string(&s.path)
            .unwrap()
            .edit("[run]\n", "[run]\nerror_reference = true\n")
    });
    let err = Plant::new(&s).err().expect("refused").to_string();
    assert!(
        err.contains("key `run.error_reference`") && err.contains("needs an adaptive integrator"),
        "{err}"
    );
}
