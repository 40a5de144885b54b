//! Contact dynamics against impact theory and the conservation laws: a sphere (the
//! servicer, a single body) strikes the target's end face, slides on it under a load, or
//! passes by it. Orbital dynamics are off, so the two free bodies feel only each other.
mod common;

use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use spacehil_interface::{Command, EventKind, Truth};
use spacehil_plant::Plant;

/// A solid sphere of radius 0.1 m and 10 kg (inertia `i`), with a spherical collision shape.
fn sphere_urdf(i: f64) -> String {
    format!(
        r#"<?xml version="1.0"?>
<robot name="ball">
  <link name="ball">
    <inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="10"/>
      <inertia ixx="{i}" ixy="0" ixz="0" iyy="{i}" iyz="0" izz="{i}"/></inertial>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><sphere radius="0.1"/></geometry></collision>
  </link>
</robot>
"#
    )
}

const TARGET_INERTIA: [f64; 3] = [1200.0, 900.0, 500.0];

/// The sphere at `pos` with `vel` (O), the target (axis z, end face at z = 1.5) at rest,
/// `extra` appended (contact law, disturbances).
fn scene(
    tag: &str,
    sphere_inertia: f64,
    pos: [f64; 3],
    vel: [f64; 3],
    target_mass: f64,
    extra: &str,
) -> spacehil_config::Scenario {
    // A heavy target is a fixed plate: at rest, its inertia scaled with its mass.
    let spin = if target_mass > 1e6 {
        [0.0; 3]
    } else {
        [0.2, 0.1, -0.3]
    };
    let inertia = TARGET_INERTIA.map(|i| i * target_mass / 1000.0);
    common::scenario(
        tag,
        Some(&sphere_urdf(sphere_inertia)),
        &format!(
            r#"[run]
robot = "ROBOT"
dt_ns = 1_000_000
control_period_ns = 10_000_000
duration_s = 2.0
[orbit]
perigee_altitude_m = 500_000.0
dynamics = false
[servicer]
position_lvlh_m = {pos:?}
velocity_lvlh_m_s = {vel:?}
angular_velocity_body_deg_s = [1.0, -2.0, 0.5]
[target]
radius_m = 1.0
length_m = 3.0
mass_kg = {target_mass:?}
inertia_kg_m2 = {inertia:?}
angular_velocity_body_deg_s = {spin:?}
[target.capture]
position_m = [0.0, 0.0, 1.5]
{extra}
"#
        ),
    )
}

/// Sphere velocity and target velocity along the face normal (z), from the truth.
fn normal_speeds(tr: &Truth) -> f64 {
    tr.base_velocity_o[2] - tr.target_velocity_o[2]
}

/// Frame O velocity of the servicer (linear momentum / mass) needs the whole truth; the
/// sphere is the base, so `base_velocity_o` is its CoM velocity.
fn run_until(plant: &mut Plant, ticks: usize, mut each: impl FnMut(&Plant)) {
    let cmd = Command::zero(0, 0);
    for _ in 0..ticks {
        plant.step(&cmd);
        each(plant);
    }
}

#[test]
fn a_sphere_leaves_the_plate_with_the_coefficient_of_restitution() {
    for (i, e) in [0.3, 0.6, 0.9].into_iter().enumerate() {
        let law = format!("[contact]\nlaw = {{ restitution = {e}, friction_static = 0.0, friction_dynamic = 0.0 }}");
        let s = scene(
            &format!("restitution{i}"),
            0.04,
            [0.0, 0.0, 1.605],
            [0.0, 0.0, -0.1],
            1000.0,
            &law,
        );
        let mut plant = Plant::new(&s).unwrap();
        let v_in = normal_speeds(plant.truth());
        let mut begins = 0;
        let mut ends = 0;
        run_until(&mut plant, 100, |p| {
            for ev in p.events() {
                begins += (ev.kind == EventKind::ContactBegin as u32) as u32;
                ends += (ev.kind == EventKind::ContactEnd as u32) as u32;
            }
        });
        let v_out = normal_speeds(plant.truth());
        let e_measured = -v_out / v_in;
        let st = &plant.contact().unwrap().stats()[0];
        eprintln!(
            "e = {e}: measured {e_measured:.5} ({:+.3} %), peak force {:.1} N, max penetration {:.3} mm, contact {:.1} ms",
            100.0 * (e_measured / e - 1.0),
            st.peak_normal_force_n,
            1e3 * st.max_penetration_m,
            1e3 * st.contact_s
        );
        assert_eq!((begins, ends), (1, 1), "one impact: one begin, one end");
        assert!(
            (e_measured / e - 1.0).abs() < 0.05,
            "e = {e}: measured {e_measured}"
        );
        assert_eq!(plant.truth().n_contacts, 0, "separated after the impact");
    }
}

#[test]
fn an_oblique_impact_with_friction_conserves_linear_and_angular_momentum() {
    // Off-axis, oblique, both bodies spinning: friction and torques on both.
    let law =
        "[contact]\nlaw = { restitution = 0.5, friction_static = 0.4, friction_dynamic = 0.3 }";
    let m = 1000.0;
    let s = scene(
        "momentum",
        0.04,
        [0.6, -0.3, 1.62],
        [-0.05, 0.04, -0.2],
        m,
        law,
    );
    let mut plant = Plant::new(&s).unwrap();
    let (p0, l0) = common::total_momentum(plant.truth(), m, TARGET_INERTIA);
    let (mut dp, mut dl) = (0.0f64, 0.0f64);
    let mut touched = 0;
    run_until(&mut plant, 60, |pl| {
        let (p, l) = common::total_momentum(pl.truth(), m, TARGET_INERTIA);
        dp = dp.max((p - p0).norm() / p0.norm());
        dl = dl.max((l - l0).norm() / l0.norm());
        touched += pl.truth().n_contacts;
    });
    let tr = plant.truth();
    let dv_target = Vector3::from(tr.target_velocity_o).norm();
    let st = &plant.contact().unwrap().stats()[0];
    eprintln!(
        "oblique impact: |dP|/|P| {dp:.2e}, |dL|/|L| {dl:.2e}; target pushed to {dv_target:.3e} m/s, peak {:.1} N",
        st.peak_normal_force_n
    );
    assert_eq!(st.begins, 1);
    assert!(touched > 0, "the contact shows in the truth");
    assert!(dv_target > 1e-4, "the target was pushed");
    assert!(dp < 1e-9, "linear momentum changes by {dp:e} relative");
    // The impulse the plant reports for the servicer is what the target lost (it started
    // at rest in translation).
    let (impulse, _) = plant.contact_impulse();
    let target_p = Vector3::from(plant.truth().target_velocity_o) * m;
    assert!(
        (impulse + target_p).norm() < 1e-12 * target_p.norm(),
        "{impulse} vs {target_p}"
    );
    assert!(dl < 1e-9, "angular momentum changes by {dl:e} relative");
}

#[test]
fn a_sliding_body_decelerates_by_mu_n_over_m() {
    // Pressed onto a 1e9 kg target at rest by 50 N, sliding at 0.2 m/s along x; a large
    // rotary inertia keeps the sphere from rolling, so it slides until it stops (0.16 s).
    let (k, p, n_load, mu_d, mass) = (1e6f64, 1.5f64, 50.0f64, 0.25, 10.0);
    let depth = (n_load / k).powf(1.0 / p);
    let law = format!(
        "[contact]\nlaw = {{ stiffness = {k:?}, exponent = {p:?}, restitution = 0.3, friction_static = 0.35, friction_dynamic = {mu_d} }}\n\
         [[disturbances]]\nlink = \"ball\"\nforce_n = [0.0, 0.0, -{n_load:?}]\nframe = \"inertial\""
    );
    let s = scene(
        "friction",
        1e4,
        [0.0, 0.0, 1.6 - depth],
        [0.2, 0.0, 0.0],
        1e9,
        &law,
    );
    let mut plant = Plant::new(&s).unwrap();
    let mut samples = Vec::new();
    run_until(&mut plant, 60, |pl| {
        let tr = pl.truth();
        // Slip: the sphere's bottom point against the plate at rest.
        let q = tr.base_q_b_to_o;
        let rot = UnitQuaternion::from_quaternion(Quaternion::new(q[3], q[0], q[1], q[2]));
        let w = rot * Vector3::from(tr.base_rate_b);
        let slip = Vector3::from(tr.base_velocity_o) + w.cross(&Vector3::new(0.0, 0.0, -0.1));
        samples.push((
            tr.header.t_ns as f64 * 1e-9,
            tr.base_velocity_o[0],
            tr.n_contacts,
            slip.norm(),
        ));
    });
    // Over 0.02 s .. 0.12 s (0.175 to 0.05 m/s, >> v_c = 1 mm/s).
    let at = |t: f64| samples.iter().find(|s| (s.0 - t).abs() < 1e-9).unwrap();
    let (a, b) = (at(0.02), at(0.12));
    let decel = -(b.1 - a.1) / (b.0 - a.0);
    let expected = mu_d * n_load / mass;
    eprintln!(
        "sliding: deceleration {decel:.5} m/s^2 vs mu N / m = {expected:.5} ({:+.3} %)",
        100.0 * (decel / expected - 1.0)
    );
    assert!(samples.iter().all(|s| s.2 == 1), "in contact throughout");
    assert!(b.1 > 0.04, "still sliding");
    let last = samples.last().unwrap();
    assert!(
        last.3 < 1e-4,
        "then it sticks (rolls with its spin): slip {} m/s",
        last.3
    );
    assert!(
        (decel / expected - 1.0).abs() < 0.02,
        "deceleration {decel} vs {expected}"
    );
}

#[test]
fn separated_bodies_feel_no_contact_force() {
    // Passes 0.8 mm above the end face, parallel to it: close enough to be sub-stepped,
    // and the same trajectory as without a contact model (to round-off: the sub-steps add
    // up differently).
    let with = scene(
        "apart",
        0.04,
        [-0.5, 0.0, 1.6008],
        [0.1, 0.0, 0.0],
        1000.0,
        "[contact]",
    );
    let without = scene(
        "apart-none",
        0.04,
        [-0.5, 0.0, 1.6008],
        [0.1, 0.0, 0.0],
        1000.0,
        "",
    );
    let (mut a, mut b) = (Plant::new(&with).unwrap(), Plant::new(&without).unwrap());
    let cmd = Command::zero(0, 0);
    let mut near = 0;
    for _ in 0..100 {
        a.step(&cmd);
        b.step(&cmd);
        let (ta, tb) = (a.truth(), b.truth());
        assert_eq!(ta.n_contacts, 0);
        assert_eq!(ta.contact_peak_normal_force_n, 0.0);
        assert_eq!(ta.target_velocity_o, [0.0; 3], "no force on the target");
        let close = |x: [f64; 3], y: [f64; 3]| (0..3).all(|i| (x[i] - y[i]).abs() < 1e-12);
        assert!(close(ta.base_position_o, tb.base_position_o));
        assert!(close(ta.base_velocity_o, tb.base_velocity_o));
        assert!(close(ta.base_rate_b, tb.base_rate_b));
        assert!(close(ta.target_rate_t, tb.target_rate_t));
        near += a.contact_near() as u32;
    }
    assert_eq!(a.contact().unwrap().stats()[0].begins, 0);
    assert_eq!(
        near, 100,
        "0.8 mm away counts as near: sub-stepped, still no force"
    );
}

#[test]
fn contact_runs_are_deterministic() {
    let law =
        "[contact]\nlaw = { restitution = 0.5, friction_static = 0.4, friction_dynamic = 0.3 }";
    let digest = || {
        let s = scene(
            "determinism",
            0.04,
            [0.6, -0.3, 1.62],
            [-0.05, 0.04, -0.2],
            1000.0,
            law,
        );
        let mut plant = Plant::new(&s).unwrap();
        let mut h = spacehil_interface::DIGEST_START;
        run_until(&mut plant, 60, |pl| {
            h = spacehil_interface::digest_message(h, pl.truth());
            h = spacehil_interface::digest_message(h, pl.measurement());
        });
        h
    };
    assert_eq!(digest(), digest());
}

/// A body whose collision is the mesh `file` (written next to the scenario by the caller).
fn mesh_urdf(file: &str) -> String {
    format!(
        r#"<?xml version="1.0"?>
<robot name="probe">
  <link name="probe">
    <inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="10"/>
      <inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="{file}"/></geometry></collision>
  </link>
</robot>
"#
    )
}

fn probe_scenario(
    tag: &str,
    urdf: &str,
    extra: &str,
    files: &[(&str, &[u8])],
) -> spacehil_config::Scenario {
    let dir = common::tempdir(tag);
    for (name, bytes) in files {
        std::fs::write(dir.join(name), bytes).unwrap();
    }
    common::scenario(
        tag,
        Some(urdf),
        &format!(
            r#"[run]
robot = "ROBOT"
dt_ns = 1_000_000
control_period_ns = 10_000_000
duration_s = 1.0
[orbit]
perigee_altitude_m = 500_000.0
dynamics = false
[servicer]
position_lvlh_m = [0.0, 0.0, 1.85]
velocity_lvlh_m_s = [0.0, 0.0, -0.1]
[target]
radius_m = 1.0
length_m = 3.0
mass_kg = 1000.0
[target.capture]
position_m = [0.0, 0.0, 1.5]
{extra}
[contact]
rounding_m = 0.0
"#
        ),
    )
}

/// Binary STL of the tetrahedron (0,0,0) (0.1,0,0) (0,0.1,0) (0,0,-0.1).
fn tetrahedron_stl() -> Vec<u8> {
    let v = [
        [0.0f32, 0.0, 0.0],
        [0.1, 0.0, 0.0],
        [0.0, 0.1, 0.0],
        [0.0, 0.0, -0.1],
    ];
    let faces = [[0, 1, 2], [0, 1, 3], [0, 2, 3], [1, 2, 3]];
    let mut b = vec![0u8; 80];
    b.extend_from_slice(&(faces.len() as u32).to_le_bytes());
    for f in faces {
        b.extend_from_slice(&[0u8; 12]);
        for i in f {
            for x in v[i] {
                b.extend_from_slice(&x.to_le_bytes());
            }
        }
        b.extend_from_slice(&[0u8; 2]);
    }
    b
}

const CUBE_OBJ: &str = "v -0.1 -0.1 -0.1\nv 0.1 -0.1 -0.1\nv 0.1 0.1 -0.1\nv -0.1 0.1 -0.1\n\
v -0.1 -0.1 0.1\nv 0.1 -0.1 0.1\nv 0.1 0.1 0.1\nv -0.1 0.1 0.1\nf 1 2 3 4\n";

#[test]
fn mesh_hulls_touch_where_their_vertices_are() {
    // The probe is an STL tetrahedron whose tip is 0.1 m below its origin; it falls onto an
    // OBJ cube feature whose top is at z = 1.7: first touch with the origin at z = 1.8.
    let s = probe_scenario(
        "mesh",
        &mesh_urdf("tetra.stl"),
        "[[target.features]]\nname = \"cube\"\nshape = \"mesh\"\nmesh = \"cube.obj\"\nposition_m = [0.0, 0.0, 1.6]",
        &[("tetra.stl", &tetrahedron_stl()), ("cube.obj", CUBE_OBJ.as_bytes())],
    );
    let mut plant = Plant::new(&s).unwrap();
    let mut first = None;
    run_until(&mut plant, 100, |p| {
        if first.is_none() && p.truth().n_contacts > 0 {
            first = Some((p.truth().base_position_o[2], p.truth().contact_point_o));
        }
    });
    let (z, point) = first.expect("the probe lands on the cube");
    eprintln!(
        "mesh contact: origin at z = {z:.5} m, point {:?}",
        &point[..3]
    );
    // Within one control period of travel (1 mm) above the exact touch: the tip's vertex
    // is f32 0.1 below the origin.
    let touch = 1.7 + f64::from(0.1f32);
    assert!(
        z < touch && z > touch - 0.0015,
        "first touch with the origin at z = {z}, exact touch at {touch}"
    );
    assert!(
        (point[0].abs() < 1e-6) && (point[1].abs() < 1e-6),
        "at the tip: {point:?}"
    );
    let st = &plant.contact().unwrap().stats()[0];
    assert_eq!(
        plant.contact().unwrap().pair_names()[0],
        ("probe".into(), "target".into())
    );
    assert!(st.begins >= 1);
}

#[test]
fn bad_geometry_is_refused_with_the_file_and_what_is_wrong() {
    let err = |s: &spacehil_config::Scenario| Plant::new(s).err().expect("refused").to_string();
    let missing = probe_scenario("nomesh", &mesh_urdf("missing.stl"), "", &[]);
    let e = err(&missing);
    assert!(
        e.contains("robot.urdf: link \"probe\": mesh ")
            && e.contains("missing.stl: cannot read it"),
        "{e}"
    );
    let flat = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nv 0.5 0.5 0\n";
    let degenerate = probe_scenario(
        "flatmesh",
        &mesh_urdf("flat.obj"),
        "",
        &[("flat.obj", flat.as_bytes())],
    );
    let e = err(&degenerate);
    assert!(
        e.contains("flat.obj: is degenerate: its 5 vertices lie on a line or in a plane"),
        "{e}"
    );
    let three = probe_scenario(
        "fewmesh",
        &mesh_urdf("few.obj"),
        "",
        &[("few.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\n")],
    );
    assert!(err(&three).contains("has 3 vertices; a convex hull needs at least 4"));
    let garbage = probe_scenario(
        "badobj",
        &mesh_urdf("bad.obj"),
        "",
        &[("bad.obj", b"v 0 0 zero\n")],
    );
    assert!(err(&garbage).contains("bad.obj: line 1: expected \"v x y z\""));
    let feature = probe_scenario(
        "flatfeature",
        &mesh_urdf("tetra.stl"),
        "[[target.features]]\nname = \"plate\"\nshape = \"mesh\"\nmesh = \"flat.obj\"",
        &[
            ("tetra.stl", &tetrahedron_stl()),
            ("flat.obj", flat.as_bytes()),
        ],
    );
    let e = err(&feature);
    assert!(
        e.contains("scenario.toml:")
            && e.contains("target.features[0].shape")
            && e.contains("degenerate"),
        "{e}"
    );
    let unknown = probe_scenario(
        "unknownpair",
        &mesh_urdf("tetra.stl"),
        "[[contact.pairs]]\na = \"gripper\"\nb = \"target\"",
        &[("tetra.stl", &tetrahedron_stl())],
    );
    let e = err(&unknown);
    assert!(
        e.contains("contact.pairs[0].a")
            && e.contains("\"gripper\" has no collision shape")
            && e.contains("probe, target/body"),
        "{e}"
    );
}

/// A base with two links: link2 (a ball on a rod) can swing down onto the base, which is
/// two joints away; link1 is joined to both and never checked.
const FOLDING_URDF: &str = r#"<?xml version="1.0"?>
<robot name="folding">
  <link name="base">
    <inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="50"/>
      <inertia ixx="2" ixy="0" ixz="0" iyy="2" iyz="0" izz="2"/></inertial>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><box size="0.6 0.6 0.6"/></geometry></collision>
  </link>
  <joint name="j1" type="revolute">
    <parent link="base"/><child link="link1"/>
    <origin xyz="0 0 0.35" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-3" upper="3" effort="100" velocity="10"/>
  </joint>
  <link name="link1">
    <inertial><origin xyz="0 0 0.25" rpy="0 0 0"/><mass value="5"/>
      <inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.01"/></inertial>
    <collision><origin xyz="0 0 0.25" rpy="0 0 0"/><geometry><cylinder radius="0.04" length="0.4"/></geometry></collision>
  </link>
  <joint name="j2" type="revolute">
    <parent link="link1"/><child link="link2"/>
    <origin xyz="0 0 0.5" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-3" upper="3" effort="100" velocity="10"/>
  </joint>
  <link name="link2">
    <inertial><origin xyz="0 0 0.5" rpy="0 0 0"/><mass value="2"/>
      <inertia ixx="0.02" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.02"/></inertial>
    <collision><origin xyz="0 0 0.5" rpy="0 0 0"/><geometry><sphere radius="0.08"/></geometry></collision>
  </link>
</robot>
"#;

#[test]
fn self_collision_skips_joined_links_and_conserves_the_servicers_momentum() {
    // Far from the target; link2 folds back (j2 from 110 deg at 60 deg/s) onto the base.
    let s = common::scenario(
        "selfcollision",
        Some(FOLDING_URDF),
        r#"[run]
robot = "ROBOT"
dt_ns = 1_000_000
control_period_ns = 10_000_000
duration_s = 2.0
[orbit]
perigee_altitude_m = 500_000.0
dynamics = false
[servicer]
position_lvlh_m = [-20.0, 0.0, 0.0]
[servicer.joint_positions]
j1 = 30.0
j2 = 110.0
[servicer.joint_rates]
j2 = 60.0
[target]
radius_m = 1.0
length_m = 3.0
mass_kg = 1000.0
[target.capture]
position_m = [0.0, 0.0, 1.5]
[limits]
joint_position = false
[contact]
self_collision = true
law = { restitution = 0.5, friction_static = 0.3, friction_dynamic = 0.2 }
"#,
    );
    let mut plant = Plant::new(&s).unwrap();
    let names = plant.contact().unwrap().pair_names().to_vec();
    let has = |a: &str, b: &str| {
        names
            .iter()
            .any(|(x, y)| (x == a && y == b) || (x == b && y == a))
    };
    assert!(has("base", "link2"), "{names:?}");
    assert!(
        !has("base", "link1") && !has("link1", "link2"),
        "joined links are never checked: {names:?}"
    );
    let p0 = Vector3::from(plant.truth().linear_momentum_o);
    let l0 = Vector3::from(plant.truth().angular_momentum_o);
    let (mut dp, mut dl, mut internal) = (0.0f64, 0.0f64, 0);
    run_until(&mut plant, 100, |pl| {
        let tr = pl.truth();
        for i in 0..tr.n_contacts as usize {
            assert!(tr.contact_body_a[i] != u32::MAX && tr.contact_body_b[i] != u32::MAX);
            internal += 1;
        }
        dp = dp.max((Vector3::from(tr.linear_momentum_o) - p0).norm());
        dl = dl.max((Vector3::from(tr.angular_momentum_o) - l0).norm() / l0.norm());
    });
    let st = &plant.contact().unwrap().stats();
    let k = names
        .iter()
        .position(|(a, b)| a == "base" && b == "link2")
        .unwrap();
    eprintln!(
        "self-collision: {} begins, peak {:.1} N; |dP| {dp:.2e} N s, |dL|/|L| {dl:.2e}",
        st[k].begins, st[k].peak_normal_force_n
    );
    assert!(st[k].begins >= 1 && internal > 0, "link2 hits the base");
    // Internal forces: the servicer's momentum does not change (it starts at rest in O
    // apart from the joint rates, so P is measured absolutely).
    assert!(dp < 1e-9 * p0.norm().max(1.0), "P changes by {dp:e}");
    assert!(dl < 1e-9, "L changes by {dl:e} relative");
    assert_eq!(plant.truth().target_velocity_o, [0.0; 3]);
}
