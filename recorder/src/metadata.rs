//! A log's metadata records: the run's (`spacehil.run`: what the plant's Hello and the
//! scenario say, plus what the launcher adds) and its summary at the end
//! (`spacehil.summary`, from the [`LogSummary`] the writer keeps).

use std::collections::BTreeMap;
use std::path::Path;

use spacehil_config::Scenario;
use spacehil_interface::{name_str, Hello};

/// Names of the metadata records: the run's set-up, and its summary at the end.
pub const RUN_METADATA: &str = "spacehil.run";
pub const SUMMARY_METADATA: &str = "spacehil.summary";

/// What a launcher adds to a run's metadata: the bad-command policy (`abort`,
/// `hold-last`, `zero`), the flight software, and the `--duration` override if any.
pub fn launcher_metadata(
    on_bad_command: &str,
    flight_software: &str,
    duration_s: Option<f64>,
) -> BTreeMap<String, String> {
    let mut m = BTreeMap::new();
    m.insert("on_bad_command".to_string(), on_bad_command.to_string());
    m.insert("flight_software".to_string(), flight_software.to_string());
    if let Some(d) = duration_s {
        m.insert("duration_s".to_string(), d.to_string());
    }
    m
}

/// The metadata of a run from its Hello and scenario, plus `extra` (launcher options).
pub fn run_metadata(
    hello: &Hello,
    scenario: &Scenario,
    run_id: &str,
    extra: &BTreeMap<String, String>,
) -> BTreeMap<String, String> {
    let file_name = |p: &Path| {
        p.file_name()
            .map(|f| f.to_string_lossy().to_string())
            .unwrap_or_default()
    };
    let mut m = BTreeMap::new();
    let mut put = |k: &str, v: String| {
        m.insert(k.to_string(), v);
    };
    put("run_id", run_id.to_string());
    put("seed", hello.seed.to_string());
    put(
        "interface_version",
        spacehil_interface::INTERFACE_VERSION.to_string(),
    );
    put("layout_hash", format!("{:016x}", hello.layout_hash));
    put("spacehil_version", env!("CARGO_PKG_VERSION").to_string());
    put("scenario", file_name(&scenario.path));
    put("robot", scenario.spec.run.robot.clone());
    if let Some(r) = &scenario.spec.gnc.robot {
        put("gnc_robot", r.clone());
    }
    if let Some(epoch) = &scenario.spec.orbit.epoch_utc {
        // Log times are this instant plus the simulation time.
        put("epoch_utc", epoch.clone());
        put("epoch_ns", scenario.epoch_unix_ns().to_string());
    }
    put("dt_ns", hello.dt_ns.to_string());
    put("control_period_ns", hello.control_period_ns.to_string());
    put("ticks", hello.ticks.to_string());
    put("realtime", (hello.realtime != 0).to_string());
    put(
        "command_latency_ticks",
        hello.command_latency_ticks.to_string(),
    );
    let joints: Vec<String> = hello.joint_names[..hello.header.n as usize]
        .iter()
        .map(|j| name_str(j))
        .collect();
    put("joints", joints.join(","));
    for (k, v) in extra {
        m.insert(k.clone(), v.clone());
    }
    m
}

/// The adaptive integrator's statistics as summary metadata (`integrator`,
/// `integration_steps`, ..., and `reference_error_*` with a reference run).
pub fn integration_metadata(
    m: &mut BTreeMap<String, String>,
    i: &spacehil_mission::IntegrationSummary,
) {
    let mut put = |k: &str, v: String| {
        m.insert(k.to_string(), v);
    };
    put("integrator", i.method.clone());
    put("integration_steps", i.steps.to_string());
    put("integration_rejected", i.rejected.to_string());
    put("integration_forced", i.forced.to_string());
    put("smallest_step_s", i.smallest_step_s.to_string());
    put("smallest_step_at_s", i.smallest_step_at_s.to_string());
    put("ee_error_estimate_m", i.ee_error_estimate_m.to_string());
    put("ee_error_estimate_rad", i.ee_error_estimate_rad.to_string());
    if let Some(r) = &i.reference {
        put("reference_error_end_m", r.end_m.to_string());
        put("reference_error_end_rad", r.end_rad.to_string());
        put("reference_error_largest_m", r.largest_m.to_string());
        put("reference_error_largest_rad", r.largest_rad.to_string());
    }
}

/// What a finished log holds.
#[derive(Clone, Debug, Default)]
pub struct LogSummary {
    pub messages: u64,
    /// Bytes of message data written (before compression).
    pub payload_bytes: u64,
    pub ticks: u64,
    pub end_reason: String,
    pub end_text: String,
    pub final_error: [f64; 3],
    pub settle_time_s: Option<f64>,
    pub success: bool,
    /// Flexible links: the largest end-effector offset from the rigid arm [m] and tip
    /// deflection of any flexible link [m] (None when every link is rigid).
    pub peak_ee_flex_offset_m: Option<f64>,
    pub peak_tip_deflection_m: Option<f64>,
    /// Contact (None without `[contact]`): the largest normal force [N], the contact
    /// begins, the first touch [s] and the time any pair touched [s] (from the events, at
    /// the plant's step, as the run's summary has them).
    pub peak_contact_force_n: Option<f64>,
    pub contact_begins: u64,
    pub first_contact_s: Option<f64>,
    pub contact_s: f64,
    /// The capture phase (None without `[gnc.grasp]`).
    pub grasp: Option<spacehil_mission::GraspSummary>,
    /// The adaptive integrator's statistics (None with a fixed step).
    pub integration: Option<spacehil_mission::IntegrationSummary>,
    /// The flight software's console lines logged on `/gnc/console`, and those left out
    /// past the log's cap (they are in the console's text file).
    pub console_lines: u64,
    pub console_dropped: u64,
    /// The run's timing, when the log keeps it (realtime, or `--log-timing`).
    pub timing: Option<spacehil_mission::TimingSummary>,
    /// Who failed, as the launcher saw it (a failed run under `spacehil run`).
    pub launcher_verdict: Option<String>,
    /// The scenario's faults and when each was active (`gyro stuck 20.00 to 25.00 s`).
    pub faults: Vec<String>,
}

/// The summary metadata (the `spacehil.summary` record) of a finished log, as text.
pub(crate) fn summary_metadata(s: &LogSummary) -> BTreeMap<String, String> {
    let mut m = BTreeMap::new();
    m.insert("end_reason".into(), s.end_reason.clone());
    m.insert("end_text".into(), s.end_text.clone());
    m.insert("ticks".into(), s.ticks.to_string());
    m.insert("final_axial_m".into(), s.final_error[0].to_string());
    m.insert("final_normal_m".into(), s.final_error[1].to_string());
    m.insert(
        "final_attitude_deg".into(),
        s.final_error[2].to_degrees().to_string(),
    );
    m.insert(
        "settle_time_s".into(),
        s.settle_time_s
            .map(|t| t.to_string())
            .unwrap_or_else(|| "none".into()),
    );
    m.insert(
        "success".into(),
        if s.success { "PASS" } else { "FAIL" }.into(),
    );
    if let (Some(offset), Some(tip)) = (s.peak_ee_flex_offset_m, s.peak_tip_deflection_m) {
        m.insert("peak_ee_flex_offset_m".into(), offset.to_string());
        m.insert("peak_tip_deflection_m".into(), tip.to_string());
    }
    if let Some(peak) = s.peak_contact_force_n {
        m.insert("peak_contact_force_n".into(), peak.to_string());
        m.insert("contact_begins".into(), s.contact_begins.to_string());
        m.insert("contact_s".into(), s.contact_s.to_string());
        if let Some(t) = s.first_contact_s {
            m.insert("first_contact_s".into(), t.to_string());
        }
    }
    if let Some(g) = &s.grasp {
        let grasp_s = g.grasp_s.map_or_else(|| "none".into(), |t| t.to_string());
        m.insert("grasp_s".into(), grasp_s);
        let detected = g
            .detected_s
            .map_or_else(|| "none".into(), |t| t.to_string());
        m.insert("grasp_detected_s".into(), detected);
        m.insert(
            "grasp_held".into(),
            if g.held { "yes" } else { "no" }.into(),
        );
        m.insert("grasp_slip_m".into(), g.slip_m.to_string());
        m.insert(
            "peak_finger_force_n".into(),
            g.peak_finger_force_n.to_string(),
        );
        m.insert("stack_rate_deg_s".into(), g.stack_rate_deg_s.to_string());
    }
    if let Some(i) = &s.integration {
        integration_metadata(&mut m, i);
    }
    if let Some(t) = &s.timing {
        let mut put = |prefix: &str, l: &spacehil_mission::Latencies| {
            m.insert(format!("{prefix}_ticks"), l.count.to_string());
            m.insert(format!("{prefix}_p50_us"), l.p50_us.to_string());
            m.insert(format!("{prefix}_p99_us"), l.p99_us.to_string());
            m.insert(format!("{prefix}_p999_us"), l.p999_us.to_string());
            m.insert(format!("{prefix}_max_us"), l.max_us.to_string());
        };
        put("response", &t.response);
        if let Some(w) = &t.wake_late {
            put("wake_late", w);
        }
        m.insert("deadline_misses".into(), t.deadline_misses.to_string());
    }
    if let Some(v) = &s.launcher_verdict {
        m.insert("launcher_verdict".into(), v.clone());
    }
    if !s.faults.is_empty() {
        m.insert("faults".into(), s.faults.join("; "));
    }
    // Only when the flight software printed: a silent one leaves the log as it was.
    if s.console_lines > 0 {
        m.insert("console_lines".into(), s.console_lines.to_string());
        m.insert("console_dropped".into(), s.console_dropped.to_string());
    }
    m
}
