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
        }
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
        }
    }
}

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
    /// `bias`: the offset, in the sensor's unit (rad for an attitude sensor's error angle).
    #[serde(default)]
    pub value: Option<f64>,
    /// `scale`: the factor.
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
        };
        format!("{} {}{p}", self.target, self.kind.name())
    }
}
