//! Invariants on randomly generated trees: several arms on the base, branches mid-chain,
//! revolute / continuous / prismatic / fixed joints, general (non-unit) axes, massless
//! frames, links behind fixed joints, elements in shuffled document order.

use nalgebra::{DMatrix, DVector, Matrix3, Rotation3, UnitQuaternion, Vector3};
use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use spacehil_multibody as mb;

mod common;

fn fmt3(v: [f64; 3]) -> String {
    format!("{:.17} {:.17} {:.17}", v[0], v[1], v[2])
}

fn random_inertial(rng: &mut ChaCha8Rng, mass: f64) -> String {
    // Principal moments that satisfy the triangle inequality, rotated at random.
    let a: f64 = rng.random_range(0.02..0.5);
    let b: f64 = rng.random_range(0.02..0.5);
    let c: f64 = rng.random_range((a - b).abs() + 0.01..a + b);
    let rot = Rotation3::from_euler_angles(
        rng.random_range(-3.0..3.0),
        rng.random_range(-1.5..1.5),
        rng.random_range(-3.0..3.0),
    );
    let i = rot * Matrix3::from_diagonal(&Vector3::new(a, b, c)) * rot.transpose();
    let com = [
        rng.random_range(-0.1..0.1),
        rng.random_range(-0.1..0.1),
        rng.random_range(0.0..0.3),
    ];
    let rpy = [
        rng.random_range(-0.5..0.5),
        rng.random_range(-0.5..0.5),
        rng.random_range(-0.5..0.5),
    ];
    format!(
        "<inertial><origin xyz=\"{}\" rpy=\"{}\"/><mass value=\"{mass:.17}\"/>\
         <inertia ixx=\"{:.17}\" ixy=\"{:.17}\" ixz=\"{:.17}\" iyy=\"{:.17}\" iyz=\"{:.17}\" izz=\"{:.17}\"/></inertial>",
        fmt3(com),
        fmt3(rpy),
        i[(0, 0)],
        i[(0, 1)],
        i[(0, 2)],
        i[(1, 1)],
        i[(1, 2)],
        i[(2, 2)]
    )
}

/// A random tree of `n_links` links besides the base, as URDF text.
pub fn random_tree(seed: u64, n_links: usize) -> String {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut elements = vec![format!(
        "<link name=\"base\">{}</link>",
        random_inertial(&mut rng, 200.0)
    )];
    let mut moving_parent_ok = vec![true];
    for i in 1..=n_links {
        // Attach to the base often (several arms), else anywhere (branches mid-chain).
        let parent = if rng.random_bool(0.3) {
            0
        } else {
            rng.random_range(0..i)
        };
        let kind = ["revolute", "continuous", "prismatic", "fixed"][rng.random_range(0..4)];
        let axis = match rng.random_range(0..4) {
            0 => [0.0, 0.0, 1.0],
            1 => [0.0, 1.0, 0.0],
            2 => [1.0, 0.0, 0.0],
            _ => [
                rng.random_range(-2.0..2.0),
                rng.random_range(-2.0..2.0),
                rng.random_range(0.1..2.0),
            ],
        };
        // A fixed child may be a massless frame when its parent has mass.
        let massless = kind == "fixed" && rng.random_bool(0.3) && moving_parent_ok[parent];
        let inertial = if massless {
            String::new()
        } else {
            let mass = rng.random_range(1.0..20.0);
            random_inertial(&mut rng, mass)
        };
        moving_parent_ok.push(!massless);
        let name = |k: usize| {
            if k == 0 {
                "base".to_string()
            } else {
                format!("link{k}")
            }
        };
        elements.push(format!("<link name=\"{}\">{inertial}</link>", name(i)));
        let xyz = [
            rng.random_range(-0.5..0.5),
            rng.random_range(-0.5..0.5),
            rng.random_range(0.1..0.6),
        ];
        let rpy = [
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
        ];
        let limit = if kind == "revolute" || kind == "prismatic" {
            "<limit lower=\"-2\" upper=\"2\" effort=\"100\" velocity=\"3\"/>"
        } else {
            ""
        };
        elements.push(format!(
            "<joint name=\"joint{i}\" type=\"{kind}\"><parent link=\"{}\"/><child link=\"{}\"/>\
             <origin xyz=\"{}\" rpy=\"{}\"/><axis xyz=\"{}\"/>{limit}</joint>",
            name(parent),
            name(i),
            fmt3(xyz),
            fmt3(rpy),
            fmt3(axis)
        ));
    }
    // Shuffle links among themselves: the joint order alone sets the DFS child order.
    let (mut links, joints): (Vec<String>, Vec<String>) =
        elements.into_iter().partition(|e| e.starts_with("<link"));
    links.shuffle(&mut rng);
    format!(
        "<?xml version=\"1.0\"?>\n<robot name=\"random{seed}\">\n{}\n{}\n</robot>\n",
        links.join("\n"),
        joints.join("\n")
    )
}

struct Sample {
    q: mb::Configuration,
    u: mb::GenVelocity,
}

fn random_state(m: &mb::Model, rng: &mut ChaCha8Rng) -> Sample {
    let rot = Rotation3::from_euler_angles(
        rng.random_range(-3.0..3.0),
        rng.random_range(-1.5..1.5),
        rng.random_range(-3.0..3.0),
    );
    let n = m.n_joints();
    let q = mb::Configuration {
        base_com_inertial: Vector3::new(
            rng.random_range(-2.0..2.0),
            rng.random_range(-2.0..2.0),
            rng.random_range(-2.0..2.0),
        ),
        rot_base_to_inertial: rot.into_inner(),
        joint_positions: DVector::from_fn(n, |_, _| rng.random_range(-1.5..1.5)),
    };
    let u =
        mb::GenVelocity::from_vector(DVector::from_fn(6 + n, |_, _| rng.random_range(-1.0..1.0)));
    Sample { q, u }
}

fn models() -> Vec<(u64, mb::Model)> {
    (0..40u64)
        .map(|seed| {
            let n = 2 + (seed as usize % 11);
            let text = random_tree(seed, n);
            let m = mb::Model::from_urdf_str(&text)
                .unwrap_or_else(|e| panic!("seed {seed}: {e}\n{text}"));
            (seed, m)
        })
        .collect()
}

fn rel_err(a: &DMatrix<f64>, b: &DMatrix<f64>) -> f64 {
    (a - b).amax() / b.amax().max(1.0)
}

/// Configuration advanced by `h` along velocity `u`: r0 + h r0_dot, R0 exp(h [omega_B]x),
/// qm + h um.
fn advance(q: &mb::Configuration, u: &mb::GenVelocity, h: f64) -> mb::Configuration {
    let w = u.base_angular() * h;
    mb::Configuration {
        base_com_inertial: q.base_com_inertial + u.base_linear() * h,
        rot_base_to_inertial: q.rot_base_to_inertial * Rotation3::new(w).into_inner(),
        joint_positions: &q.joint_positions + DVector::from_column_slice(u.joints()) * h,
    }
}

#[test]
fn trees_have_spart_order_and_all_joint_types() {
    let mut seen = std::collections::HashSet::new();
    for (seed, m) in models() {
        // DFS preorder: every link's parent comes before it.
        for (i, l) in m.links().iter().enumerate().skip(1) {
            assert!(l.parent.unwrap().0 < i, "seed {seed}: parent after child");
            seen.insert(l.joint_type.as_str());
        }
        for j in m.joints() {
            assert!((j.axis.norm() - 1.0).abs() < 1e-15, "axes are normalised");
        }
    }
    assert_eq!(seen.len(), 4, "generator covers every joint type: {seen:?}");
}

#[test]
fn h_is_symmetric_positive_definite_and_gives_kinetic_energy() {
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    for (seed, m) in models() {
        let mut d = mb::Data::new(&m);
        for _ in 0..5 {
            let s = random_state(&m, &mut rng);
            let h = mb::crba(&m, &mut d, &s.q).clone();
            assert_eq!(h, h.transpose(), "seed {seed}: H not symmetric");
            let eig = h.clone().symmetric_eigenvalues();
            assert!(
                eig.min() > 0.0,
                "seed {seed}: H not positive definite: {eig}"
            );
            let ke = mb::system_momentum(&m, &mut d, &s.q, &s.u).kinetic_energy;
            let ke_h = 0.5 * s.u.as_vector().dot(&(&h * s.u.as_vector()));
            assert!(
                (ke - ke_h).abs() <= 1e-12 * ke.max(1.0),
                "seed {seed}: KE {ke} vs {ke_h}"
            );
        }
    }
}

#[test]
fn h_dot_equals_c_plus_c_transpose() {
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    for (seed, m) in models() {
        let mut d = mb::Data::new(&m);
        let s = random_state(&m, &mut rng);
        // Fourth-order central difference of H along u.
        let eps = 1e-4;
        let mut hq = |h: f64| mb::crba(&m, &mut d, &advance(&s.q, &s.u, h)).clone();
        let h_dot =
            (hq(-2.0 * eps) - hq(-eps) * 8.0 + hq(eps) * 8.0 - hq(2.0 * eps)) / (12.0 * eps);
        let c = mb::cim(&m, &mut d, &s.q, &s.u).clone();
        let err = rel_err(&(&c + c.transpose()), &h_dot);
        assert!(
            err < 1e-9,
            "seed {seed}: |C + C^T - H_dot| relative {err:e}"
        );
        // C u equals the RNEA velocity-product forces.
        let zero = mb::GenAcceleration::zeros(&m);
        let cu = mb::bias_forces(&m, &mut d, &s.q, &s.u, &zero)
            .as_vector()
            .clone();
        let err = (&c * s.u.as_vector() - &cu).amax() / cu.amax().max(1.0);
        assert!(err < 1e-12, "seed {seed}: C u vs RNEA relative {err:e}");
    }
}

fn random_wrenches(m: &mb::Model, rng: &mut ChaCha8Rng) -> Vec<mb::LinkWrench> {
    m.links()
        .iter()
        .map(|_| mb::LinkWrench {
            torque_inertial: Vector3::new(
                rng.random_range(-5.0..5.0),
                rng.random_range(-5.0..5.0),
                rng.random_range(-5.0..5.0),
            ),
            force_inertial: Vector3::new(
                rng.random_range(-20.0..20.0),
                rng.random_range(-20.0..20.0),
                rng.random_range(-20.0..20.0),
            ),
        })
        .collect()
}

#[test]
fn forward_dynamics_inverts_inverse_dynamics_with_external_wrenches() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    for (seed, m) in models() {
        let mut d = mb::Data::new(&m);
        let mut jac = DMatrix::zeros(6, m.n_dof());
        for _ in 0..5 {
            let s = random_state(&m, &mut rng);
            let ext = random_wrenches(&m, &mut rng);
            let udot = mb::GenAcceleration::from_vector(DVector::from_fn(m.n_dof(), |_, _| {
                rng.random_range(-3.0..3.0)
            }));
            let tau = mb::rnea(&m, &mut d, &s.q, &s.u, &udot, Some(&ext)).clone();
            let back = mb::aba(&m, &mut d, &s.q, &s.u, &tau, Some(&ext)).clone();
            let err = (back.as_vector() - udot.as_vector()).amax() / udot.as_vector().amax();
            assert!(
                err < 1e-9,
                "seed {seed}: FD(ID(udot)) relative error {err:e}"
            );
            // ID = H udot + C u - sum_l J_l^T w_l, J_l at the link CoM.
            let h = mb::crba(&m, &mut d, &s.q).clone();
            let c = mb::cim(&m, &mut d, &s.q, &s.u).clone();
            let mut expect = &h * udot.as_vector() + &c * s.u.as_vector();
            for (li, w) in ext.iter().enumerate() {
                let id = mb::LinkId(li);
                let com = m.link(id).com_in_link;
                mb::point_jacobian(&m, &d, id, &com, &mut jac);
                let wv = DVector::from_iterator(
                    6,
                    w.torque_inertial
                        .iter()
                        .chain(w.force_inertial.iter())
                        .copied(),
                );
                expect -= jac.transpose() * wv;
            }
            let err = (tau.as_vector() - &expect).amax() / expect.amax().max(1.0);
            assert!(
                err < 1e-12,
                "seed {seed}: ID vs H udot + C u - J^T w: {err:e}"
            );
        }
    }
}

#[test]
fn jacobian_maps_u_to_point_twists_and_matches_finite_differences() {
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    for (seed, m) in models() {
        let mut d = mb::Data::new(&m);
        let s = random_state(&m, &mut rng);
        let mut jac = DMatrix::zeros(6, m.n_dof());
        let last = mb::LinkId(m.links().len() - 1);
        let p = Vector3::new(0.1, -0.2, 0.3);
        mb::forward_kinematics(&m, &mut d, &s.q);
        mb::velocities(&m, &mut d, &s.u);
        mb::point_jacobian(&m, &d, last, &p, &mut jac);
        let tw = mb::point_twist(&m, &d, last, &p);
        let ju = &jac * s.u.as_vector();
        for r in 0..3 {
            assert!((ju[r] - tw.ang[r]).abs() < 1e-13);
            assert!((ju[3 + r] - tw.lin[r]).abs() < 1e-13);
        }
        let mut pos = |h: f64| {
            mb::forward_kinematics(&m, &mut d, &advance(&s.q, &s.u, h));
            let (rot, o) = mb::link_pose(&m, &d, last);
            o + rot * p
        };
        let eps = 1e-4;
        let v_fd =
            (pos(-2.0 * eps) - pos(-eps) * 8.0 + pos(eps) * 8.0 - pos(2.0 * eps)) / (12.0 * eps);
        assert!(
            (v_fd - tw.lin).amax() < 1e-9 * tw.lin.amax().max(1.0),
            "seed {seed}: point velocity {} vs finite difference {}",
            tw.lin,
            v_fd
        );
    }
}

#[test]
fn momentum_is_conserved_along_free_floating_rk4_motion() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    for (seed, m) in models().into_iter().take(12) {
        let mut d = mb::Data::new(&m);
        let s = random_state(&m, &mut rng);
        let n = m.n_joints();
        // Internal joint torques only: P and L about the origin are conserved.
        let mut tau = mb::GenForce::zeros(&m);
        for (k, t) in tau.joints_mut().iter_mut().enumerate() {
            *t = 2.0 * ((k + 1) as f64).sin();
        }
        let dt = 1e-3;
        let mut st = common::FreeState {
            quat: UnitQuaternion::from_matrix(&s.q.rot_base_to_inertial),
            r0: s.q.base_com_inertial,
            qm: s.q.joint_positions.clone(),
            u: s.u.clone(),
        };
        let m0 = mb::system_momentum(&m, &mut d, &st.configuration(), &st.u);
        for step in 0..500 {
            st = common::rk4_step(&m, &mut d, &st, step as f64 * dt, dt, &|_| tau.clone());
        }
        let m1 = mb::system_momentum(&m, &mut d, &st.configuration(), &st.u);
        let scale_p = m0.linear.amax().max(1.0);
        let scale_l = m0.angular_about_origin.amax().max(1.0);
        let dp = (m1.linear - m0.linear).amax() / scale_p;
        let dl = (m1.angular_about_origin - m0.angular_about_origin).amax() / scale_l;
        assert!(
            dp < 1e-9 && dl < 1e-9,
            "seed {seed} (n = {n}): momentum drift P {dp:e}, L {dl:e}"
        );
    }
}

#[test]
fn energy_is_conserved_without_actuation() {
    let mut rng = ChaCha8Rng::seed_from_u64(6);
    for (seed, m) in models().into_iter().take(12) {
        let mut d = mb::Data::new(&m);
        let s = random_state(&m, &mut rng);
        let zero = mb::GenForce::zeros(&m);
        let mut st = common::FreeState {
            quat: UnitQuaternion::from_matrix(&s.q.rot_base_to_inertial),
            r0: s.q.base_com_inertial,
            qm: s.q.joint_positions.clone(),
            u: s.u.clone(),
        };
        let e0 = mb::system_momentum(&m, &mut d, &st.configuration(), &st.u).kinetic_energy;
        for step in 0..500 {
            st = common::rk4_step(&m, &mut d, &st, step as f64 * 1e-3, 1e-3, &|_| zero.clone());
        }
        let e1 = mb::system_momentum(&m, &mut d, &st.configuration(), &st.u).kinetic_energy;
        let drift = (e1 - e0).abs() / e0;
        assert!(drift < 1e-9, "seed {seed}: kinetic energy drift {drift:e}");
    }
}

#[test]
fn point_acceleration_is_j_udot_plus_jdot_u() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    for (seed, m) in models() {
        let mut d = mb::Data::new(&m);
        let s = random_state(&m, &mut rng);
        let last = mb::LinkId(m.links().len() - 1);
        let p = Vector3::new(0.05, 0.1, -0.2);
        let mut jac = DMatrix::zeros(6, m.n_dof());
        // J_dot u by finite differences of J(q(t)) u along q(t) = advance(q, u, t).
        let mut ju = |h: f64| {
            mb::forward_kinematics(&m, &mut d, &advance(&s.q, &s.u, h));
            mb::point_jacobian(&m, &d, last, &p, &mut jac);
            &jac * s.u.as_vector()
        };
        let eps = 1e-4;
        let jdot_u =
            (ju(-2.0 * eps) - ju(-eps) * 8.0 + ju(eps) * 8.0 - ju(2.0 * eps)) / (12.0 * eps);
        let udot = mb::GenAcceleration::from_vector(DVector::from_fn(m.n_dof(), |_, _| {
            rng.random_range(-2.0..2.0)
        }));
        mb::forward_kinematics(&m, &mut d, &s.q);
        mb::velocities(&m, &mut d, &s.u);
        mb::point_jacobian(&m, &d, last, &p, &mut jac);
        mb::accelerations(&m, &mut d, &udot);
        let a = mb::point_acceleration(&m, &d, last, &p);
        let expect = &jac * udot.as_vector() + &jdot_u;
        let got = DVector::from_iterator(6, a.ang.iter().chain(a.lin.iter()).copied());
        let err = (&got - &expect).amax() / expect.amax().max(1.0);
        assert!(
            err < 1e-8,
            "seed {seed}: point acceleration vs J udot + J_dot u: {err:e}"
        );
    }
}
