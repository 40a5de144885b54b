//! Relative orbital motion in O against independent references: two-body propagation of
//! both absolute orbits by Kepler's equation, and the 10-state LVLH model integrated on
//! its own.

mod common;

use nalgebra::Vector3;
use spacehil_interface::Command;
use spacehil_plant::Plant;
use spacehil_testkit::Edit;

const MU: f64 = 3.986004418e14;
const RE: f64 = 6_378_137.0;

/// Position after `t` seconds of a two-body orbit from (r, v), by Kepler's equation.
fn kepler(r: Vector3<f64>, v: Vector3<f64>, t: f64) -> Vector3<f64> {
    let h = r.cross(&v);
    let e_vec = v.cross(&h) / MU - r / r.norm();
    let e = e_vec.norm();
    let a = 1.0 / (2.0 / r.norm() - v.norm_squared() / MU);
    let p_hat = e_vec / e;
    let q_hat = h.normalize().cross(&p_hat);
    let nu0 = r.dot(&q_hat).atan2(r.dot(&p_hat));
    let e0 = 2.0 * (((1.0 - e) / (1.0 + e)).sqrt() * (nu0 / 2.0).tan()).atan();
    let m = e0 - e * e0.sin() + (MU / (a * a * a)).sqrt() * t;
    let mut ea = m;
    for _ in 0..50 {
        ea -= (ea - e * ea.sin() - m) / (1.0 - e * ea.cos());
    }
    p_hat * (a * (ea.cos() - e)) + q_hat * (a * (1.0 - e * e).sqrt() * ea.sin())
}

fn body_scenario(
    tag: &str,
    rho: [f64; 3],
    v: [f64; 3],
    duration: f64,
) -> spacehil_config::Scenario {
    common::scenario(
        tag,
        Some(common::BODY_URDF),
        &format!(
            r#"
[run]
robot = "ROBOT"
dt_ns = 100_000_000
control_period_ns = 100_000_000
duration_s = {duration}
[orbit]
perigee_altitude_m = 500_000.0
eccentricity = 0.001
true_anomaly_deg = 30.0
[servicer]
position_lvlh_m = [{}, {}, {}]
velocity_lvlh_m_s = [{}, {}, {}]
[target]
radius_m = 1.0
length_m = 3.0
mass_kg = 1000.0
[target.capture]
position_m = [0.0, 0.0, 1.5]
"#,
            rho[0], rho[1], rho[2], v[0], v[1], v[2]
        ),
    )
}

fn period() -> f64 {
    let rp = RE + 500_000.0;
    let a = rp / (1.0 - 0.001);
    2.0 * std::f64::consts::PI * (a * a * a / MU).sqrt()
}

const RELEASES: [([f64; 3], [f64; 3]); 9] = [
    ([10.0, 0.0, 0.0], [0.0, 0.0, 0.0]),
    ([0.0, 10.0, 0.0], [0.001, 0.0, 0.0]),
    ([0.0, 0.0, 10.0], [0.0, 0.0, 0.001]),
    ([100.0, 0.0, 0.0], [0.0, -0.01, 0.0]),
    ([0.0, -100.0, 0.0], [0.01, 0.0, 0.0]),
    ([0.0, 0.0, 100.0], [0.0, 0.01, 0.0]),
    ([1000.0, 0.0, 0.0], [0.0, 0.0, 0.0]),
    ([0.0, 1000.0, 0.0], [0.0, 0.1, 0.0]),
    ([0.0, 0.0, -1000.0], [0.05, 0.0, 0.02]),
];

#[test]
fn release_matches_two_body_kepler_after_one_orbit() {
    let t_orbit = period();
    for (i, (rho, v)) in RELEASES.iter().enumerate() {
        let s = body_scenario(&format!("kepler{i}"), *rho, *v, t_orbit);
        let mut plant = Plant::new(&s).unwrap();
        let ticks = (t_orbit / 0.1).round() as u64;
        let t_end = ticks as f64 * 0.1;
        let cmd = Command::zero(0, 0);
        for _ in 0..ticks {
            plant.step(&cmd);
        }
        // Independent: both absolute orbits from the same initial conditions, O = ECI axes.
        let o0 = plant_orbit_initial();
        let (r_t, v_t) = o0;
        let rho0 = Vector3::from(*rho);
        let theta_dot = v_t.y / r_t.x;
        let v_rel_o = Vector3::from(*v) + Vector3::new(0.0, 0.0, theta_dot).cross(&rho0);
        let target = kepler(r_t, v_t, t_end);
        let chaser = kepler(r_t + rho0, v_t + v_rel_o, t_end);
        let expected = chaser - target;
        let got = Vector3::from(plant.truth().base_position_o);
        let err = (got - expected).norm();
        eprintln!(
            "release {rho:?} m, {v:?} m/s: after {t_end:.1} s at {:.1} m, error vs Kepler {:.3e} m",
            expected.norm(),
            err
        );
        assert!(err < 1e-3, "release {rho:?}: {err} m from two-body Kepler");
    }
}

/// The reference orbit at t = 0 as the scenario defines it (perigee 500 km, e 0.001, 30 deg).
fn plant_orbit_initial() -> (Vector3<f64>, Vector3<f64>) {
    let rp = RE + 500_000.0;
    let e = 0.001;
    let nu = 30f64.to_radians();
    let p = rp * (1.0 + e);
    let r = p / (1.0 + e * nu.cos());
    let r_dot = (MU / p).sqrt() * e * nu.sin();
    let theta_dot = (MU * p).sqrt() / (r * r);
    (
        Vector3::new(r, 0.0, 0.0),
        Vector3::new(r_dot, r * theta_dot, 0.0),
    )
}

/// The 10-state nonlinear relative motion in LVLH (the equations of the project's conventions), as its own ODE.
fn ten_state(y: &[f64; 10]) -> [f64; 10] {
    let [x, yy, z, xd, yd, zd, r0, r0d, _th, thd] = *y;
    let r = ((r0 + x).powi(2) + yy * yy + z * z).sqrt();
    let r3 = r * r * r;
    let thdd = -2.0 * r0d * thd / r0;
    [
        xd,
        yd,
        zd,
        2.0 * thd * yd + thdd * yy + thd * thd * x - MU * (r0 + x) / r3 + MU / (r0 * r0),
        -2.0 * thd * xd - thdd * x + thd * thd * yy - MU * yy / r3,
        -MU * z / r3,
        r0d,
        r0 * thd * thd - MU / (r0 * r0),
        thd,
        thdd,
    ]
}

#[test]
fn lvlh_trajectory_matches_the_ten_state_model() {
    let t_orbit = period();
    for (i, (rho, v)) in RELEASES.iter().enumerate().step_by(2) {
        let s = body_scenario(&format!("lvlh{i}"), *rho, *v, t_orbit);
        let mut plant = Plant::new(&s).unwrap();
        let (r_t, v_t) = plant_orbit_initial();
        let mut y = [
            rho[0],
            rho[1],
            rho[2],
            v[0],
            v[1],
            v[2],
            r_t.x,
            v_t.x,
            30f64.to_radians(),
            v_t.y / r_t.x,
        ];
        let dt = 0.1;
        let cmd = Command::zero(0, 0);
        let ticks = (t_orbit / dt).round() as u64;
        let mut worst: f64 = 0.0;
        for k in 1..=ticks {
            let add = |a: &[f64; 10], b: &[f64; 10], h: f64| {
                std::array::from_fn::<f64, 10, _>(|j| a[j] + b[j] * h)
            };
            let k1 = ten_state(&y);
            let k2 = ten_state(&add(&y, &k1, dt / 2.0));
            let k3 = ten_state(&add(&y, &k2, dt / 2.0));
            let k4 = ten_state(&add(&y, &k3, dt));
            y = std::array::from_fn(|j| {
                y[j] + dt / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j])
            });
            plant.step(&cmd);
            if k % 100 == 0 || k == ticks {
                let tr = plant.truth();
                let dth = tr.orbit_theta_rad - 30f64.to_radians();
                let (s_, c_) = dth.sin_cos();
                let p = Vector3::from(tr.base_position_o);
                let lvlh = Vector3::new(c_ * p.x + s_ * p.y, -s_ * p.x + c_ * p.y, p.z);
                worst = worst.max((lvlh - Vector3::new(y[0], y[1], y[2])).norm());
            }
        }
        eprintln!("release {rho:?}: max |LVLH - 10-state| over one orbit {worst:.3e} m");
        assert!(
            worst < 1e-5,
            "release {rho:?}: plant vs 10-state model {worst} m"
        );
    }
}

#[test]
fn orbit_switch_off_means_free_space() {
    let s = common::scenario(
        "off",
        Some(common::BODY_URDF),
        &std::fs::read_to_string(common::repo().join("plant/tests/data/free_space.toml")).unwrap(),
    );
    let mut plant = Plant::new(&s).unwrap();
    let v0 = Vector3::from(plant.truth().base_velocity_o);
    let p0 = Vector3::from(plant.truth().base_position_o);
    for _ in 0..1000 {
        plant.step(&Command::zero(0, 0));
    }
    let t = plant.truth().header.t_ns as f64 * 1e-9;
    let p = Vector3::from(plant.truth().base_position_o);
    assert!(
        (p - (p0 + v0 * t)).norm() < 1e-9,
        "straight line without orbital dynamics"
    );
}

#[test]
fn default_scenario_end_effector_drift_without_orbital_dynamics() {
    // Same start, zero commands, 60 s: how far apart do the end-effectors end up with the
    // orbital (tidal) dynamics on and off? In the non-rotating frame O the servicer's CoM
    // feels the tidal acceleration n^2 (2x, -y, -z) (the 3x of Hill's equations includes
    // LVLH's centrifugal term), so it moves by 0.5 a t^2.
    let com = |plant: &Plant| {
        let st = plant.state();
        let q = spacehil_multibody::Configuration {
            base_com_inertial: st.r0,
            rot_base_to_inertial: nalgebra::UnitQuaternion::new_unchecked(st.base_quat)
                .to_rotation_matrix()
                .into_inner(),
            joint_positions: st.qm.clone(),
        };
        let mut d = spacehil_multibody::Data::new(plant.model());
        spacehil_multibody::system_momentum(plant.model(), &mut d, &q, &st.u).com
    };
    let run = |on: bool| {
        let s = common::default_scenario(&format!("drift{on}"), &|t| {
            if on {
                t
            } else {
                t.edit("dynamics = true", "dynamics = false")
            }
        });
        let mut plant = Plant::new(&s).unwrap();
        let n = plant.model().n_joints();
        let c0 = com(&plant);
        for _ in 0..6000 {
            plant.step(&Command::zero(0, n));
        }
        (
            c0,
            com(&plant),
            Vector3::from(plant.truth().ee_position_o),
            plant.truth().orbit_radius_m,
        )
    };
    let (c0, c_on, ee_on, r) = run(true);
    let (_, c_off, ee_off, _) = run(false);
    let ee_drift = ee_on - ee_off;
    let com_drift = c_on - c_off;
    let n2 = MU / (r * r * r);
    let predicted = Vector3::new(2.0 * c0.x, -c0.y, -c0.z) * n2 * 0.5 * 60.0 * 60.0;
    eprintln!(
        "orbital dynamics over 60 s: end-effector drift {:.2} mm {:?}, servicer CoM drift {:.2} mm, tidal estimate {:.2} mm",
        ee_drift.norm() * 1e3,
        ee_drift.as_slice(),
        com_drift.norm() * 1e3,
        predicted.norm() * 1e3
    );
    assert!(
        (com_drift - predicted).norm() < 0.05 * predicted.norm(),
        "CoM drift {com_drift} vs tidal estimate {predicted}"
    );
    assert!(
        ee_drift.norm() > 1e-3,
        "a passive arm drifts by millimetres to centimetres"
    );
}
