//! `spacehil recorder`, `spacehil log info` and `spacehil log export`.

use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Duration;

use anyhow::{anyhow, Result};
use serde_json::json;
use spacehil_bridge::auth::RunSecret;
use spacehil_config::Scenario;
use spacehil_interface::{name_str, Hello, Truth, MAX_JOINTS, NAME_LEN};
use spacehil_recorder::node::{run_recorder, RecorderOptions};
use spacehil_recorder::reader::interface_schema;
use spacehil_recorder::schema::{read_number, Prim, Value};
use spacehil_recorder::{Log, LogOptions};
use spacehil_runtime::failure::record_error;

use super::human::{duration_ns, fixed};

mod plot;
pub use plot::plot;

/// Options of the recorder process.
#[derive(Clone, Debug, clap::Args)]
pub struct RecorderArgs {
    /// Scenario TOML file of the run (attached to the log; sets the scene).
    #[arg(long)]
    pub scenario: PathBuf,
    /// Run id of the processes to record (services spacehil/<run_id>/...).
    #[arg(long)]
    pub run_id: String,
    /// MCAP file to write (with --live it may be left out).
    #[arg(long, required_unless_present = "live")]
    pub out: Option<PathBuf>,
    /// Also serve the run live to Foxglove or Lichtblick (a Foxglove WebSocket server on
    /// [ADDR:]PORT; port 0 picks a free one, printed as `live ws://ADDR:PORT`).
    #[arg(long, value_name = "[ADDR:]PORT")]
    pub live: Option<spacehil_recorder::live::LiveAddr>,
    /// With --live: before the run starts, wait this long at most for a viewer to
    /// subscribe [s] (the plant's --startup-timeout-s must allow for it).
    #[arg(long, value_name = "S", default_value_t = 0.0, requires = "live")]
    pub live_wait_s: f64,
    /// Scenario overrides of the run (see `spacehil run --help`).
    #[arg(long, value_name = "FILE.json")]
    pub overrides: Option<PathBuf>,
    /// Run id written into the log (default: the run id).
    #[arg(long)]
    pub log_run_id: Option<String>,
    /// Close and flush a chunk every this many simulated seconds.
    #[arg(long, default_value_t = 1.0)]
    pub flush_every_s: f64,
    /// zstd compression level of the chunks (1 is fast and, on these logs, as small as 3).
    #[arg(long, default_value_t = 1)]
    pub zstd_level: u32,
    /// Extra run metadata, KEY=VALUE (repeatable).
    #[arg(long = "meta", value_name = "KEY=VALUE")]
    pub meta: Vec<String>,
    /// How long to wait for the plant's Hello [ms].
    #[arg(long, default_value_t = 60_000)]
    pub startup_timeout_ms: u64,
    /// Log the flight software's console from stdin on `/gnc/console` (what `spacehil run`
    /// passes on: one line each, `O<TAB>text` for stdout, `E<TAB>text` for stderr).
    #[arg(long)]
    pub console_stdin: bool,
    /// Longest silence of a live plant before the log is closed [ms].
    #[arg(long, default_value_t = 5_000)]
    pub stall_timeout_ms: u64,
    /// Overwrite an existing --out file.
    #[arg(long)]
    pub force: bool,
}

/// The recorder process. Prints `recorded {json}` on stdout at the end.
pub fn recorder(a: &RecorderArgs) -> Result<()> {
    let mut inputs = vec![a.scenario.clone()];
    inputs.extend(a.overrides.iter().cloned());
    if let Some(out) = &a.out {
        super::output::check_output("--out", out, &inputs, a.force)?;
    }
    let mut scenario = Scenario::from_file(&a.scenario)?;
    if let Some(o) = &a.overrides {
        scenario = scenario.with_overrides(&super::node::read_overrides(o)?)?;
    }
    if !(a.flush_every_s.is_finite() && a.flush_every_s > 0.0) {
        return Err(anyhow!(
            "--flush-every-s {}: expected a positive number of seconds",
            a.flush_every_s
        ));
    }
    let mut metadata = BTreeMap::new();
    for kv in &a.meta {
        let (k, v) = kv
            .split_once('=')
            .ok_or_else(|| anyhow!("--meta {kv}: expected KEY=VALUE"))?;
        metadata.insert(k.to_string(), v.to_string());
    }
    let opts = RecorderOptions {
        run_id: a.run_id.clone(),
        log_run_id: a.log_run_id.clone().unwrap_or_else(|| a.run_id.clone()),
        out: a.out.clone(),
        log: LogOptions {
            flush_every_ns: (a.flush_every_s * 1e9).round() as i64,
            zstd_level: a.zstd_level,
            live: a.live.clone(),
            live_wait: Duration::try_from_secs_f64(a.live_wait_s).map_err(|_| {
                anyhow!(
                    "--live-wait-s {}: expected a number of seconds, 0 or more",
                    a.live_wait_s
                )
            })?,
        },
        metadata,
        startup_timeout: Duration::from_millis(a.startup_timeout_ms),
        stall_timeout: Duration::from_millis(a.stall_timeout_ms),
        secret: RunSecret::from_env().map_err(|e| anyhow!("recorder: {e}"))?,
        console_stdin: a.console_stdin,
    };
    let rec = run_recorder(&scenario, &opts)
        .map_err(|e| super::node::reported(record_error(&e).prefixed("recorder: ")))?;
    let s = &rec.summary;
    println!(
        "recorded {}",
        json!({
            "file": a.out.as_ref().map(|p| p.display().to_string()),
            "bytes": rec.bytes,
            "messages": s.messages,
            "ticks": s.ticks,
            "end": s.end_reason,
            "lost": rec.lost,
            "grasp_detected_s": s.grasp.as_ref().and_then(|g| g.detected_s),
        })
    );
    match rec.lost {
        Some(why) => Err(anyhow!(
            "recorder: {why}; {}",
            match &a.out {
                Some(out) => format!("{} closed properly with an End saying so", out.display()),
                None => "the live view ended there".into(),
            }
        )),
        None => Ok(()),
    }
}

fn seconds(ns: u64) -> f64 {
    ns as f64 * 1e-9
}

/// `spacehil log info`.
pub fn info(path: &Path, as_json: bool) -> Result<()> {
    let log = Log::read(path).map_err(|e| anyhow!("{e}"))?;
    let counts = log.counts();
    let (t0, t1) = log.messages.iter().fold((u64::MAX, 0), |(a, b), m| {
        (a.min(m.log_time_ns), b.max(m.log_time_ns))
    });
    let t0 = if t0 == u64::MAX { 0 } else { t0 };
    let (t0, t1) = (log.sim_time_ns(t0), log.sim_time_ns(t1));
    let run = log.run().cloned().unwrap_or_default();
    let summary = log.summary().cloned();
    let expected_ticks: Option<u64> = run.get("ticks").and_then(|t| t.parse().ok());
    let truths = log
        .channel("/truth")
        .map(|c| counts.get(&c.id).copied().unwrap_or(0))
        .unwrap_or(0);
    let lost = log.truncated.as_ref().map(|why| {
        let upto = seconds(t1);
        match expected_ticks {
            Some(n) => format!(
                "{why}: read up to t = {upto:.3} s ({truths} of {} ticks); everything after the last flushed chunk is lost",
                n + 1
            ),
            None => format!("{why}: read up to t = {upto:.3} s; everything after is lost"),
        }
    });
    if as_json {
        let channels: Vec<_> = log
            .channels
            .values()
            .map(|c| {
                json!({"topic": c.topic, "schema": c.schema_name, "encoding": c.message_encoding,
                       "messages": counts.get(&c.id).copied().unwrap_or(0)})
            })
            .collect();
        let attachments: Vec<_> = log
            .attachments
            .iter()
            .map(|a| json!({"name": a.name, "media_type": a.media_type, "bytes": a.data.len()}))
            .collect();
        println!(
            "{}",
            serde_json::to_string_pretty(&json!({
                "file": path.display().to_string(),
                "bytes": log.file_bytes,
                "complete": log.truncated.is_none(),
                "lost": lost,
                "start_s": seconds(t0),
                "end_s": seconds(t1),
                "messages": log.messages.len(),
                "channels": channels,
                "attachments": attachments,
                "run": run,
                "summary": summary,
            }))?
        );
        return Ok(());
    }
    println!("{}: {:.1} kB", path.display(), log.file_bytes as f64 / 1e3);
    match &lost {
        None => println!("  complete (summary and footer present)"),
        Some(l) => println!("  TRUNCATED: {l}"),
    }
    println!(
        "  {} messages from {:.3} s to {:.3} s (simulation time)",
        log.messages.len(),
        seconds(t0),
        seconds(t1)
    );
    println!("  channels:");
    for c in log.channels.values() {
        println!(
            "    {:<14} {:>8}  {} ({})",
            c.topic,
            counts.get(&c.id).copied().unwrap_or(0),
            c.schema_name,
            c.message_encoding
        );
    }
    println!("  attachments:");
    for a in &log.attachments {
        println!("    {} ({}, {} bytes)", a.name, a.media_type, a.data.len());
    }
    println!("  run:");
    for (k, v) in &run {
        // Nanosecond counts also in the unit that suits them.
        match (k.ends_with("_ns"), v.parse::<u64>()) {
            (true, Ok(ns)) => println!("    {k:<22} {v} ({})", duration_ns(ns)),
            _ => println!("    {k:<22} {v}"),
        }
    }
    match summary {
        Some(s) => print_summary_metadata(&s),
        None => println!("  summary: none (the log was not closed; see above)"),
    }
    Ok(())
}

/// A metadata number with `decimals` decimals and its unit, or `none`.
fn with_unit(text: &str, decimals: usize, unit: &str) -> String {
    match text.parse::<f64>() {
        Ok(_) => format!("{} {unit}", fixed(text, decimals)),
        Err(_) if text.is_empty() => "none".into(),
        Err(_) => text.to_string(),
    }
}

/// A metadata length in metres, in millimetres.
fn milli(text: &str) -> String {
    text.parse::<f64>()
        .map_or(text.to_string(), |m| (m * 1e3).to_string())
}

fn cell(v: Value, out: &mut String) {
    use std::fmt::Write as _;
    let _ = match v {
        Value::U(x) => write!(out, "{x}"),
        Value::I(x) => write!(out, "{x}"),
        Value::F(x) => write!(out, "{x:?}"),
    };
}

/// `spacehil log export --csv`: one row per message, one column per number (arrays as
/// `name[i]`, joint arrays cut to the robot's joints, names as text).
pub fn export(path: &Path, topic: &str, out: Option<&Path>) -> Result<()> {
    let log = Log::read(path).map_err(|e| anyhow!("{e}"))?;
    let Some(ch) = log.channel(topic) else {
        let topics: Vec<_> = log.channels.values().map(|c| c.topic.as_str()).collect();
        return Err(anyhow!(
            "{}: no topic {topic}; the log has {}",
            path.display(),
            topics.join(", ")
        ));
    };
    let Some(schema) = interface_schema(topic) else {
        return Err(anyhow!(
            "{}: {topic} is JSON ({}); export covers the interface messages: /hello /measurement /truth /command /telemetry /event /end",
            path.display(),
            ch.schema_name
        ));
    };
    if ch.schema_text != schema.ros2msg() {
        let version = log
            .run()
            .and_then(|r| r.get("interface_version").cloned())
            .unwrap_or_else(|| "?".into());
        return Err(anyhow!(
            "{}: {topic}: the log's schema differs from this build's (the log says interface \
             version {version}, this build speaks {}; or the log is damaged)",
            path.display(),
            spacehil_interface::INTERFACE_VERSION
        ));
    }
    let hello: Option<Hello> = log
        .decoded::<Hello>("/hello")
        .ok()
        .and_then(|h| h.first().copied());
    let n_joints = hello.map(|h| h.header.n as usize).unwrap_or(MAX_JOINTS);
    let joint_names: Vec<String> = hello
        .map(|h| {
            h.joint_names[..n_joints]
                .iter()
                .map(|j| name_str(j))
                .collect()
        })
        .unwrap_or_default();
    let mut w: Box<dyn Write> = match out {
        Some(p) => Box::new(std::io::BufWriter::new(
            std::fs::File::create(p).map_err(|e| anyhow!("{}: {e}", p.display()))?,
        )),
        None => Box::new(std::io::BufWriter::new(std::io::stdout().lock())),
    };
    let header = spacehil_recorder::schema::header_fields();
    let text_fields = ["text", "run_id", "joint_names"];
    let mut columns = vec!["t_s".to_string()];
    for f in header.iter().filter(|f| f.name != "run_id") {
        columns.push(format!("header.{}", f.public_name()));
    }
    let body: Vec<_> = schema
        .fields
        .iter()
        .filter(|f| f.prim != Prim::Header)
        .collect();
    // Flexible-link arrays are cut to the run's flexible links and elastic coordinates.
    let first_truth = (topic == "/truth")
        .then(|| log.decoded::<Truth>("/truth").ok())
        .flatten()
        .and_then(|t| t.first().copied());
    let widths = spacehil_recorder::table::Widths::of(hello.as_ref(), first_truth.as_ref());
    let width = |f: &spacehil_recorder::schema::Field| widths.of_field(f);
    for f in &body {
        if text_fields.contains(&f.name) || f.count == 0 {
            columns.push(f.public_name().to_string());
        } else if width(f) == 0 {
            continue;
        } else {
            for i in 0..width(f) {
                let label = match joint_names.get(i) {
                    Some(j) if f.count == MAX_JOINTS => format!("{}[{j}]", f.public_name()),
                    _ => format!("{}[{i}]", f.public_name()),
                };
                columns.push(label);
            }
        }
    }
    writeln!(w, "{}", columns.join(","))?;
    let mut row = String::new();
    for m in log.on(topic) {
        let bytes = &m.data[4..];
        if bytes.len() != schema.size {
            return Err(anyhow!(
                "{topic}: a message of {} bytes (expected {})",
                bytes.len(),
                schema.size
            ));
        }
        row.clear();
        row.push_str(&format!(
            "{:?}",
            log.sim_time_ns(m.log_time_ns) as f64 * 1e-9
        ));
        for f in header.iter().filter(|f| f.name != "run_id") {
            row.push(',');
            cell(read_number(bytes, f, 0), &mut row);
        }
        for f in &body {
            if text_fields.contains(&f.name) {
                let raw = &bytes[f.offset..f.offset + f.size()];
                let text = if f.name == "joint_names" {
                    raw.chunks(NAME_LEN)
                        .take(n_joints)
                        .map(name_str)
                        .collect::<Vec<_>>()
                        .join(" ")
                } else {
                    name_str(raw)
                };
                row.push_str(&format!(",\"{}\"", text.replace('"', "\"\"")));
            } else {
                let cells = if f.count == 0 { 1 } else { width(f) };
                for i in 0..cells {
                    row.push(',');
                    cell(read_number(bytes, f, i), &mut row);
                }
            }
        }
        writeln!(w, "{row}")?;
    }
    w.flush()?;
    if let Some(why) = &log.truncated {
        eprintln!(
            "warning: {}: {why}; exported what was readable",
            path.display()
        );
    }
    Ok(())
}

/// The summary metadata (`spacehil.summary`) for people.
fn print_summary_metadata(s: &std::collections::BTreeMap<String, String>) {
    let g = |k: &str| s.get(k).cloned().unwrap_or_default();
    let (reason, text) = (g("end_reason"), g("end_text"));
    println!("  summary:");
    if text.is_empty() || text == reason {
        println!("    end            {reason}");
    } else {
        println!("    end            {reason}: {text}");
    }
    if let Some(v) = s.get("launcher_verdict") {
        println!("    launcher       {v}");
    }
    for f in s.get("faults").iter().flat_map(|v| v.split("; ")) {
        println!("    fault          {f}");
    }
    println!(
        "    final error    axial {} m, normal {} m, attitude {} deg",
        fixed(&g("final_axial_m"), 4),
        fixed(&g("final_normal_m"), 4),
        fixed(&g("final_attitude_deg"), 3)
    );
    println!(
        "    settle time    {}",
        with_unit(&g("settle_time_s"), 2, "s")
    );
    match s.get("grasp_s") {
        None => println!("    Eq. 7          {}", g("success")),
        Some(t) => {
            println!(
                "    success        {} (Eq. 7 and the capture criteria)",
                g("success")
            );
            let detected = g("grasp_detected_s");
            println!(
                "    capture        every finger on the target at {}, grasp detected by the \
                 flight software at {}, held to the end: {}, slip {} mm; stack rate at the end \
                 {} deg/s",
                with_unit(t, 2, "s"),
                with_unit(&detected, 2, "s"),
                g("grasp_held"),
                fixed(&milli(&g("grasp_slip_m")), 2),
                fixed(&g("stack_rate_deg_s"), 3)
            );
        }
    }
    if let (Some(o), Some(t)) = (
        s.get("peak_ee_flex_offset_m"),
        s.get("peak_tip_deflection_m"),
    ) {
        println!(
            "    flexible       end-effector offset from the rigid arm {} mm at most, \
             peak tip deflection {} mm",
            fixed(&milli(o), 3),
            fixed(&milli(t), 3)
        );
    }
    if let Some(peak) = s.get("peak_contact_force_n") {
        println!(
            "    contact        first at {}, {} begins, {} touching, peak normal force {} N",
            with_unit(&g("first_contact_s"), 2, "s"),
            g("contact_begins"),
            with_unit(&g("contact_s"), 2, "s"),
            fixed(peak, 2)
        );
    }
    let e = |k: &str| {
        g(k).parse::<f64>()
            .map_or("?".into(), |v| format!("{v:.1e}"))
    };
    if let Some(method) = s.get("integrator") {
        println!(
            "    integrator     {method}: {} steps ({} rejected), the smallest {} ms at {}; \
             end-effector error estimate {} m, {} rad",
            g("integration_steps"),
            g("integration_rejected"),
            fixed(&milli(&g("smallest_step_s")), 3),
            with_unit(&g("smallest_step_at_s"), 3, "s"),
            e("ee_error_estimate_m"),
            e("ee_error_estimate_rad"),
        );
    }
    let us = |k: &str| {
        g(k).parse::<f64>()
            .map_or("?".into(), |v| format!("{v:.1}"))
    };
    for (key, what) in [("response", "response  "), ("wake_late", "wake-up   ")] {
        if s.contains_key(&format!("{key}_p50_us")) {
            println!(
                "    {what}     p50 {} us, p99 {} us, p99.9 {} us, max {} us over {} ticks{}",
                us(&format!("{key}_p50_us")),
                us(&format!("{key}_p99_us")),
                us(&format!("{key}_p999_us")),
                us(&format!("{key}_max_us")),
                g(&format!("{key}_ticks")),
                if key == "response" {
                    format!(
                        " (Measurement out to Command in; {} deadline misses)",
                        g("deadline_misses")
                    )
                } else {
                    " late (the bench clock)".into()
                }
            );
        }
    }
    if s.contains_key("reference_error_end_m") {
        println!(
            "    reference      against a run at a tenth of the tolerance: {} m, {} rad at the \
             end, {} m, {} rad at most",
            e("reference_error_end_m"),
            e("reference_error_end_rad"),
            e("reference_error_largest_m"),
            e("reference_error_largest_rad"),
        );
    }
}
