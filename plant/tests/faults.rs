//! Sensor faults (`[[faults]]`): each kind on one target, the faulted plant flown with the
//! same commands as a clean one. Outside a fault, and on the channels it does not touch,
//! the two Measurements are bit-identical (a fault has its own random stream); inside, the
//! flight software sees exactly what the kind says.

mod common;

use spacehil_interface::{Command, EventKind, Measurement, SensorId, Truth};
use spacehil_plant::Plant;

const TICKS: u64 = 300;
/// The faults below start at 1.0 s and last 1.0 s: ticks 100 to 199 (10 ms control).
const START: u64 = 100;
const END: u64 = 200;

struct Flight {
    measurements: Vec<Measurement>,
    truths: Vec<Truth>,
    events: Vec<(u64, u32, u32, String)>,
}

/// The default scenario with `faults` (TOML `[[faults]]` entries) appended, flown for
/// [`TICKS`] ticks with a fixed, joint-exciting command sequence ([`commanded`]).
fn fly(tag: &str, faults: &str) -> Flight {
    let s = common::default_scenario(tag, &|t| format!("{t}\n{faults}"));
    let mut plant = Plant::new(&s).unwrap_or_else(|e| panic!("{e}"));
    let n = plant.robot().n_joints();
    let mut f = Flight {
        measurements: vec![*plant.measurement()],
        truths: vec![*plant.truth()],
        events: Vec::new(),
    };
    for k in 0..TICKS {
        let mut cmd = Command::zero(k, n);
        for i in 0..n {
            cmd.joint_effort[i] = commanded(k, i);
        }
        plant.step(&cmd);
        f.measurements.push(*plant.measurement());
        f.truths.push(*plant.truth());
        for e in plant.events() {
            let text = spacehil_interface::name_str(&e.text);
            f.events.push((e.header.tick, e.kind, e.index, text));
        }
    }
    f
}

fn fault(target: &str, kind: &str, extra: &str) -> String {
    format!("[[faults]]\ntarget = \"{target}\"\nkind = \"{kind}\"\nat_s = 1.0\nduration_s = 1.0\n{extra}\n")
}

fn faulted(tick: u64) -> bool {
    (START..END).contains(&tick)
}

/// Bits of an f64 slice, for bit-identical comparisons.
fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

#[test]
fn off_holds_the_last_sample_marks_it_stale_and_stops_its_clock() {
    let clean = fly("off_clean", "");
    let f = fly("off", &fault("gyro", "off", ""));
    let last = &clean.measurements[START as usize - 1];
    for (k, (c, m)) in clean.measurements.iter().zip(&f.measurements).enumerate() {
        let k = k as u64;
        if faulted(k) {
            assert_eq!(bits(&m.base_rate_b), bits(&last.base_rate_b), "tick {k}");
            assert_eq!(
                m.base_rate_t_ns, last.base_rate_t_ns,
                "tick {k}: the age grows"
            );
            assert_eq!(m.stale[SensorId::Gyro as usize], 0b111, "tick {k}");
        } else {
            assert_eq!(bits(&m.base_rate_b), bits(&c.base_rate_b), "tick {k}");
            assert_eq!(m.base_rate_t_ns, c.base_rate_t_ns, "tick {k}");
            assert_eq!(m.stale, [0; 9], "tick {k}");
        }
        // Every other sensor is untouched.
        assert_eq!(bits(&m.joint_position), bits(&c.joint_position), "tick {k}");
        assert_eq!(bits(&m.base_q_b_to_o), bits(&c.base_q_b_to_o), "tick {k}");
    }
}

#[test]
fn off_on_one_channel_holds_only_that_channel() {
    let clean = fly("off1_clean", "");
    let f = fly("off1", &fault("joint_encoders[2]", "off", ""));
    let held = clean.measurements[START as usize - 1].joint_position[2];
    for (k, (c, m)) in clean.measurements.iter().zip(&f.measurements).enumerate() {
        let k = k as u64;
        let stale = m.stale[SensorId::JointEncoders as usize];
        assert_eq!(m.joint_position_t_ns, c.joint_position_t_ns, "tick {k}");
        for i in 0..7 {
            if faulted(k) && i == 2 {
                assert_eq!(m.joint_position[i].to_bits(), held.to_bits(), "tick {k}");
            } else {
                assert_eq!(
                    m.joint_position[i].to_bits(),
                    c.joint_position[i].to_bits(),
                    "tick {k} joint {i}"
                );
            }
        }
        assert_eq!(stale, if faulted(k) { 1 << 2 } else { 0 }, "tick {k}");
    }
}

#[test]
fn stuck_repeats_the_last_value_bit_for_bit_as_if_fresh() {
    let clean = fly("stuck_clean", "");
    let f = fly("stuck", &fault("star_tracker", "stuck", ""));
    let held = clean.measurements[START as usize - 1].base_q_b_to_o;
    for (k, (c, m)) in clean.measurements.iter().zip(&f.measurements).enumerate() {
        let k = k as u64;
        if faulted(k) {
            assert_eq!(bits(&m.base_q_b_to_o), bits(&held), "tick {k}");
        } else {
            assert_eq!(bits(&m.base_q_b_to_o), bits(&c.base_q_b_to_o), "tick {k}");
        }
        // Its clock goes on, and nothing is stale: a stuck sensor looks healthy.
        assert_eq!(m.base_q_t_ns, c.base_q_t_ns, "tick {k}");
        assert_eq!(m.stale, [0; 9], "tick {k}");
    }
    // The star tracker samples at 10 Hz: its value changed between samples in the clean run.
    let clean_changes = (START..END)
        .filter(|&k| clean.measurements[k as usize].base_q_b_to_o != held)
        .count();
    assert!(clean_changes > 50, "{clean_changes}");
}

#[test]
fn garbage_draws_from_the_range_on_its_channel_only() {
    let clean = fly("garbage_clean", "");
    let f = fly(
        "garbage",
        &fault("joint_rates[1]", "garbage", "range = [-2.0, 2.0]"),
    );
    let mut distinct = std::collections::BTreeSet::new();
    for (k, (c, m)) in clean.measurements.iter().zip(&f.measurements).enumerate() {
        let k = k as u64;
        for i in 0..7 {
            if faulted(k) && i == 1 {
                let v = m.joint_rate[1];
                assert!((-2.0..2.0).contains(&v), "tick {k}: {v}");
                assert_ne!(v, c.joint_rate[1], "tick {k}");
                distinct.insert(v.to_bits());
            } else {
                assert_eq!(
                    m.joint_rate[i].to_bits(),
                    c.joint_rate[i].to_bits(),
                    "tick {k}"
                );
            }
        }
        assert_eq!(m.stale, [0; 9], "tick {k}");
    }
    // A new value at every sample (joint rates sample every tick).
    assert_eq!(distinct.len(), (END - START) as usize);
}

#[test]
fn bias_and_scale_are_exact_offsets_and_factors() {
    let clean = fly("bias_clean", "");
    let two = format!(
        "{}{}",
        fault("base_position", "bias", "value = 0.25"),
        fault("joint_torques", "scale", "factor = 3.0")
    );
    let f = fly("bias", &two);
    for (k, (c, m)) in clean.measurements.iter().zip(&f.measurements).enumerate() {
        let k = k as u64;
        for a in 0..3 {
            let expect = if faulted(k) {
                c.base_position_o[a] + 0.25
            } else {
                c.base_position_o[a]
            };
            assert_eq!(m.base_position_o[a].to_bits(), expect.to_bits(), "tick {k}");
        }
        for i in 0..7 {
            let expect = if faulted(k) {
                c.joint_effort[i] * 3.0
            } else {
                c.joint_effort[i]
            };
            assert_eq!(m.joint_effort[i].to_bits(), expect.to_bits(), "tick {k}");
        }
    }
}

#[test]
fn noise_adds_the_given_standard_deviation() {
    let clean = fly("noise_clean", "");
    let f = fly("noise", &fault("joint_encoders", "noise", "std = 0.01"));
    let mut d = Vec::new();
    for (k, (c, m)) in clean.measurements.iter().zip(&f.measurements).enumerate() {
        for i in 0..7 {
            let e = m.joint_position[i] - c.joint_position[i];
            if faulted(k as u64) {
                d.push(e);
            } else {
                assert_eq!(e, 0.0, "tick {k}");
            }
        }
    }
    let n = d.len() as f64;
    let mean = d.iter().sum::<f64>() / n;
    let std = (d.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
    assert!(mean.abs() < 5.0 * 0.01 / n.sqrt(), "mean {mean}");
    assert!(
        (std - 0.01).abs() < 5.0 * 0.01 / (2.0 * n).sqrt(),
        "std {std}"
    );
}

#[test]
fn slow_passes_only_the_samples_of_the_lower_rate() {
    let clean = fly("slow_clean", "");
    let f = fly("slow", &fault("gyro", "slow", "rate_hz = 4.0"));
    let mut fresh = 0;
    for (k, (c, m)) in clean.measurements.iter().zip(&f.measurements).enumerate() {
        let k = k as u64;
        let stale = m.stale[SensorId::Gyro as usize];
        if faulted(k) && c.base_rate_t_ns % 250_000_000 != 0 {
            assert_eq!(stale, 0b111, "tick {k}");
            assert_eq!(
                m.base_rate_t_ns % 250_000_000,
                0,
                "tick {k}: the held sample is one of the 4 Hz grid"
            );
        } else {
            assert_eq!(stale, 0, "tick {k}");
            assert_eq!(bits(&m.base_rate_b), bits(&c.base_rate_b), "tick {k}");
            fresh += faulted(k) as usize;
        }
    }
    assert_eq!(fresh, 4, "1 s at 4 Hz");
}

#[test]
fn delayed_gives_the_sample_of_n_ticks_before() {
    let clean = fly("delayed_clean", "");
    let f = fly("delayed", &fault("target_position", "delayed", "ticks = 5"));
    for (k, (c, m)) in clean.measurements.iter().zip(&f.measurements).enumerate() {
        let k = k as u64;
        let expect = if faulted(k) {
            &clean.measurements[k as usize - 5]
        } else {
            c
        };
        assert_eq!(
            bits(&m.target_position_b),
            bits(&expect.target_position_b),
            "tick {k}"
        );
        assert_eq!(
            m.target_position_t_ns, expect.target_position_t_ns,
            "tick {k}"
        );
    }
}

#[test]
fn intermittent_drops_samples_with_its_probability_from_its_own_stream() {
    let clean = fly("inter_clean", "");
    let spec = fault("joint_encoders", "intermittent", "probability = 0.5");
    let f = fly("inter", &spec);
    let again = fly("inter_again", &spec);
    let mut dropped = 0;
    for (k, (c, m)) in clean.measurements.iter().zip(&f.measurements).enumerate() {
        let stale = m.stale[SensorId::JointEncoders as usize];
        if stale != 0 {
            assert!(faulted(k as u64), "tick {k}");
            assert_eq!(stale, 0x7f, "tick {k}: all seven channels");
            let prev = &f.measurements[k - 1];
            assert_eq!(
                bits(&m.joint_position),
                bits(&prev.joint_position),
                "tick {k}"
            );
            assert_eq!(m.joint_position_t_ns, prev.joint_position_t_ns, "tick {k}");
            dropped += 1;
        } else {
            assert_eq!(bits(&m.joint_position), bits(&c.joint_position), "tick {k}");
        }
    }
    // 100 draws of p = 0.5: within 5 sigma (5).
    assert!((25..=75).contains(&dropped), "{dropped} of 100 dropped");
    for (a, b) in f.measurements.iter().zip(&again.measurements) {
        assert_eq!(
            spacehil_interface::bytes_of(a),
            spacehil_interface::bytes_of(b),
            "seeded"
        );
    }
}

#[test]
fn a_fault_is_an_event_when_it_begins_and_ends_and_a_bit_in_the_truth() {
    let two = format!(
        "{}[[faults]]\ntarget = \"gyro\"\nkind = \"stuck\"\nat_tick = 250\n",
        fault("base_velocity", "off", "")
    );
    let f = fly("events", &two);
    let faults: Vec<_> = f
        .events
        .iter()
        .filter(|e| [EventKind::FaultBegin as u32, EventKind::FaultEnd as u32].contains(&e.1))
        .collect();
    assert_eq!(faults.len(), 3, "{faults:?}");
    assert_eq!(faults[0].0, START);
    assert_eq!(faults[0].1, EventKind::FaultBegin as u32);
    assert_eq!(
        faults[0].3,
        "fault 0 began: base_velocity off, until 2.000 s"
    );
    assert_eq!(
        (faults[1].0, faults[1].1),
        (END, EventKind::FaultEnd as u32)
    );
    assert_eq!(faults[1].3, "fault 0 ended: base_velocity off");
    assert_eq!((faults[2].0, faults[2].2), (250, 1));
    assert_eq!(faults[2].3, "fault 1 began: gyro stuck, to the end");
    for (k, t) in f.truths.iter().enumerate() {
        let k = k as u64;
        let expect = faulted(k) as u64 | ((k >= 250) as u64) << 1;
        assert_eq!(t.faults_active, expect, "tick {k}");
    }
    // Fault events are not limit events.
    let clean = fly("events_clean", "");
    assert_eq!(
        f.truths.last().unwrap().limit_events,
        clean.truths.last().unwrap().limit_events
    );
}

#[test]
fn a_channel_the_robot_lacks_is_an_error_at_its_target() {
    let s = common::default_scenario("no_channel", &|t| {
        format!("{t}\n{}", fault("joint_rates[9]", "off", ""))
    });
    let e = Plant::new(&s).err().expect("an error").to_string();
    assert!(
        e.contains("faults[0].target")
            && e.contains("names channel 9 of joint_rates; this robot's has 0 to 6"),
        "{e}"
    );
}

#[test]
fn the_scenario_and_the_interface_agree_on_the_fault_limit() {
    assert_eq!(spacehil_config::MAX_FAULTS, spacehil_interface::MAX_FAULTS);
}

/// The effort each joint was commanded at tick `k` in [`fly`].
fn commanded(k: u64, i: usize) -> f64 {
    // Small enough that no joint reaches its 2 rad/s limit (its brake would add effort).
    0.05 * ((k as f64) * 0.05 + i as f64).sin()
}

#[test]
fn joint_motor_faults_change_the_applied_effort_of_their_joints_only() {
    let faults = format!(
        "{}{}{}{}",
        fault("joint_motors[2]", "off", ""),
        fault("joint_motors[3]", "weak", "factor = 0.5"),
        fault("joint_motors[4]", "saturation", "value = 0.02"),
        fault("joint_motors[5]", "stuck_torque", "value = 0.03"),
    );
    let f = fly("motors", &faults);
    // truths[k] holds the effort applied over the period after tick k - 1's command.
    for k in 1..TICKS as usize {
        let (tick, applied) = ((k - 1) as u64, &f.truths[k].joint_effort_applied);
        for (i, applied) in applied.iter().enumerate().take(7) {
            let c = commanded(tick, i);
            let expect = match (faulted(tick), i) {
                (true, 2) => 0.0,
                (true, 3) => c * 0.5,
                (true, 4) => c.clamp(-0.02, 0.02),
                (true, 5) => 0.03,
                _ => c,
            };
            assert_eq!(applied.to_bits(), expect.to_bits(), "tick {tick} joint {i}");
        }
    }
    // The physics follows: the joint with its motor off drifts apart from the clean run's.
    let clean = fly("motors_clean", "");
    let k = END as usize;
    assert_ne!(clean.truths[k].joint_rate[2], f.truths[k].joint_rate[2]);
    assert_eq!(
        clean.truths[START as usize].joint_rate[2].to_bits(),
        f.truths[START as usize].joint_rate[2].to_bits(),
        "nothing differs before the fault"
    );
}

#[test]
fn base_actuator_faults_act_per_axis() {
    let faults = format!(
        "{}{}",
        fault("base_torque[2]", "stuck_on", "value = 0.1"),
        fault("base_force", "off", ""),
    );
    let f = fly("base", &faults);
    for k in 1..TICKS as usize {
        let tick = (k - 1) as u64;
        let t = &f.truths[k];
        let torque_z = if faulted(tick) { 0.1 } else { 0.0 };
        assert_eq!(t.base_torque_applied_b, [0.0, 0.0, torque_z], "tick {tick}");
        assert_eq!(t.base_force_applied_b, [0.0; 3], "tick {tick}");
    }
}

#[test]
fn a_sensor_kind_on_an_actuator_is_refused() {
    let dir = common::tempdir("actuator_kind");
    let text = std::fs::read_to_string(common::repo().join("config/scenarios/motion_sync.toml"))
        .unwrap()
        .replace(
            "robot = \"../robots/servicer.urdf\"",
            &format!(
                "robot = \"{}\"",
                common::repo().join("config/robots/servicer.urdf").display()
            ),
        )
        + &fault("joint_motors", "stuck", "");
    let path = dir.join("s.toml");
    std::fs::write(&path, text).unwrap();
    let e = spacehil_config::Scenario::from_file(&path)
        .expect_err("refused")
        .to_string();
    assert!(
        e.contains("faults[0].kind") && e.contains("is \"stuck\", which joint_motors cannot have"),
        "{e}"
    );
}
