//! Contact manifolds and stick-slip friction against statics: a box resting on a plate
//! under a load carries it at its corners (force and moment balance, no rocking), and two
//! fingers squeezing a block hold it under any tangential load below `2 mu N` and slip
//! above it. The plate and the block are the target made immovable (1e9 kg); orbital
//! dynamics are off, so the bodies feel only the loads and each other.
mod common;

use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use spacehil_interface::{Command, Truth};
use spacehil_plant::Plant;
use spacehil_testkit::Edit;

const K: f64 = 1e6;
const P: f64 = 1.5;

/// Penetration at which the law's elastic force is `f` [m].
fn depth_for(f: f64) -> f64 {
    (f / K).powf(1.0 / P)
}

/// The contact law. `v_min` is `min_impact_velocity_m_s`: it sets the damping of resting
/// contact, `f_n / v_min` per unit penetration rate at restitution 0.5 and below.
fn law(model: &str, mu_s: f64, mu_d: f64, v_min: f64) -> String {
    format!(
        "[contact]\nmodel = \"{model}\"\nlaw = {{ stiffness = {K:?}, exponent = {P:?}, \
         restitution = 0.5, friction_static = {mu_s:?}, friction_dynamic = {mu_d:?}, \
         min_impact_velocity_m_s = {v_min:?} }}\n"
    )
}

/// A scenario of `robot` against an immovable target of `radius` and `length` (axis z),
/// at rest; the servicer's base at `base_z` on O's z axis, turned by `base_rpy_deg`.
fn rig(
    tag: &str,
    robot: &str,
    (base_z, base_rpy_deg): (f64, [f64; 3]),
    radius: f64,
    length: f64,
    extra: &str,
) -> Plant {
    let s = common::scenario(
        tag,
        Some(robot),
        &format!(
            r#"[run]
robot = "ROBOT"
dt_ns = 1_000_000
control_period_ns = 10_000_000
duration_s = 5.0
[orbit]
perigee_altitude_m = 500_000.0
dynamics = false
[servicer]
position_lvlh_m = [0.0, 0.0, {base_z:?}]
attitude_lvlh_rpy_deg = {base_rpy_deg:?}
[target]
radius_m = {radius:?}
length_m = {length:?}
mass_kg = 1e9
inertia_kg_m2 = [1e9, 1e9, 1e9]
angular_velocity_body_deg_s = [0.0, 0.0, 0.0]
[target.capture]
position_m = [0.0, 0.0, {:?}]
{extra}
"#,
            length / 2.0
        ),
    );
    Plant::new(&s).unwrap_or_else(|e| panic!("{e}"))
}

fn base_rot(tr: &Truth) -> UnitQuaternion<f64> {
    let q = tr.base_q_b_to_o;
    UnitQuaternion::from_quaternion(Quaternion::new(q[3], q[0], q[1], q[2]))
}

fn v3(a: &[f64], i: usize) -> Vector3<f64> {
    Vector3::new(a[3 * i], a[3 * i + 1], a[3 * i + 2])
}

/// A 20 kg box, 0.2 x 0.2 x 0.1 m, its collision box the same.
const BOX_URDF: &str = r#"<?xml version="1.0"?>
<robot name="box">
  <link name="box">
    <inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="20"/>
      <inertia ixx="0.0833" ixy="0" ixz="0" iyy="0.0833" iyz="0" izz="0.1333"/></inertial>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><box size="0.2 0.2 0.1"/></geometry></collision>
  </link>
</robot>
"#;

/// The box pressed onto the plate (the target's end face, z = 1.5) by 100 N through its
/// CoM and 2 N m about x, from rest at the corners' equilibrium penetration, 0.5 mrad off
/// level. Returns the truth after `seconds` and the largest base rate over the last second.
fn resting_box(model: &str, seconds: f64) -> (Truth, f64) {
    let (load, torque) = (100.0, 2.0);
    let z = 1.5 + 0.05 - depth_for(load / 4.0);
    let extra = format!(
        "{}[[disturbances]]\nlink = \"box\"\nforce_n = [0.0, 0.0, -{load:?}]\n\
         torque_nm = [{torque:?}, 0.0, 0.0]\nframe = \"inertial\"\n",
        law(model, 0.5, 0.5, 1e-3)
    );
    // 0.03 deg: 0.5 mrad about x.
    let base = (z, [0.03, 0.0, 0.0]);
    let mut plant = rig(&format!("box-{model}"), BOX_URDF, base, 1.0, 3.0, &extra);
    let cmd = Command::zero(0, 0);
    let ticks = (seconds * 100.0) as usize;
    let mut rate_max: f64 = 0.0;
    for t in 0..ticks {
        plant.step(&cmd);
        if t + 100 >= ticks {
            rate_max = rate_max.max(Vector3::from(plant.truth().base_rate_b).norm());
        }
    }
    (*plant.truth(), rate_max)
}

#[test]
fn a_box_resting_on_a_plate_carries_the_load_at_its_corners_without_rocking() {
    let (load, torque) = (100.0, 2.0);
    let (tr, rate_max) = resting_box("manifold", 8.0);
    let n = tr.n_contacts as usize;
    assert_eq!(n, 4, "a face on a face touches at the four corners");
    let com = Vector3::from(tr.base_position_o);
    let (mut force, mut moment) = (Vector3::zeros(), Vector3::zeros());
    for i in 0..n {
        // The truth gives the force on b, the target; the box feels the opposite.
        let f = -v3(&tr.contact_force_o, i);
        force += f;
        moment += (v3(&tr.contact_point_o, i) - com).cross(&f);
    }
    let tilt = base_rot(&tr).angle();
    eprintln!(
        "resting box: contact force {force:.9?} N, moment {moment:.9?} N m, tilt {:.3} mrad, \
         rate over the last second <= {rate_max:.2e} rad/s",
        1e3 * tilt
    );
    assert!(
        (force - Vector3::new(0.0, 0.0, load)).norm() < 1e-6 * load,
        "force balance"
    );
    assert!(
        (moment + Vector3::new(torque, 0.0, 0.0)).norm() < 1e-6 * torque,
        "moment balance"
    );
    assert!(rate_max < 1e-6, "no rocking: base rate {rate_max} rad/s");
    // The torque shifts load from the +y corners to the -y ones: by torque / 0.098 m (the
    // corners of the 2 mm rounded box), to the box's tilt and drift.
    let mut by_side = [0.0; 2];
    for i in 0..n {
        by_side[(v3(&tr.contact_point_o, i).y > com.y) as usize] -= tr.contact_force_o[3 * i + 2];
    }
    let shift = by_side[0] - by_side[1];
    assert!((shift / (torque / 0.098) - 1.0).abs() < 1e-2, "{by_side:?}");
}

#[test]
fn with_one_point_per_pair_the_same_box_rocks() {
    let (_, rate_max) = resting_box("point", 3.0);
    eprintln!("one point per pair: rate over the last second up to {rate_max:.2e} rad/s");
    assert!(
        rate_max > 1e-3,
        "one point cannot carry the moment: {rate_max} rad/s"
    );
}

/// A 1 kg palm (no collision shape) and two 0.1 kg fingers on prismatic joints along z,
/// their 2 x 2 x 1 cm pads facing each other from z = +-0.05 m (closing as q grows).
const GRIPPER_URDF: &str = r#"<?xml version="1.0"?>
<robot name="gripper">
  <link name="palm">
    <inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="1.0"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
  </link>
  <joint name="upper_joint" type="prismatic">
    <parent link="palm"/><child link="upper"/>
    <origin xyz="0 0 0.05" rpy="0 0 0"/><axis xyz="0 0 -1"/>
    <limit lower="0" upper="0.05" effort="100" velocity="1"/>
  </joint>
  <link name="upper">
    <inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="0.1"/>
      <inertia ixx="1e-5" ixy="0" ixz="0" iyy="1e-5" iyz="0" izz="1e-5"/></inertial>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><box size="0.02 0.02 0.01"/></geometry></collision>
  </link>
  <joint name="lower_joint" type="prismatic">
    <parent link="palm"/><child link="lower"/>
    <origin xyz="0 0 -0.05" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="0" upper="0.05" effort="100" velocity="1"/>
  </joint>
  <link name="lower">
    <inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="0.1"/>
      <inertia ixx="1e-5" ixy="0" ixz="0" iyy="1e-5" iyz="0" izz="1e-5"/></inertial>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><box size="0.02 0.02 0.01"/></geometry></collision>
  </link>
</robot>
"#;

/// Squeezes the block (the target: a 3 cm radius, 4 cm long cylinder, its end faces at
/// z = +-0.02 m) with `squeeze` N per finger, then pulls the palm along x with `ratio`
/// times `2 mu_s squeeze`, in 2 % stairs every 20 ms from 0.1 s on. Returns the palm's x
/// over 0.5 s after the last stair, (t, x) every tick, and the contact points then.
fn squeeze(model: &str, mu_s: f64, mu_d: f64, ratio: f64) -> (Vec<(f64, f64)>, u32) {
    let squeeze_n = 20.0;
    let load = ratio * 2.0 * mu_s * squeeze_n;
    let stairs = 50;
    // The fingers are light (0.1 kg): resting contact damped as at 5 cm/s is near critical,
    // where the default 1 mm/s would make it too stiff for the 50 us sub-step.
    let mut extra = law(model, mu_s, mu_d, 0.05);
    for i in 0..stairs {
        extra += &format!(
            "[[disturbances]]\nlink = \"palm\"\nforce_n = [{:?}, 0.0, 0.0]\nframe = \"inertial\"\nstart_s = {:?}\n",
            load / stairs as f64,
            0.1 + 0.02 * i as f64
        );
    }
    // Each pad's face starts at its equilibrium penetration, shared by its 4 corners.
    let q0 = 0.05 - 0.005 - 0.02 + depth_for(squeeze_n / 4.0);
    extra = extra.edit(
        "[contact]",
        &format!(
            "[servicer.joint_positions]\nupper_joint = {q0:?}\nlower_joint = {q0:?}\n[contact]"
        ),
    );
    let mut plant = rig(
        &format!("squeeze-{model}-{ratio}"),
        GRIPPER_URDF,
        (0.0, [0.0; 3]),
        0.03,
        0.04,
        &extra,
    );
    let mut cmd = Command::zero(0, 2);
    cmd.joint_effort[0] = squeeze_n;
    cmd.joint_effort[1] = squeeze_n;
    let mut xs = Vec::new();
    let end = 0.1 + 0.02 * stairs as f64;
    for _ in 0..((end + 0.5) * 100.0) as usize {
        plant.step(&cmd);
        let tr = plant.truth();
        let t = tr.header.t_ns as f64 * 1e-9;
        if t >= end - 1e-9 {
            xs.push((t, tr.base_position_o[0]));
        }
    }
    (xs, plant.truth().n_contacts)
}

#[test]
fn two_fingers_hold_a_block_below_mu_n_and_slip_above_it() {
    let mu = 0.4;
    let (held, points) = squeeze("manifold", mu, mu, 0.98);
    assert_eq!(points, 8, "each pad touches the block at its four corners");
    let moved = held.last().unwrap().1 - held[0].1;
    let (slid, _) = squeeze("manifold", mu, mu, 1.02);
    // 0.3 s: the pads slide 12 mm of the 20 mm they can before leaving the block's face.
    let slid_by = slid[30].1 - slid[0].1;
    // Above the threshold the palm (1.2 kg in all) accelerates at (F - 2 mu N) / m.
    let expected = 0.5 * (0.02 * 2.0 * mu * 20.0 / 1.2) * 0.3f64.powi(2);
    eprintln!(
        "squeeze: at 0.98 x 2 mu N the palm moved {:.3} um in 0.5 s; at 1.02 x it slid \
         {:.2} mm in 0.3 s (sliding at mu N: {:.2} mm)",
        1e6 * moved,
        1e3 * slid_by,
        1e3 * expected
    );
    assert!(moved.abs() < 1e-6, "held: no creep ({moved} m)");
    assert!(slid_by > 0.5 * expected, "slipped: {slid_by} m");
    assert!(slid_by < 1.5 * expected, "slid at mu_d N: {slid_by} m");
}

#[test]
fn a_sliding_grip_pulls_at_the_dynamic_coefficient() {
    // mu_s 0.5, mu_d 0.4: the load at 1.02 x 2 mu_s N breaks the grip, which then slides
    // against 2 mu_d N: the palm accelerates at (F - 2 mu_d N) / m, 3.7 m/s^2, and its
    // pads leave the block's face 0.1 s later.
    let (mu_s, mu_d, squeeze_n, mass) = (0.5, 0.4, 20.0, 1.2);
    let (xs, _) = squeeze("manifold", mu_s, mu_d, 1.02);
    let load = 1.02 * 2.0 * mu_s * squeeze_n;
    let expected = (load - 2.0 * mu_d * squeeze_n) / mass;
    // x(t) = x0 + v0 t + a t^2 / 2 through the samples at 20, 50 and 80 ms.
    let (t0, x0) = xs[2];
    let pts: Vec<(f64, f64)> = xs[2..9].iter().map(|(t, x)| (t - t0, x - x0)).collect();
    let mid = pts[pts.len() / 2];
    let end = *pts.last().unwrap();
    // Two equations in v0 and a.
    let a = 2.0 * (end.1 / end.0 - mid.1 / mid.0) / (end.0 - mid.0);
    eprintln!(
        "sliding grip: acceleration {a:.5} m/s^2 vs (F - 2 mu_d N) / m = {expected:.5} ({:+.3} %)",
        100.0 * (a / expected - 1.0)
    );
    assert!((a / expected - 1.0).abs() < 0.02, "{a} vs {expected}");
}

#[test]
fn the_point_model_creeps_under_the_same_grip() {
    let (held, _) = squeeze("point", 0.4, 0.4, 0.98);
    let moved = held.last().unwrap().1 - held[0].1;
    eprintln!(
        "point model at 0.98 x 2 mu N: the palm crept {:.2} mm in 0.5 s",
        1e3 * moved
    );
    assert!(moved > 1e-4, "regularised friction creeps: {moved} m");
}

#[test]
fn points_beyond_what_the_truth_carries_are_counted() {
    // Three 0.2 m boxes side by side on one 30 kg link, pressed onto the plate: 12 corners
    // touch, the truth carries 8 and the plant counts the ticks it cut.
    let boxes: String = [-0.3, 0.0, 0.3]
        .iter()
        .map(|x| {
            format!(
                r#"<collision><origin xyz="{x} 0 0" rpy="0 0 0"/><geometry><box size="0.2 0.2 0.1"/></geometry></collision>"#
            )
        })
        .collect();
    let urdf = BOX_URDF
        .edit(
            r#"<collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><box size="0.2 0.2 0.1"/></geometry></collision>"#,
            &boxes,
        )
        .edit(r#"<mass value="20"/>"#, r#"<mass value="30"/>"#);
    let load = 120.0;
    let z = 1.5 + 0.05 - depth_for(load / 12.0);
    let extra = format!(
        "{}[[disturbances]]\nlink = \"box\"\nforce_n = [0.0, 0.0, -{load:?}]\nframe = \"inertial\"\n",
        law("manifold", 0.5, 0.5, 1e-3)
    );
    let mut plant = rig("cut", &urdf, (z, [0.0; 3]), 1.0, 3.0, &extra);
    let cmd = Command::zero(0, 0);
    for _ in 0..20 {
        plant.step(&cmd);
    }
    assert_eq!(
        plant.contact().unwrap().points().len(),
        12,
        "every corner touches"
    );
    assert_eq!(
        plant.truth().n_contacts as usize,
        spacehil_interface::MAX_CONTACTS
    );
    assert_eq!(
        plant.contact_ticks_cut(),
        21,
        "every tick was cut, tick 0 too"
    );
}
