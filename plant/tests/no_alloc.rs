//! A plant step allocates nothing on the heap (counted by a global allocator).

mod common;

use spacehil_interface::Command;
use spacehil_plant::Plant;

use spacehil_testkit::allocations;

#[global_allocator]
static GLOBAL: spacehil_testkit::Counting = spacehil_testkit::Counting;

#[test]
fn plant_step_does_not_allocate() {
    let s = common::default_scenario("alloc", &|t| {
        t + "\n[[disturbances]]\nlink = \"link3\"\nframe = \"body\"\nforce_n = [1.0, 0.0, 0.0]\n"
    });
    let mut plant = Plant::new(&s).unwrap();
    let n = plant.model().n_joints();
    let mut cmd = Command::zero(0, n);
    cmd.joint_effort[0] = 500.0; // saturates: an event is recorded too
    plant.step(&cmd);
    let before = allocations();
    for k in 0..200 {
        cmd.header.tick = k;
        plant.step(&cmd);
        std::hint::black_box(plant.measurement());
    }
    assert_eq!(allocations() - before, 0, "heap allocations in Plant::step");
}

/// Ten sensor faults, every kind among them, and two actuator faults, active from the first
/// stepped tick on (one begins and one ends inside the counted ticks).
const TEN_FAULTS: &str = r#"
[[faults]]
target = "gyro"
kind = "stuck"
at_tick = 1
[[faults]]
target = "joint_encoders[2]"
kind = "off"
at_tick = 1
[[faults]]
target = "joint_rates"
kind = "garbage"
at_tick = 1
[[faults]]
target = "base_position"
kind = "bias"
at_tick = 1
value = 0.1
[[faults]]
target = "joint_torques"
kind = "scale"
at_tick = 1
factor = 2.0
[[faults]]
target = "base_velocity"
kind = "noise"
at_tick = 1
std = 0.01
[[faults]]
target = "star_tracker"
kind = "slow"
at_tick = 1
rate_hz = 2.0
[[faults]]
target = "target_position"
kind = "delayed"
at_tick = 1
ticks = 7
[[faults]]
target = "target_attitude"
kind = "intermittent"
at_tick = 50
probability = 0.3
[[faults]]
target = "joint_encoders[5]"
kind = "bias"
at_tick = 1
duration_s = 0.5
value = 0.01
[[faults]]
target = "joint_motors[1]"
kind = "weak"
at_tick = 1
factor = 0.5
[[faults]]
target = "base_torque"
kind = "stuck_on"
at_tick = 1
value = 0.1
"#;

#[test]
fn plant_step_with_twelve_active_faults_does_not_allocate() {
    let s = common::default_scenario("alloc-faults", &|t| t + TEN_FAULTS);
    assert_eq!(s.spec.faults.len(), 12);
    let mut plant = Plant::new(&s).unwrap();
    let cmd = Command::zero(0, plant.robot().n_joints());
    plant.step(&cmd);
    let before = allocations();
    for k in 1..200 {
        let mut cmd = cmd;
        cmd.header.tick = k;
        plant.step(&cmd);
        std::hint::black_box(plant.measurement());
    }
    assert_eq!(
        allocations() - before,
        0,
        "heap allocations in Plant::step with faults"
    );
    assert_eq!(plant.truth().faults_active.count_ones(), 11, "one ended");
}

#[test]
fn flexible_plant_step_does_not_allocate() {
    let text =
        std::fs::read_to_string(common::repo().join("config/scenarios/motion_sync_flexible.toml"))
            .unwrap();
    let start = text.find("[[flex]]").unwrap();
    let end = start + text[start..].find("\n[montecarlo]").unwrap();
    let flex = text[start..end].to_string();
    // The velocity limit brakes a joint at once, so the Newton matrix gains its terms too.
    let s = common::default_scenario("alloc-flex", &|t| {
        t.replacen(
            "joint7 = 0.0\n",
            "joint7 = 0.0\n\n[servicer.joint_rates]\njoint5 = 200.0\n",
            1,
        ) + "\n"
            + &flex
    });
    let mut plant = Plant::new(&s).unwrap();
    assert!(!plant.elastic_joints().is_empty());
    let mut cmd = Command::zero(0, plant.robot().n_joints());
    cmd.joint_effort[4] = 5.0;
    plant.step(&cmd);
    let before = allocations();
    for k in 1..100 {
        cmd.header.tick = k;
        plant.step(&cmd);
        std::hint::black_box(plant.truth());
    }
    assert_eq!(
        allocations() - before,
        0,
        "heap allocations in a flexible Plant::step"
    );
    assert!(plant.integrator_stats().steps >= 1000);
}

/// A 10 kg, 20 cm block (`extra_collision` added to its shapes) at `z` m on O's z axis,
/// moving at `vx` m/s, against the target's end face (z = 1.5 m, the plate), pressed onto
/// it by `load` N, stepped by `integrator`; `extra` appended (features, the law).
#[allow(clippy::too_many_arguments)]
fn block_on_plate(
    tag: &str,
    integrator: &str,
    extra_collision: &str,
    z: f64,
    vx: f64,
    load: f64,
    extra: &str,
) -> Plant {
    let urdf = format!(
        r#"<?xml version="1.0"?>
<robot name="block">
  <link name="block">
    <inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="10"/>
      <inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><box size="0.2 0.2 0.2"/></geometry></collision>
    {extra_collision}
  </link>
</robot>
"#
    );
    let s = common::scenario(
        tag,
        Some(&urdf),
        &format!(
            r#"[run]
robot = "ROBOT"
dt_ns = 1_000_000
control_period_ns = 10_000_000
duration_s = 2.0
integrator = "{integrator}"
[orbit]
perigee_altitude_m = 500_000.0
[servicer]
position_lvlh_m = [0.0, 0.0, {z:?}]
velocity_lvlh_m_s = [{vx:?}, 0.0, 0.0]
[target]
radius_m = 1.0
length_m = 3.0
mass_kg = 1000.0
[target.capture]
position_m = [0.0, 0.0, 1.5]
[[disturbances]]
link = "block"
force_n = [0.0, 0.0, -{load:?}]
frame = "inertial"
{extra}
"#
        ),
    );
    Plant::new(&s).unwrap()
}

/// Allocations over 100 control periods after a first one.
fn allocations_in_100_steps(plant: &mut Plant, mut each: impl FnMut(&Plant)) -> usize {
    let cmd = Command::zero(0, 0);
    plant.step(&cmd);
    let before = allocations();
    for _ in 0..100 {
        plant.step(&cmd);
        each(plant);
    }
    allocations() - before
}

#[test]
fn plant_step_in_contact_does_not_allocate() {
    // A box pressed onto the target's end face and sliding on it (cuboid against cylinder,
    // a manifold of its four corners with sliding bristles), and a sphere beside it touching
    // a box feature: sub-stepped RK4 with GJK queries and face clipping.
    let sphere = r#"<collision><origin xyz="0.3 0 0.05" rpy="0 0 0"/><geometry><sphere radius="0.05"/></geometry></collision>"#;
    let step = "[[target.features]]\nname = \"step\"\nshape = \"box\"\nsize_m = [0.1, 0.1, 0.1]\n\
                position_m = [0.3, 0.0, 1.5503]\n[contact]";
    // Every integrator: generalized-alpha with the target and the contact's stiffness in
    // its implicit system; Dormand-Prince handing the periods with contact near to RK4.
    for integrator in ["rk4", "generalized_alpha", "dormand_prince"] {
        let tag = format!("alloc-contact-{integrator}");
        let mut plant = block_on_plate(&tag, integrator, sphere, 1.5995, 0.05, 20.0, step);
        let mut touching = 0;
        let n = allocations_in_100_steps(&mut plant, |p| {
            touching = touching.max(p.truth().n_contacts)
        });
        assert_eq!(
            n, 0,
            "heap allocations in Plant::step in contact ({integrator})"
        );
        assert!(
            touching >= 5,
            "the box's four corners and the sphere touch ({touching}, {integrator})"
        );
        assert!(plant.contact_near());
    }
}

#[test]
fn plant_step_with_overlapping_cores_does_not_allocate() {
    // A soft contact and a load that hold a box 6 mm into the plate, deeper than its and
    // the plate's 2 mm roundings: the cores overlap and EPA runs in every evaluation.
    let soft = "[contact]\nlaw = { stiffness = 1e4 }";
    let mut plant = block_on_plate("alloc-overlap", "rk4", "", 1.594, 0.0, 18.6, soft);
    let n = allocations_in_100_steps(&mut plant, |_| {});
    assert_eq!(n, 0, "heap allocations in Plant::step with EPA");
    let overlapped = plant.contact().unwrap().stats()[0].cores_overlapped;
    assert!(
        overlapped > 100,
        "the cores overlapped ({overlapped} observations)"
    );
}
