//! Same scenario and seed: bit-identical truth and measurements; another seed: other noise.

mod common;

use spacehil_interface::Command;
use spacehil_plant::Plant;
use spacehil_testkit::Edit;

fn run(
    seed: u64,
    steps: usize,
) -> (
    Vec<spacehil_interface::Truth>,
    Vec<spacehil_interface::Measurement>,
) {
    let s = common::default_scenario(&format!("det{seed}"), &|t| {
        t.edit("seed = 1", &format!("seed = {seed}"))
    });
    let mut plant = Plant::new(&s).unwrap();
    let n = plant.model().n_joints();
    let mut truths = vec![*plant.truth()];
    let mut meas = vec![*plant.measurement()];
    let ticks = steps / plant.steps_per_control() as usize;
    for k in 0..ticks {
        let mut cmd = Command::zero(k as u64, n);
        for (i, e) in cmd.joint_effort[..n].iter_mut().enumerate() {
            *e = 5.0 * ((k as f64) * 0.01 + i as f64).sin();
        }
        cmd.base_torque_b = [0.5, -0.2, 0.1];
        plant.step(&cmd);
        truths.push(*plant.truth());
        meas.push(*plant.measurement());
    }
    (truths, meas)
}

#[test]
fn same_seed_gives_bit_identical_streams_over_10k_steps() {
    let (t1, m1) = run(7, 10_000);
    let (t2, m2) = run(7, 10_000);
    assert_eq!(t1.len(), 1001);
    for k in 0..t1.len() {
        assert!(
            format!("{:?}", t1[k]) == format!("{:?}", t2[k]),
            "truth differs at tick {k}"
        );
        assert!(
            format!("{:?}", m1[k]) == format!("{:?}", m2[k]),
            "measurement differs at tick {k}"
        );
    }
    let (t3, m3) = run(8, 10_000);
    assert_eq!(
        format!("{:?}", t1[1000]),
        format!("{:?}", t3[1000]),
        "the seed moves only the sensors"
    );
    assert_ne!(
        format!("{:?}", m1[1000]),
        format!("{:?}", m3[1000]),
        "another seed, other noise"
    );
}
