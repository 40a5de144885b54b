//! Sensor models: noise statistics, bias and its random walk, quantization, rate, latency;
//! and the plant's measurements against its truth.

mod common;

use spacehil_config::SensorSpec;
use spacehil_interface::Command;
use spacehil_plant::rng::stream;
use spacehil_plant::sensors::Channel;
use spacehil_plant::Plant;
use spacehil_testkit::Edit;

fn stats(xs: &[f64]) -> (f64, f64) {
    let n = xs.len() as f64;
    let mean = xs.iter().sum::<f64>() / n;
    let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0);
    (mean, var.sqrt())
}

#[test]
fn noise_and_bias_have_the_configured_statistics() {
    let spec = SensorSpec {
        noise_std: 0.02,
        bias: 0.5,
        ..Default::default()
    };
    let mut c = Channel::new(&spec, 3, 1_000_000, stream(3, "test"));
    let n = 40_000;
    let mut xs = vec![Vec::new(); 3];
    for k in 0..n {
        let t = k as i64 * 1_000_000;
        c.record(t, &[1.0, -2.0, 0.0], [0.0; 4]);
        let s = c.available(t).unwrap();
        for (a, x) in xs.iter_mut().enumerate() {
            x.push(s.v[a]);
        }
    }
    for (a, truth) in [1.0, -2.0, 0.0].iter().enumerate() {
        let (mean, std) = stats(&xs[a]);
        // 5-sigma bounds on the sample mean and sample std.
        assert!(
            (mean - truth - 0.5).abs() < 5.0 * 0.02 / (n as f64).sqrt(),
            "axis {a}: mean {mean}"
        );
        assert!(
            (std - 0.02).abs() < 5.0 * 0.02 / (2.0 * n as f64).sqrt(),
            "axis {a}: std {std}"
        );
    }
}

#[test]
fn bias_random_walk_grows_like_sqrt_time() {
    // Many independent walks: the variance after T seconds is sigma_rw^2 T.
    let spec = SensorSpec {
        bias_random_walk: 0.01,
        ..Default::default()
    };
    let walks = 2000;
    let steps = 100; // 100 samples at 10 ms = 1 s
    let mut finals = Vec::new();
    for w in 0..walks {
        let mut c = Channel::new(&spec, 1, 10_000_000, stream(w, "walk"));
        for k in 0..steps {
            c.record(k * 10_000_000, &[0.0], [0.0; 4]);
        }
        finals.push(c.available(i64::MAX).unwrap().v[0]);
    }
    let (mean, std) = stats(&finals);
    let expect = 0.01 * 1.0f64.sqrt();
    assert!(
        mean.abs() < 5.0 * expect / (walks as f64).sqrt(),
        "mean {mean}"
    );
    assert!(
        (std - expect).abs() < 0.1 * expect,
        "std {std}, expected {expect}"
    );
}

#[test]
fn quantization_rate_and_latency() {
    let spec = SensorSpec {
        quantization: 0.25,
        rate_hz: 10.0,
        delay_ns: 250_000_000,
        ..Default::default()
    };
    let mut c = Channel::new(&spec, 1, 10_000_000, stream(1, "q"));
    assert_eq!(c.period_ns, 100_000_000);
    let mut seen = Vec::new();
    for k in 0..200i64 {
        let t = k * 10_000_000;
        if c.due(t) {
            c.record(t, &[t as f64 * 1e-9], [0.0; 4]);
        }
        if let Some(s) = c.available(t) {
            seen.push((t, s.t_ns, s.v[0]));
        }
    }
    for (t, ts, v) in &seen {
        assert!(
            t - ts >= 250_000_000,
            "available before its latency: sampled {ts}, seen {t}"
        );
        assert!(t - ts < 350_000_000, "stale beyond latency + one period");
        assert_eq!(ts % 100_000_000, 0, "sampled on the 10 Hz grid");
        assert_eq!((v / 0.25).fract(), 0.0, "quantized to 0.25");
    }
    assert_eq!(
        seen[0].0, 250_000_000,
        "first sample arrives after the latency"
    );
}

#[test]
fn plant_measurements_scatter_around_truth() {
    let s = common::default_scenario("meas", &|t| t);
    let mut plant = Plant::new(&s).unwrap();
    let n = plant.model().n_joints();
    let mut enc = Vec::new();
    let mut gyro_err = Vec::new();
    for _ in 0..2000 {
        plant.step(&Command::zero(0, n));
        let (m, tr) = (plant.measurement(), plant.truth());
        assert_eq!(
            m.joint_position_t_ns, tr.header.t_ns,
            "encoders sample every tick without delay"
        );
        enc.push(m.joint_position[2] - tr.joint_position[2]);
        gyro_err.push(m.base_rate_b[0] - tr.base_rate_b[0]);
        if m.target_position_t_ns >= 0 {
            assert!(
                tr.header.t_ns - m.target_position_t_ns >= 50_000_000,
                "camera latency 50 ms"
            );
        } else {
            assert!(
                tr.header.t_ns < 50_000_000,
                "no camera sample before its latency"
            );
        }
    }
    let (mean, std) = stats(&enc);
    // Encoder: noise 1e-5 rad, quantized at 1e-5 rad (adds step^2/12 of variance).
    let expect = (1e-10f64 + 1e-10 / 12.0).sqrt();
    assert!(
        mean.abs() < 5.0 * expect / (2000f64).sqrt(),
        "encoder mean error {mean}"
    );
    assert!(
        (std - expect).abs() < 0.15 * expect,
        "encoder error std {std}, expected {expect}"
    );
    let (gmean, _) = stats(&gyro_err);
    assert!(
        (gmean - 1e-5).abs() < 5e-6,
        "gyro bias 1e-5 rad/s shows in the mean error: {gmean}"
    );
}

#[test]
fn joint_torque_sensors_measure_the_applied_effort() {
    // Noise-free: the sample is the applied effort itself, sampled at the tick.
    let exact = common::default_scenario("torque_exact", &|t| {
        t.edit(
            "[sensors.joint_torques]        # N m, at each joint's output\nnoise_std = 0.05",
            "[sensors.joint_torques]\nnoise_std = 0.0",
        )
    });
    let noisy = common::default_scenario("torque_noisy", &|t| t);
    assert_eq!(exact.spec.sensors.joint_torques.noise_std, 0.0);
    assert_eq!(noisy.spec.sensors.joint_torques.noise_std, 0.05);
    let mut errors = Vec::new();
    for (s, is_exact) in [(&exact, true), (&noisy, false)] {
        let mut plant = Plant::new(s).unwrap();
        let n = plant.robot().n_joints();
        for k in 0..1500 {
            let mut cmd = Command::zero(k, n);
            for i in 0..n {
                cmd.joint_effort[i] = 2.0 * ((k as f64) * 0.01 + i as f64).sin();
            }
            plant.step(&cmd);
            let (m, tr) = (plant.measurement(), plant.truth());
            assert_eq!(m.joint_effort_t_ns, tr.header.t_ns, "sampled every tick");
            for i in 0..n {
                let e = m.joint_effort[i] - tr.joint_effort_applied[i];
                if is_exact {
                    assert_eq!(e, 0.0, "tick {k} joint {i}");
                } else {
                    errors.push(e);
                }
            }
            assert!(tr.joint_effort_applied[..n].iter().any(|&e| e != 0.0));
        }
    }
    let (mean, std) = stats(&errors);
    let n = errors.len() as f64;
    assert!(mean.abs() < 5.0 * 0.05 / n.sqrt(), "mean error {mean}");
    assert!(
        (std - 0.05).abs() < 5.0 * 0.05 / (2.0 * n).sqrt(),
        "error std {std}, expected 0.05"
    );
}
