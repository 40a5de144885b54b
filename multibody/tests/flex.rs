//! Finite-segment beams against beam theory, for a link cantilevered on a base that is held
//! fixed (the elastic block of H is the mass matrix with the base and every other joint
//! locked): Euler-Bernoulli bending frequencies, Saint-Venant torsion, static tip
//! deflection `P L^3 / 3EI` and twist `T L / GJ`.
//!
//! `cargo test -p spacehil-multibody --test flex -- --nocapture` prints the convergence table.

use nalgebra::{DMatrix, DVector, Vector3};
use spacehil_multibody as mb;
use spacehil_multibody::flex::CANTILEVER_LAMBDA;

/// Aluminium tube, 2 m long, along a direction that is no coordinate axis.
const L: f64 = 2.0;
const E: f64 = 70e9;
const G: f64 = 26e9;
const RHO: f64 = 2700.0;
const R_O: f64 = 0.03;
const R_I: f64 = 0.027;

fn section() -> (f64, f64, f64, f64) {
    let a = std::f64::consts::PI * (R_O.powi(2) - R_I.powi(2));
    let i = std::f64::consts::PI / 4.0 * (R_O.powi(4) - R_I.powi(4));
    (a, i, 2.0 * i, RHO * a)
}

fn urdf() -> String {
    let dir = Vector3::new(0.6, 0.0, 0.8) * L;
    format!(
        r#"<robot name="cantilever">
  <link name="base"><inertial><mass value="1000"/><inertia ixx="100" iyy="100" izz="100" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="clamp" type="fixed"><parent link="base"/><child link="beam"/><origin xyz="0.1 0.2 0.3" rpy="0.3 -0.2 0.5"/></joint>
  <link name="beam"><inertial><mass value="1"/><inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="tip_joint" type="fixed"><parent link="beam"/><child link="tip"/><origin xyz="{} {} {}" rpy="0.1 0.2 0.3"/></joint>
  <link name="tip"/>
</robot>"#,
        dir.x, dir.y, dir.z
    )
}

fn beam(elements: usize, extension: bool) -> mb::FlexibleModel {
    let (a, i, j, mu) = section();
    let spec = mb::BeamSpec {
        link: "beam".into(),
        elements,
        ea_n: E * a,
        ei_x_n_m2: E * i,
        ei_y_n_m2: E * i,
        gj_n_m2: G * j,
        mass_per_length_kg_m: Some(mu),
        damping: mb::BeamDamping::Ratio(0.0),
        extension,
        root_mass: None,
        tip_mass: None,
    };
    mb::FlexibleModel::from_urdf_str(&urdf(), &[spec]).expect("beam model")
}

/// Elastic frequencies [rad/s] with the energy fraction of each mode in each kind of
/// joint: `(omega, [bend_x, bend_y, twist, stretch])`, ascending.
fn modes(fm: &mb::FlexibleModel) -> Vec<(f64, [f64; 4])> {
    let model = &fm.model;
    let mut data = mb::Data::new(model);
    let h = mb::crba(model, &mut data, &mb::Configuration::neutral(model)).clone();
    let ne = fm.elastic.len();
    let m = DMatrix::from_fn(ne, ne, |r, c| {
        h[(6 + fm.elastic[r].joint.0, 6 + fm.elastic[c].joint.0)]
    });
    let k = DMatrix::from_fn(
        ne,
        ne,
        |r, c| {
            if r == c {
                fm.elastic[r].stiffness
            } else {
                0.0
            }
        },
    );
    let l = m.cholesky().expect("M > 0").l();
    let l_inv = l.clone().try_inverse().unwrap();
    let eig = (&l_inv * &k * l_inv.transpose()).symmetric_eigen();
    let mut out: Vec<(f64, [f64; 4])> = (0..ne)
        .map(|c| {
            let x = l_inv.transpose() * eig.eigenvectors.column(c);
            let mut frac = [0.0; 4];
            for (r, e) in fm.elastic.iter().enumerate() {
                let kind = match e.dof {
                    mb::ElasticDof::BendX => 0,
                    mb::ElasticDof::BendY => 1,
                    mb::ElasticDof::Twist => 2,
                    mb::ElasticDof::Stretch => 3,
                };
                frac[kind] += e.stiffness * x[r] * x[r];
            }
            let total: f64 = frac.iter().sum();
            frac.iter_mut().for_each(|f| *f /= total);
            (eig.eigenvalues[c].sqrt(), frac)
        })
        .collect();
    out.sort_by(|a, b| a.0.total_cmp(&b.0));
    out
}

/// The k-th (0-based) mode mostly of `kind` (0: bending in either plane, 2: twist,
/// 3: stretch). Bending modes come in pairs of equal frequency (a round tube), so the
/// k-th bending frequency is the (2k)-th bending mode.
fn nth_mode(modes: &[(f64, [f64; 4])], kind: usize, k: usize) -> f64 {
    let share = |m: &[f64; 4]| if kind == 0 { m[0] + m[1] } else { m[kind] };
    let of_kind: Vec<f64> = modes
        .iter()
        .filter(|m| share(&m.1) > 0.9)
        .map(|m| m.0)
        .collect();
    if kind == 0 {
        assert!(
            (of_kind[2 * k + 1] / of_kind[2 * k] - 1.0).abs() < 1e-9,
            "planes differ"
        );
        of_kind[2 * k]
    } else {
        of_kind[k]
    }
}

fn bending_exact(k: usize) -> f64 {
    let (_, i, _, mu) = section();
    CANTILEVER_LAMBDA[k].powi(2) * (E * i / (mu * L.powi(4))).sqrt()
}

fn torsion_exact() -> f64 {
    std::f64::consts::FRAC_PI_2 / L * (G / RHO).sqrt()
}

fn stretch_exact() -> f64 {
    std::f64::consts::FRAC_PI_2 / L * (E / RHO).sqrt()
}

#[test]
fn frequencies_match_beam_theory_at_the_default_element_count_and_converge() {
    let default_elements = 8;
    println!("elements | bending 1 err | bending 2 err | torsion 1 err | stretch 1 err");
    let mut last = [f64::INFINITY; 4];
    for n in [2, 4, 8, 16] {
        let m = modes(&beam(n, true));
        let errs = [
            nth_mode(&m, 0, 0) / bending_exact(0) - 1.0,
            nth_mode(&m, 0, 1) / bending_exact(1) - 1.0,
            nth_mode(&m, 2, 0) / torsion_exact() - 1.0,
            nth_mode(&m, 3, 0) / stretch_exact() - 1.0,
        ];
        println!(
            "{n:8} | {:+12.4}% | {:+12.4}% | {:+12.4}% | {:+12.4}%",
            100.0 * errs[0],
            100.0 * errs[1],
            100.0 * errs[2],
            100.0 * errs[3]
        );
        for (e, prev) in errs.iter().zip(last.iter()) {
            assert!(e.abs() < *prev, "not converging at {n} elements: {errs:?}");
        }
        if n == default_elements {
            for e in errs {
                assert!(e.abs() < 0.02, "{n} elements: {errs:?}");
            }
        }
        last = errs.map(f64::abs);
    }
}

/// Linear statics: the elastic coordinates under a tip wrench `w` solve `K q = J_e^T w`.
fn static_tip(fm: &mb::FlexibleModel, wrench: [f64; 6]) -> (Vector3<f64>, Vector3<f64>) {
    let model = &fm.model;
    let link = &fm.links[0];
    let mut data = mb::Data::new(model);
    mb::forward_kinematics(model, &mut data, &mb::Configuration::neutral(model));
    let mut jac = DMatrix::zeros(6, model.n_dof());
    let tip = Vector3::new(0.0, 0.0, link.tip_offset_m);
    mb::point_jacobian(model, &data, link.tip_segment, &tip, &mut jac);
    let (r_root, _) = mb::link_pose(model, &data, link.root);
    let r_beam = r_root * link.rot_beam_in_link;
    // The wrench is given in beam axes.
    let mut w = DVector::zeros(6);
    w.rows_mut(0, 3)
        .copy_from(&(r_beam * Vector3::new(wrench[0], wrench[1], wrench[2])));
    w.rows_mut(3, 3)
        .copy_from(&(r_beam * Vector3::new(wrench[3], wrench[4], wrench[5])));
    let mut u = DVector::zeros(model.n_dof());
    for e in &fm.elastic {
        let col = 6 + e.joint.0;
        u[col] = jac.column(col).dot(&w) / e.stiffness;
    }
    let twist = &jac * &u;
    let rot = r_beam.transpose() * Vector3::new(twist[0], twist[1], twist[2]);
    let disp = r_beam.transpose() * Vector3::new(twist[3], twist[4], twist[5]);
    (disp, rot)
}

#[test]
fn static_tip_deflection_and_twist_match_beam_theory() {
    let (a, i, j, _) = section();
    for n in [4, 8, 16] {
        let fm = beam(n, true);
        let p = 100.0;
        let (d, _) = static_tip(&fm, [0.0, 0.0, 0.0, p, 0.0, 0.0]);
        let exact = p * L.powi(3) / (3.0 * E * i);
        let discrete = exact * (1.0 - 1.0 / (4.0 * (n * n) as f64));
        println!(
            "{n:2} elements: tip deflection {:.6e} m, P L^3/3EI {exact:.6e} m ({:+.3}%)",
            d.x,
            100.0 * (d.x / exact - 1.0)
        );
        assert!(
            (d.x / discrete - 1.0).abs() < 1e-9,
            "{n}: {d:?} vs {discrete}"
        );
        if n >= 8 {
            assert!((d.x / exact - 1.0).abs() < 0.01);
        }
        assert!(d.y.abs() < 1e-12 * exact && d.z.abs() < 1e-12 * exact);
        let t = 50.0;
        let (_, r) = static_tip(&fm, [0.0, 0.0, t, 0.0, 0.0, 0.0]);
        let exact_twist = t * L / (G * j);
        assert!((r.z / exact_twist - 1.0).abs() < 1e-9, "{n}: {r:?}");
        let f = 1e4;
        let (d, _) = static_tip(&fm, [0.0, 0.0, 0.0, 0.0, 0.0, f]);
        assert!((d.z / (f * L / (E * a)) - 1.0).abs() < 1e-9, "{n}: {d:?}");
    }
}

#[test]
fn undeformed_beam_has_the_rigid_link_kinematics_and_mass() {
    let fm = beam(8, false);
    let rigid = mb::Model::from_urdf_str(&urdf()).unwrap();
    let (_, _, _, mu) = section();
    assert!((fm.model.total_mass() - (1000.0 + mu * L)).abs() < 1e-9);
    let mut d_flex = mb::Data::new(&fm.model);
    let mut d_rigid = mb::Data::new(&rigid);
    mb::forward_kinematics(
        &fm.model,
        &mut d_flex,
        &mb::Configuration::neutral(&fm.model),
    );
    mb::forward_kinematics(&rigid, &mut d_rigid, &mb::Configuration::neutral(&rigid));
    let tip_f = mb::link_pose(&fm.model, &d_flex, fm.model.link_id("tip").unwrap());
    let tip_r = mb::link_pose(&rigid, &d_rigid, rigid.link_id("tip").unwrap());
    assert!((tip_f.0 - tip_r.0).abs().max() < 1e-14);
    assert!((tip_f.1 - tip_r.1).abs().max() < 1e-14);
    let def = mb::tip_deflection(&fm.model, &d_flex, &fm.links[0]);
    assert!(def.position_m.norm() < 1e-14 && def.rotation_rad.norm() < 1e-14);
    assert_eq!(fm.elastic.len(), 3 * 8);
    assert_eq!(fm.model.n_joints(), 3 * 8);
}

#[test]
fn a_link_that_cannot_be_a_beam_is_refused_by_name() {
    let (a, i, j, mu) = section();
    let mk = |link: &str| mb::BeamSpec {
        link: link.into(),
        elements: 4,
        ea_n: E * a,
        ei_x_n_m2: E * i,
        ei_y_n_m2: E * i,
        gj_n_m2: G * j,
        mass_per_length_kg_m: Some(mu),
        damping: mb::BeamDamping::Ratio(0.0),
        extension: false,
        root_mass: None,
        tip_mass: None,
    };
    for (link, says) in [
        ("base", "is the base"),
        ("tip", "has 0 child joints"),
        ("nope", "no link \"nope\""),
    ] {
        let err = mb::FlexibleModel::from_urdf_str(&urdf(), &[mk(link)]).unwrap_err();
        assert_eq!(err.kind, mb::ModelErrorKind::FlexibleLink);
        assert!(err.to_string().contains(says), "{err}");
    }
}
