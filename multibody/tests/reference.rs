//! The multibody algorithms against the shared reference data (SPART formulas
//! cross-checked against Pinocchio and MuJoCo): 20 random states and two RK4 trajectories.

use nalgebra::{DMatrix, Matrix3, Quaternion, UnitQuaternion, Vector3};
use serde_json::Value;
use spacehil_multibody as mb;

mod common;

const REL: f64 = 1e-9;

fn reference() -> Value {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/servicer_7dof.json");
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn model() -> mb::Model {
    mb::Model::from_urdf_file(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/servicer_7dof.urdf"
    ))
    .unwrap()
}

fn vec(v: &Value) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

fn mat(v: &Value) -> DMatrix<f64> {
    let rows: Vec<Vec<f64>> = v.as_array().unwrap().iter().map(vec).collect();
    DMatrix::from_fn(rows.len(), rows[0].len(), |r, c| rows[r][c])
}

fn v3(v: &Value) -> Vector3<f64> {
    Vector3::from_column_slice(&vec(v))
}

fn m3(v: &Value) -> Matrix3<f64> {
    let m = mat(v);
    Matrix3::from_fn(|r, c| m[(r, c)])
}

fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

fn check(what: &str, case: usize, got: &[f64], want: &[f64], scale: f64) {
    let err = max_abs_diff(got, want);
    assert!(
        err <= REL * scale,
        "case {case}: {what} differs by {err:e} (scale {scale}, tolerance {:e})\n got {got:?}\nwant {want:?}",
        REL * scale
    );
}

fn scale_of(v: &[f64]) -> f64 {
    v.iter().fold(1.0_f64, |m, x| m.max(x.abs()))
}

fn dmat_rowmajor(m: &DMatrix<f64>) -> Vec<f64> {
    m.transpose().as_slice().to_vec()
}

fn configuration(model: &mb::Model, inputs: &Value) -> mb::Configuration {
    let _ = model;
    mb::Configuration {
        base_com_inertial: v3(&inputs["r0"]),
        rot_base_to_inertial: m3(&inputs["R0"]),
        joint_positions: nalgebra::DVector::from_vec(vec(&inputs["qm"])),
    }
}

fn gen<K: mb::state::Kind>(base: &Value, joints: &Value) -> mb::GenVec<K> {
    let mut v = vec(base);
    v.extend(vec(joints));
    mb::GenVec::from_slice(&v)
}

#[test]
fn joint_and_link_order_match_spart() {
    let m = model();
    let r = reference();
    let q_names: Vec<&str> = r["robot"]["q_names"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_str().unwrap())
        .collect();
    assert_eq!(m.joint_names().collect::<Vec<_>>(), q_names);
    let link_names: Vec<&str> = r["robot"]["link_names"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_str().unwrap())
        .collect();
    let ours: Vec<&str> = m.links()[1..].iter().map(|l| l.name.as_str()).collect();
    assert_eq!(ours, link_names);
    assert!((m.total_mass() - r["robot"]["total_mass"].as_f64().unwrap()).abs() < 1e-12);
}

#[test]
fn all_cases_match_reference() {
    let m = model();
    let mut d = mb::Data::new(&m);
    let r = reference();
    let ee = m.link_id("ee_link").unwrap();
    let cases = r["cases"].as_array().unwrap();
    assert_eq!(cases.len(), 20);
    let mut jac = DMatrix::zeros(6, m.n_dof());
    for (i, case) in cases.iter().enumerate() {
        let inp = &case["inputs"];
        let out = &case["outputs"];
        let sc = &case["scale"];
        let q = configuration(&m, inp);
        let u: mb::GenVelocity = gen(&inp["u0"], &inp["um"]);
        let tau_all = vec(&inp["tau"]);
        let tau = mb::GenForce::from_slice(&tau_all);
        let udot_id = mb::GenAcceleration::from_slice(&vec(&inp["udot_id"]));
        let zero = mb::GenAcceleration::zeros(&m);

        let h = mb::crba(&m, &mut d, &q).clone();
        check(
            "H",
            i,
            &dmat_rowmajor(&h),
            &dmat_rowmajor(&mat(&out["H"])),
            sc["H"].as_f64().unwrap(),
        );
        assert!(
            (&h - h.transpose()).norm() == 0.0,
            "H is symmetric by construction"
        );

        let c = mb::cim(&m, &mut d, &q, &u).clone();
        let c_ref = mat(&out["C"]);
        check(
            "C",
            i,
            &dmat_rowmajor(&c),
            &dmat_rowmajor(&c_ref),
            scale_of(c_ref.as_slice()),
        );

        let cu = mb::bias_forces(&m, &mut d, &q, &u, &zero)
            .as_slice()
            .to_vec();
        let cu_scale = sc["C_u"].as_f64().unwrap();
        check("C_u (RNEA)", i, &cu, &vec(&out["C_u"]), cu_scale);
        let cu_from_c = (&c * u.as_vector()).as_slice().to_vec();
        check("C * u", i, &cu_from_c, &vec(&out["C_u"]), cu_scale);

        let udot = mb::aba(&m, &mut d, &q, &u, &tau, None).as_slice().to_vec();
        check(
            "udot_fd",
            i,
            &udot,
            &vec(&out["udot_fd"]),
            sc["udot"].as_f64().unwrap(),
        );

        let tau_id = mb::rnea(&m, &mut d, &q, &u, &udot_id, None)
            .as_slice()
            .to_vec();
        check(
            "tau_id",
            i,
            &tau_id,
            &vec(&out["tau_id"]),
            sc["tau_id"].as_f64().unwrap(),
        );

        mb::forward_kinematics(&m, &mut d, &q);
        mb::velocities(&m, &mut d, &u);
        let (rot, pos) = mb::link_pose(&m, &d, ee);
        check(
            "ee position",
            i,
            pos.as_slice(),
            &vec(&out["ee"]["position"]),
            1.0,
        );
        check(
            "ee R",
            i,
            &dmat_rowmajor(&DMatrix::from_column_slice(3, 3, rot.as_slice())),
            &dmat_rowmajor(&mat(&out["ee"]["R"])),
            1.0,
        );
        let tw = mb::link_twist(&m, &d, ee);
        let tw: Vec<f64> = tw.ang.iter().chain(tw.lin.iter()).copied().collect();
        check(
            "ee twist",
            i,
            &tw,
            &vec(&out["ee"]["twist"]),
            scale_of(&vec(&out["ee"]["twist"])),
        );
        mb::link_jacobian(&m, &d, ee, &mut jac);
        check(
            "ee J",
            i,
            &dmat_rowmajor(&jac),
            &dmat_rowmajor(&mat(&out["ee"]["J"])),
            1.0,
        );
        let twist_from_j = (&jac * u.as_vector()).as_slice().to_vec();
        check("J u", i, &twist_from_j, &vec(&out["ee"]["twist"]), 1.0);

        let rl = mat(&out["rL"]);
        let tl = mat(&out["tL"]);
        for (li, link) in m.links()[1..].iter().enumerate() {
            let id = m.link_id(&link.name).unwrap();
            let com = mb::link_com(&m, &d, id);
            let want: Vec<f64> = (0..3).map(|r| rl[(r, li)]).collect();
            check(&format!("rL {}", link.name), i, com.as_slice(), &want, 1.0);
            let t = mb::link_com_twist(&m, &d, id);
            let t: Vec<f64> = t.ang.iter().chain(t.lin.iter()).copied().collect();
            let want: Vec<f64> = (0..6).map(|r| tl[(r, li)]).collect();
            check(&format!("tL {}", link.name), i, &t, &want, scale_of(&want));
        }

        let s = mb::system_momentum(&m, &mut d, &q, &u);
        let ke = out["kinetic_energy"].as_f64().unwrap();
        check(
            "kinetic energy",
            i,
            &[s.kinetic_energy],
            &[ke],
            ke.abs().max(1.0),
        );
        let p = vec(&out["momentum"]["P"]);
        let l = vec(&out["momentum"]["L"]);
        check("P", i, s.linear.as_slice(), &p, scale_of(&p));
        check("L", i, s.angular_about_origin.as_slice(), &l, scale_of(&l));
        check(
            "system CoM",
            i,
            s.com.as_slice(),
            &vec(&out["system_com"]),
            1.0,
        );
        let ke_h = 0.5 * u.as_vector().dot(&(&h * u.as_vector()));
        check("0.5 u^T H u", i, &[ke_h], &[ke], ke.abs().max(1.0));
    }
}

fn quat_from_wxyz(v: &[f64]) -> UnitQuaternion<f64> {
    UnitQuaternion::from_quaternion(Quaternion::new(v[0], v[1], v[2], v[3]))
}

#[test]
fn trajectories_match_reference() {
    let m = model();
    let mut d = mb::Data::new(&m);
    let r = reference();
    let ee = m.link_id("ee_link").unwrap();
    let n = m.n_joints();
    for traj in r["trajectories"].as_array().unwrap() {
        let name = traj["name"].as_str().unwrap();
        let dt = traj["dt"].as_f64().unwrap();
        let prof = &traj["torque_profile"];
        let tau0 = vec(&prof["tau0"]);
        let amp = vec(&prof["A"]);
        let f_hz = vec(&prof["f_hz"]);
        let phi = vec(&prof["phi_rad"]);
        let tau_at = |t: f64| {
            let mut v = tau0.clone();
            for k in 0..n {
                v.push(amp[k] * (2.0 * std::f64::consts::PI * f_hz[k] * t + phi[k]).sin());
            }
            mb::GenForce::from_slice(&v)
        };
        let init = &traj["initial_state"];
        let mut s = common::FreeState {
            quat: quat_from_wxyz(&vec(&init["quat_wxyz"])),
            r0: v3(&init["r0"]),
            qm: nalgebra::DVector::from_vec(vec(&init["qm"])),
            u: gen(&init["u0"], &init["um"]),
        };
        let samples = &traj["samples"];
        let times = vec(&samples["t"]);
        let every = (traj["sample_every"].as_f64().unwrap() / dt).round() as usize;
        let steps = ((traj["t_end"].as_f64().unwrap()) / dt).round() as usize;
        let mut worst = [0.0f64; 6];
        for step in 0..=steps {
            if step % every == 0 {
                let k = step / every;
                assert!((times[k] - step as f64 * dt).abs() < 1e-12);
                let q = s.configuration();
                mb::forward_kinematics(&m, &mut d, &q);
                let (rot, pos) = mb::link_pose(&m, &d, ee);
                let row = |key: &str| vec(&samples[key].as_array().unwrap()[k]);
                let e_pos = max_abs_diff(pos.as_slice(), &row("ee_pos"));
                let q_ref = quat_from_wxyz(&row("ee_quat_wxyz"));
                let e_rot = (UnitQuaternion::from_matrix(&rot).inverse() * q_ref).angle();
                let e_r0 = max_abs_diff(s.r0.as_slice(), &row("base_r0"));
                let e_qm = max_abs_diff(s.qm.as_slice(), &row("qm"));
                let mut u_ref = row("u0");
                u_ref.extend(row("um"));
                let e_u = max_abs_diff(s.u.as_slice(), &u_ref);
                let mom = mb::system_momentum(&m, &mut d, &q, &s.u);
                let mut pl = row("P");
                pl.extend(row("L"));
                let mut ours = mom.linear.as_slice().to_vec();
                ours.extend(mom.angular_about_origin.as_slice());
                let e_mom = max_abs_diff(&ours, &pl) / scale_of(&pl);
                for (w, e) in worst.iter_mut().zip([e_pos, e_rot, e_r0, e_qm, e_u, e_mom]) {
                    *w = w.max(e);
                }
            }
            if step == steps {
                break;
            }
            s = common::rk4_step(&m, &mut d, &s, step as f64 * dt, dt, &tau_at);
        }
        eprintln!(
            "{name}: max |ee pos| {:.2e} m, ee angle {:.2e} rad, r0 {:.2e} m, qm {:.2e}, u {:.2e}, momentum rel {:.2e}",
            worst[0], worst[1], worst[2], worst[3], worst[4], worst[5]
        );
        for (what, e) in ["ee position", "ee attitude", "r0", "qm", "u", "momentum"]
            .iter()
            .zip(worst)
        {
            assert!(
                e < 1e-9,
                "{name}: {what} differs from the reference by {e:e}"
            );
        }
    }
}

#[test]
fn scaled_model_scales_masses_and_inertias() {
    let m = model();
    let s = m.scaled(1.1, 0.9);
    assert!((s.total_mass() - 1.1 * m.total_mass()).abs() < 1e-9);
    let r = reference();
    let inp = &r["cases"][0]["inputs"];
    let q = configuration(&m, inp);
    let mut d = mb::Data::new(&m);
    let h = mb::crba(&m, &mut d, &q).clone();
    let mut ds = mb::Data::new(&s);
    let hs = mb::crba(&s, &mut ds, &q).clone();
    // The translational block is the total mass.
    assert!((hs[(3, 3)] - 1.1 * h[(3, 3)]).abs() < 1e-9);
    // Scaling masses by a and inertias by a too scales H by a exactly.
    let both = m.scaled(1.2, 1.2);
    let mut db = mb::Data::new(&both);
    let hb = mb::crba(&both, &mut db, &q).clone();
    assert!((&hb - &h * 1.2).amax() < 1e-9 * h.amax());
}
