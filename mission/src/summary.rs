//! What a run gave, typed: what the plant reports to the launcher, what `--summary-json`
//! writes and what a campaign's run records hold (the JSON shape is this struct's).

use crate::grasp::GraspSummary;
use crate::outcome::RunError;
use serde::{Deserialize, Deserializer, Serialize, Serializer};
use spacehil_interface::{name_str, write_text, Event, EventKind, Header, Kind};

/// A run's outcome and statistics.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct RunSummary {
    /// Whether every tick ran.
    pub completed: bool,
    /// Why it ended, for people.
    pub end: String,
    pub ticks_done: u64,
    pub ticks_total: u64,
    pub sim_s: f64,
    pub wall_s: f64,
    pub deadline_misses: u64,
    pub rejected_commands: u64,
    pub limit_events: u64,
    #[serde(deserialize_with = "reals")]
    pub ee_position_o: [f64; 3],
    /// FNV-1a over the 8-byte words of every Measurement, Truth and applied Command, in order
    /// (run id excluded): equal digests mean identical tick streams. Hex in JSON.
    #[serde(serialize_with = "hex_out", deserialize_with = "hex_in")]
    pub stream_digest: u64,
    /// True end-effector errors at the end.
    pub final_error: FinalError,
    /// Settle time of the true errors [s] (None: not within tolerance at the end).
    pub settle_time_s: Option<f64>,
    /// Eq. 7 of the paper on the true errors: settled by `success.settle_by_s` and within
    /// tolerance to the end, in a completed run.
    pub success: bool,
    /// Largest applied effort of each joint [N m or N] (abs), and of the base force [N] and
    /// torque [N m] (largest component).
    pub peak_joint_effort: Vec<f64>,
    pub peak_base_force_n: f64,
    pub peak_base_torque_nm: f64,
    /// The true errors every [`SERIES_PERIOD_NS`] of simulated time and at the end:
    /// `[t_s, axial_m, normal_m, attitude_deg]`.
    pub error_series: Vec<[f64; 4]>,
    /// Flexible links, in scenario order (empty when every link is rigid).
    pub flex: Vec<FlexSummary>,
    /// How far flexibility moved the end-effector.
    pub ee_flex_offset: FlexOffset,
    /// Contact over the run (None without `[contact]`).
    pub contact: Option<ContactSummary>,
    /// The capture phase over the run (only with `[gnc.grasp]`; absent from the JSON
    /// otherwise).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub grasp: Option<GraspSummary>,
    /// What the adaptive integrator did (only with one; absent from the JSON otherwise).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub integration: Option<IntegrationSummary>,
    /// How fast the flight software answered, and in realtime how late the bench clock
    /// woke (wall-clock figures: they differ from run to run; absent from old summaries).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub timing: Option<TimingSummary>,
    /// The scenario's faults, each with when it was active (absent from the JSON when the
    /// scenario has none).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub faults: Vec<FaultReport>,
    /// The processes that tried to take part without the right to, ignored (absent from
    /// the JSON when there were none).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub intruders: Vec<String>,
    /// Why the run failed, typed (only in a failed run; absent from the JSON otherwise).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub error: Option<RunError>,
}

/// A `[[faults]]` entry and when it was active in the run [s] (None: not reached).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct FaultReport {
    /// Its target and kind, as `gyro stuck` or `joint_encoders[3] bias 0.01`.
    pub fault: String,
    pub began_s: Option<f64>,
    pub ended_s: Option<f64>,
}

impl std::fmt::Display for FaultReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match (self.began_s, self.ended_s) {
            (None, _) => write!(f, "{} (not reached)", self.fault),
            (Some(a), None) => write!(f, "{} from {a:.2} s to the end", self.fault),
            (Some(a), Some(b)) => write!(f, "{} {a:.2} to {b:.2} s", self.fault),
        }
    }
}

/// Quantiles of a duration measured each tick [us].
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Latencies {
    pub count: u64,
    pub p50_us: f64,
    pub p99_us: f64,
    pub p999_us: f64,
    pub max_us: f64,
}

impl std::fmt::Display for Latencies {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "p50 {} us, p99 {} us, p99.9 {} us, max {} us",
            us(self.p50_us),
            us(self.p99_us),
            us(self.p999_us),
            us(self.max_us),
        )
    }
}

/// Microseconds with the precision they deserve (three significant digits, at least
/// whole numbers above 100).
fn us(v: f64) -> String {
    if v >= 100.0 {
        format!("{v:.0}")
    } else if v >= 10.0 {
        format!("{v:.1}")
    } else {
        format!("{v:.2}")
    }
}

/// A run's timing on the wall clock.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TimingSummary {
    /// The flight software's response: from the Measurement's publish to its Command's
    /// arrival at the plant.
    pub response: Latencies,
    pub deadline_misses: u64,
    /// Realtime only: how late the bench clock woke for each tick.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub wake_late: Option<Latencies>,
}

/// The adaptive integrator over a run.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct IntegrationSummary {
    /// The embedded pair, for people ("Dormand-Prince 5(4)").
    pub method: String,
    /// Accepted and rejected steps, derivative evaluations.
    pub steps: u64,
    pub rejected: u64,
    pub evaluations: u64,
    /// The smallest accepted step [s] and when it started [s]; the largest [s].
    pub smallest_step_s: f64,
    pub smallest_step_at_s: f64,
    pub largest_step_s: f64,
    /// Control periods run at the fixed step because contact was near.
    pub fixed_periods: u64,
    /// Steps at the smallest step (1 us) accepted beyond the tolerance.
    pub forced: u64,
    /// The end-effector's estimated global error at the end: the sum over the steps of
    /// what each step's error estimate moves it, position [m] and angle [rad].
    pub ee_error_estimate_m: f64,
    pub ee_error_estimate_rad: f64,
    /// With `run.error_reference`: the end-effector's distance to the reference integrated
    /// at a tenth of the tolerance under the same commands, at the end and the largest over
    /// the ticks, position [m] and angle [rad].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reference: Option<ReferenceError>,
}

/// The end-effector's distance to the reference run (see
/// [`IntegrationSummary::reference`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ReferenceError {
    pub end_m: f64,
    pub end_rad: f64,
    pub largest_m: f64,
    pub largest_rad: f64,
}

impl IntegrationSummary {
    /// As the `IntegrationStats` events (see `EventKind`; five, seven with a reference),
    /// with `header`'s tick and time.
    pub fn to_events(&self, header: &Header) -> Vec<Event> {
        let r = self.reference.unwrap_or_default();
        let values = [
            (self.steps as f64, self.rejected as f64),
            (self.smallest_step_s, self.smallest_step_at_s),
            (self.ee_error_estimate_m, self.ee_error_estimate_rad),
            (self.evaluations as f64, self.fixed_periods as f64),
            (self.largest_step_s, self.forced as f64),
            (r.end_m, r.end_rad),
            (r.largest_m, r.largest_rad),
        ];
        let n = if self.reference.is_some() { 7 } else { 5 };
        (0..n)
            .map(|i| {
                let (value, limit) = values[i];
                let mut text = [0u8; 96];
                let args = match i {
                    0 => format!(
                        "{}: {} steps, {} rejected",
                        self.method, self.steps, self.rejected
                    ),
                    1 => format!("smallest step {:.3} ms at {:.3} s", value * 1e3, limit),
                    2 => format!("end-effector error estimate {value:.2e} m, {limit:.2e} rad"),
                    3 => format!(
                        "{} derivative evaluations, {} periods at the fixed step",
                        self.evaluations, self.fixed_periods
                    ),
                    4 => format!(
                        "largest step {:.3} ms, {} steps forced beyond the tolerance",
                        value * 1e3,
                        self.forced
                    ),
                    5 => format!("against the reference at the end {value:.2e} m, {limit:.2e} rad"),
                    _ => format!("against the reference at most {value:.2e} m, {limit:.2e} rad"),
                };
                write_text(&mut text, format_args!("{args}"));
                Event {
                    header: Header {
                        kind: Kind::Event as u32,
                        ..*header
                    },
                    kind: EventKind::IntegrationStats as u32,
                    index: i as u32,
                    value,
                    limit,
                    text,
                }
            })
            .collect()
    }

    /// Takes in one of those events.
    pub fn observe(&mut self, e: &Event) {
        match e.index {
            0 => {
                let text = name_str(&e.text);
                self.method = text.split(':').next().unwrap_or_default().to_string();
                (self.steps, self.rejected) = (e.value as u64, e.limit as u64);
            }
            1 => (self.smallest_step_s, self.smallest_step_at_s) = (e.value, e.limit),
            2 => (self.ee_error_estimate_m, self.ee_error_estimate_rad) = (e.value, e.limit),
            3 => (self.evaluations, self.fixed_periods) = (e.value as u64, e.limit as u64),
            4 => (self.largest_step_s, self.forced) = (e.value, e.limit as u64),
            5 => {
                let r = self.reference.get_or_insert_with(Default::default);
                (r.end_m, r.end_rad) = (e.value, e.limit);
            }
            _ => {
                let r = self.reference.get_or_insert_with(Default::default);
                (r.largest_m, r.largest_rad) = (e.value, e.limit);
            }
        }
    }
}

/// Sampling period of [`RunSummary::error_series`].
pub const SERIES_PERIOD_NS: u64 = 100_000_000;

/// The true end-effector error at the end (Fig. 4's split).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct FinalError {
    #[serde(deserialize_with = "real")]
    pub axial_m: f64,
    #[serde(deserialize_with = "real")]
    pub normal_m: f64,
    #[serde(deserialize_with = "real")]
    pub attitude_deg: f64,
}

/// The true end-effector pose against the rigid arm at the same joint positions: largest
/// and root-mean-square over the ticks [m], largest angle [deg].
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct FlexOffset {
    pub peak_m: f64,
    #[serde(deserialize_with = "real")]
    pub rms_m: f64,
    pub peak_deg: f64,
}

/// One flexible link over a run.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct FlexSummary {
    pub link: String,
    /// Largest tip displacement from the rigid tip [m] and tip rotation [rad].
    pub peak_tip_deflection_m: f64,
    pub peak_tip_rotation_rad: f64,
    pub peak_elastic_energy_j: f64,
}

/// Contact over a run.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ContactSummary {
    pub begins: u64,
    /// Largest normal force of any contact [N].
    pub peak_normal_force_n: f64,
    /// Time with any pair touching [s] and the first touch [s] (at plant steps).
    pub contact_s: f64,
    pub first_contact_s: Option<f64>,
    /// The largest change of the base's angular rate from its value at the first touch
    /// [deg/s] (what the flight software let through).
    pub base_rate_change_deg_s: f64,
    /// The impulse contact gave the servicer [N s] and the angular impulse about the base
    /// CoM [N m s] (norms of the sums over the run).
    #[serde(deserialize_with = "real")]
    pub impulse_n_s: f64,
    #[serde(deserialize_with = "real")]
    pub angular_impulse_n_m_s: f64,
    /// The target CoM's speed in O at the end [m/s] (what contact gave it).
    #[serde(deserialize_with = "real")]
    pub target_speed_m_s: f64,
    /// Per declared pair, in scenario order.
    pub pairs: Vec<ContactPairSummary>,
    /// Ticks with more points touching than the truth carries (`MAX_CONTACTS`): the truth,
    /// the log and what reads them (the capture metrics, the Foxglove arrows) miss the
    /// rest; the physics has them all. Absent when none.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub ticks_cut_in_truth: u64,
}

fn is_zero(n: &u64) -> bool {
    *n == 0
}

/// One declared pair over a run.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ContactPairSummary {
    pub a: String,
    pub b: String,
    pub begins: u64,
    pub peak_normal_force_n: f64,
    pub max_penetration_m: f64,
    pub contact_s: f64,
    /// Observations with the shapes' cores overlapping.
    pub cores_overlapped: u64,
}

impl RunSummary {
    /// The summary as JSON with its keys in sorted order (what `--summary-json` writes).
    pub fn to_json(&self) -> String {
        serde_json::to_value(self)
            .and_then(|v| serde_json::to_string(&v))
            .expect("a summary is plain data")
    }
}

fn hex_out<S: Serializer>(v: &u64, s: S) -> Result<S::Ok, S::Error> {
    s.serialize_str(&format!("{v:016x}"))
}

fn hex_in<'de, D: Deserializer<'de>>(d: D) -> Result<u64, D::Error> {
    let text = String::deserialize(d)?;
    u64::from_str_radix(&text, 16).map_err(serde::de::Error::custom)
}

/// A number that JSON wrote as `null` because it was not finite (a diverged run) reads back
/// as NaN.
pub(crate) fn real<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
}

fn reals<'de, D: Deserializer<'de>>(d: D) -> Result<[f64; 3], D::Error> {
    let v = <[Option<f64>; 3]>::deserialize(d)?;
    Ok(v.map(|x| x.unwrap_or(f64::NAN)))
}
