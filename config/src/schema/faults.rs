//! `[[faults]]`: a sensor failing on cue, for testing the flight software's FDIR. Each entry
//! names its target, its kind, when it starts and for how long, and the kind's parameter.

use serde::Deserialize;

/// What a fault does to its sensor's samples (the flight software sees the result).
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum FaultKind {
    /// No new sample: the last value stays, marked stale (`Measurement.stale`).
    Off,
    /// The last value before the fault, repeated as if fresh.
    Stuck,
    /// Uniform random values over `range` (default: the sensor's range), as if fresh.
    Garbage,
    /// `value` added (plausible but false).
    Bias,
    /// Multiplied by `factor`.
    Scale,
    /// Extra white noise of standard deviation `std`.
    Noise,
    /// Sampled at `rate_hz` only; the samples between are stale.
    Slow,
    /// The sample of `ticks` control ticks before.
    Delayed,
    /// Each new sample dropped (stale) with `probability`.
    Intermittent,
    /// An actuator giving `factor` of what it is commanded.
    Weak,
    /// An actuator saturating at `value` (a lower limit than its own).
    Saturation,
    /// A joint motor giving the constant `value` [N m or N], whatever it is commanded.
    StuckTorque,
    /// A base actuator giving the constant `value` [N or N m], whatever it is commanded.
    StuckOn,
}

impl FaultKind {
    pub fn name(self) -> &'static str {
        match self {
            FaultKind::Off => "off",
            FaultKind::Stuck => "stuck",
            FaultKind::Garbage => "garbage",
            FaultKind::Bias => "bias",
            FaultKind::Scale => "scale",
            FaultKind::Noise => "noise",
            FaultKind::Slow => "slow",
            FaultKind::Delayed => "delayed",
            FaultKind::Intermittent => "intermittent",
            FaultKind::Weak => "weak",
            FaultKind::Saturation => "saturation",
            FaultKind::StuckTorque => "stuck_torque",
            FaultKind::StuckOn => "stuck_on",
        }
    }

    /// Whether the kind is an actuator's (the others are a sensor's; `off` is both).
    pub fn of_actuator(self) -> bool {
        matches!(
            self,
            FaultKind::Off
                | FaultKind::Weak
                | FaultKind::Saturation
                | FaultKind::StuckTorque
                | FaultKind::StuckOn
        )
    }

    /// Whether the kind is a sensor's.
    pub fn of_sensor(self) -> bool {
        !matches!(
            self,
            FaultKind::Weak | FaultKind::Saturation | FaultKind::StuckTorque | FaultKind::StuckOn
        )
    }

    /// The parameter the kind needs, if any.
    pub fn parameter(self) -> Option<&'static str> {
        match self {
            FaultKind::Off | FaultKind::Stuck => None,
            FaultKind::Garbage => Some("range"),
            FaultKind::Bias => Some("value"),
            FaultKind::Scale => Some("factor"),
            FaultKind::Noise => Some("std"),
            FaultKind::Slow => Some("rate_hz"),
            FaultKind::Delayed => Some("ticks"),
            FaultKind::Intermittent => Some("probability"),
            FaultKind::Weak => Some("factor"),
            FaultKind::Saturation | FaultKind::StuckTorque | FaultKind::StuckOn => Some("value"),
        }
    }
}

/// The actuators a fault may target, with their channels: each joint's motor, the base's
/// force and torque per body axis.
pub const ACTUATORS: [(&str, usize); 3] =
    [("joint_motors", 16), ("base_force", 3), ("base_torque", 3)];

/// One fault. Times are simulation times from the run's start.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct FaultSpec {
    /// A sensor (its `[sensors]` key, e.g. `gyro`: every channel) or one channel of it
    /// (`joint_encoders[3]`, `gyro[2]`).
    pub target: String,
    pub kind: FaultKind,
    /// Start [s] (or `at_tick`; one of the two).
    #[serde(default)]
    pub at_s: Option<f64>,
    /// Start, as a control tick.
    #[serde(default)]
    pub at_tick: Option<u64>,
    /// How long [s] (absent: to the run's end).
    #[serde(default)]
    pub duration_s: Option<f64>,
    /// `bias`: the offset, in the sensor's unit (rad for an attitude sensor's error angle);
    /// `saturation`: the limit; `stuck_torque`, `stuck_on`: the effort given.
    #[serde(default)]
    pub value: Option<f64>,
    /// `scale`, `weak`: the factor.
    #[serde(default)]
    pub factor: Option<f64>,
    /// `noise`: the standard deviation, in the sensor's unit.
    #[serde(default)]
    pub std: Option<f64>,
    /// `slow`: the lower sample rate [Hz].
    #[serde(default)]
    pub rate_hz: Option<f64>,
    /// `delayed`: how many control ticks late (1 to 100).
    #[serde(default)]
    pub ticks: Option<u64>,
    /// `intermittent`: the probability each sample is dropped.
    #[serde(default)]
    pub probability: Option<f64>,
    /// `garbage`: `[low, high]`, in the sensor's unit.
    #[serde(default)]
    pub range: Option<[f64; 2]>,
}

impl FaultSpec {
    /// A fault of `kind` on `target` from control tick `at_tick` to the end, without a
    /// parameter (set the kind's with struct update syntax).
    pub fn starting_at(target: &str, kind: FaultKind, at_tick: u64) -> Self {
        Self {
            target: target.to_string(),
            kind,
            at_s: None,
            at_tick: Some(at_tick),
            duration_s: None,
            value: None,
            factor: None,
            std: None,
            rate_hz: None,
            ticks: None,
            probability: None,
            range: None,
        }
    }

    /// The target split into the sensor's key and the channel, if one is named:
    /// `joint_encoders[3]` gives `("joint_encoders", Some(3))`; None if malformed.
    pub fn sensor_and_channel(&self) -> Option<(&str, Option<usize>)> {
        match self.target.split_once('[') {
            None => Some((self.target.as_str(), None)),
            Some((sensor, rest)) => {
                let index = rest.strip_suffix(']')?;
                if index.is_empty() || !index.bytes().all(|b| b.is_ascii_digit()) {
                    return None;
                }
                Some((sensor, Some(index.parse().ok()?)))
            }
        }
    }

    /// The parameters given, by key.
    pub fn parameters_given(&self) -> Vec<&'static str> {
        [
            ("value", self.value.is_some()),
            ("factor", self.factor.is_some()),
            ("std", self.std.is_some()),
            ("rate_hz", self.rate_hz.is_some()),
            ("ticks", self.ticks.is_some()),
            ("probability", self.probability.is_some()),
            ("range", self.range.is_some()),
        ]
        .into_iter()
        .filter_map(|(k, given)| given.then_some(k))
        .collect()
    }

    /// Its first tick and the first tick it is over (`u64::MAX`: it lasts to the end), for a
    /// control period of `control_period_ns`; at least one tick long.
    pub fn window_ticks(&self, control_period_ns: u64) -> (u64, u64) {
        let cp_s = control_period_ns as f64 * 1e-9;
        let start = self
            .at_tick
            .unwrap_or_else(|| (self.at_s.unwrap_or(0.0) / cp_s).round() as u64);
        let end = self.duration_s.map_or(u64::MAX, |d| {
            start.saturating_add(((d / cp_s).round() as u64).max(1))
        });
        (start, end)
    }

    /// `gyro stuck`, `joint_encoders[3] bias 0.01`.
    pub fn describe(&self) -> String {
        let p = match self.kind {
            FaultKind::Off | FaultKind::Stuck => String::new(),
            FaultKind::Garbage => self
                .range
                .map_or(String::new(), |[a, b]| format!(" over [{a}, {b}]")),
            FaultKind::Bias => format!(" {}", self.value.unwrap_or(0.0)),
            FaultKind::Scale => format!(" x{}", self.factor.unwrap_or(1.0)),
            FaultKind::Noise => format!(" std {}", self.std.unwrap_or(0.0)),
            FaultKind::Slow => format!(" at {} Hz", self.rate_hz.unwrap_or(0.0)),
            FaultKind::Delayed => format!(" by {} ticks", self.ticks.unwrap_or(0)),
            FaultKind::Intermittent => format!(" p {}", self.probability.unwrap_or(0.0)),
            FaultKind::Weak => format!(" x{}", self.factor.unwrap_or(1.0)),
            FaultKind::Saturation => format!(" at {}", self.value.unwrap_or(0.0)),
            FaultKind::StuckTorque | FaultKind::StuckOn => {
                format!(" {}", self.value.unwrap_or(0.0))
            }
        };
        format!("{} {}{p}", self.target, self.kind.name())
    }
}
