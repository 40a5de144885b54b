//! Sensor faults (`[[faults]]`): what the flight software sees of a failed sensor, applied
//! between a sensor's channel and the Measurement at each control tick. Each fault draws
//! from its own random stream and the channels draw as they do without faults, so a faulted
//! run differs from a clean one only in the faulted samples. Nothing allocates after
//! construction.

use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use spacehil_config::{FaultKind, FaultSpec, MAX_FAULT_DELAY_TICKS};
use spacehil_interface::MAX_JOINTS;

use super::Sample;

/// The range `garbage` draws from when the scenario gives none, per sensor key, in its unit.
pub(crate) fn default_range(sensor: &str) -> [f64; 2] {
    use std::f64::consts::PI;
    match sensor {
        "joint_encoders" | "star_tracker" | "target_attitude" => [-PI, PI],
        "joint_rates" | "base_velocity" => [-1.0, 1.0],
        "joint_torques" => [-100.0, 100.0],
        "gyro" => [-0.2, 0.2],
        _ => [-10.0, 10.0],
    }
}

/// One fault on one sensor, ready to apply.
pub(crate) struct SensorFault {
    /// The channels it affects (bit i: channel i).
    pub mask: u32,
    /// Whether `mask` is every channel of the sensor (the sample's time is affected too).
    pub whole: bool,
    pub start_tick: u64,
    /// The first tick it is no longer active (`u64::MAX`: never ends).
    pub end_tick: u64,
    pub kind: FaultKind,
    /// `value`, `factor`, `std` or `probability`, by kind.
    pub amount: f64,
    pub range: [f64; 2],
    /// `slow`: the sample period [ns].
    pub period_ns: i64,
    /// `delayed`: ticks back.
    pub ticks: usize,
    rng: ChaCha8Rng,
    /// `stuck`: the sample to repeat, taken when the fault began.
    held: Option<Sample>,
    /// The raw sample the fault last drew for (`garbage`, `noise`, `intermittent`), and
    /// what it drew.
    drawn_for_t_ns: i64,
    drawn: [f64; MAX_JOINTS],
    dropped: bool,
}

impl SensorFault {
    /// The fault `spec` on sensor `sensor_name` of `dims` channels (`channel` one of them, or
    /// all), with the control period and its random stream.
    pub(crate) fn new(
        spec: &FaultSpec,
        sensor_name: &str,
        dims: usize,
        channel: Option<usize>,
        control_period_ns: u64,
        rng: ChaCha8Rng,
    ) -> Self {
        let (start_tick, end_tick) = spec.window_ticks(control_period_ns);
        let all = (1u32 << dims) - 1;
        let amount = match spec.kind {
            FaultKind::Bias => spec.value.unwrap_or(0.0),
            FaultKind::Scale => spec.factor.unwrap_or(1.0),
            FaultKind::Noise => spec.std.unwrap_or(0.0),
            FaultKind::Intermittent => spec.probability.unwrap_or(0.0),
            _ => 0.0,
        };
        Self {
            mask: channel.map_or(all, |c| 1 << c),
            whole: channel.is_none() || dims == 1,
            start_tick,
            end_tick,
            kind: spec.kind,
            amount,
            range: spec.range.unwrap_or_else(|| default_range(sensor_name)),
            period_ns: spec
                .rate_hz
                .map_or(1, |hz| ((1e9 / hz).round() as i64).max(1)),
            ticks: spec.ticks.unwrap_or(0).min(MAX_FAULT_DELAY_TICKS) as usize,
            rng,
            held: None,
            drawn_for_t_ns: i64::MIN,
            drawn: [0.0; MAX_JOINTS],
            dropped: false,
        }
    }

    /// Whether the fault is active at `tick`.
    #[inline]
    pub(crate) fn active(&self, tick: u64) -> bool {
        (self.start_tick..self.end_tick).contains(&tick)
    }

    #[inline]
    fn affects(&self, channel: usize) -> bool {
        self.mask & (1 << channel) != 0
    }
}

/// What a sensor last gave the Measurement, and the raw samples of the last ticks (for
/// `delayed`).
pub(crate) struct SensorHistory {
    pub delivered: Option<Sample>,
    /// Raw samples, one per tick, newest at `head - 1` (capacity 0 without a `delayed`).
    ring: Vec<Option<Sample>>,
    head: usize,
}

impl SensorHistory {
    pub(crate) fn new(delayed: bool) -> Self {
        let cap = if delayed {
            MAX_FAULT_DELAY_TICKS as usize + 1
        } else {
            0
        };
        Self {
            delivered: None,
            ring: vec![None; cap],
            head: 0,
        }
    }

    fn push(&mut self, raw: Option<Sample>) {
        if !self.ring.is_empty() {
            self.ring[self.head] = raw;
            self.head = (self.head + 1) % self.ring.len();
        }
    }

    /// The raw sample of `back` ticks before this one (0: this tick's).
    fn back(&self, back: usize) -> Option<Sample> {
        let n = self.ring.len();
        if back >= n {
            return None;
        }
        self.ring[(self.head + n - 1 - back) % n]
    }
}

/// Applies the active faults of one sensor to this tick's raw sample (its channel's newest,
/// `None` before its first): what the Measurement gets, and the stale channels' mask.
pub(crate) fn apply(
    faults: &mut [SensorFault],
    history: &mut SensorHistory,
    tick: u64,
    dims: usize,
    raw: Option<Sample>,
) -> (Option<Sample>, u32) {
    history.push(raw);
    let before = history.delivered;
    let mut out = raw;
    let mut stale = 0u32;
    for f in faults.iter_mut() {
        if !f.active(tick) {
            f.held = None;
            continue;
        }
        if f.held.is_none() {
            f.held = before;
        }
        let Some(sample) = out.as_mut() else {
            // Nothing sampled yet: a fault that holds leaves it so.
            if matches!(
                f.kind,
                FaultKind::Off | FaultKind::Slow | FaultKind::Intermittent
            ) {
                stale |= f.mask;
            }
            continue;
        };
        let fresh = f.drawn_for_t_ns != sample.t_ns;
        if fresh {
            f.drawn_for_t_ns = sample.t_ns;
        }
        let hold = match f.kind {
            FaultKind::Off => true,
            FaultKind::Slow => sample.t_ns.rem_euclid(f.period_ns) != 0,
            FaultKind::Intermittent => {
                if fresh {
                    f.dropped = f.rng.random::<f64>() < f.amount;
                }
                f.dropped
            }
            _ => false,
        };
        if hold {
            stale |= f.mask;
            match before {
                Some(prev) => mix(sample, &prev, f, dims),
                None if f.whole => out = None,
                None => {}
            }
            continue;
        }
        match f.kind {
            FaultKind::Delayed => match history.back(f.ticks) {
                Some(old) => mix(sample, &old, f, dims),
                None => {
                    // Not yet N ticks of samples: nothing that old to give.
                    stale |= f.mask;
                    if f.whole {
                        out = None;
                    }
                }
            },
            FaultKind::Stuck => {
                if let Some(held) = f.held {
                    let t_ns = sample.t_ns;
                    mix(sample, &held, f, dims);
                    sample.t_ns = t_ns;
                }
            }
            FaultKind::Garbage | FaultKind::Noise => {
                if fresh {
                    for i in 0..dims {
                        f.drawn[i] = if f.kind == FaultKind::Garbage {
                            f.rng.random_range(f.range[0]..f.range[1])
                        } else {
                            f.amount * f.rng.sample::<f64, _>(StandardNormal)
                        };
                    }
                }
                for i in (0..dims).filter(|&i| f.affects(i)) {
                    sample.v[i] = if f.kind == FaultKind::Garbage {
                        f.drawn[i]
                    } else {
                        sample.v[i] + f.drawn[i]
                    };
                }
            }
            FaultKind::Bias => {
                for i in (0..dims).filter(|&i| f.affects(i)) {
                    sample.v[i] += f.amount;
                }
            }
            FaultKind::Scale => {
                for i in (0..dims).filter(|&i| f.affects(i)) {
                    sample.v[i] *= f.amount;
                }
            }
            // Held above; the actuator kinds are not a sensor's (the scenario checks).
            FaultKind::Off
            | FaultKind::Slow
            | FaultKind::Intermittent
            | FaultKind::Weak
            | FaultKind::Saturation
            | FaultKind::StuckTorque
            | FaultKind::StuckOn => {}
        }
    }
    if out.is_some() {
        history.delivered = out;
    }
    (out, stale)
}

/// The faulted channels of `sample` taken from `from`; a whole sensor takes its time and
/// exact values too.
fn mix(sample: &mut Sample, from: &Sample, f: &SensorFault, dims: usize) {
    for i in (0..dims).filter(|&i| f.affects(i)) {
        sample.v[i] = from.v[i];
    }
    if f.whole {
        sample.t_ns = from.t_ns;
        sample.exact = from.exact;
    }
}
