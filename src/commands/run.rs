//! `spacehil run`: plant and flight software as two child processes (or in one process),
//! with a progress bar, a summary, and one-line reasons when something fails.

use std::collections::BTreeMap;
use std::io::{BufRead, BufReader, IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, Command as Proc, ExitStatus, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use anyhow::{anyhow, Result};
use serde_json::Value;
use spacehil_bridge::ports::InProcessPort;
use spacehil_config::Scenario;
use spacehil_plant::node::{run_node, NodeOptions, RunSummary};
use spacehil_plant::Plant;
use spacehil_recorder::in_process::{TeePort, ThreadLog};
use spacehil_recorder::LogOptions;
use spacehil_recorder::LogSummary;

use super::node::{summary_json, RunOptions};

/// A run id unique on this host: `r<pid>-<ms since epoch, base 36>`.
pub fn fresh_run_id() -> String {
    let ms = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_millis())
        .unwrap_or(0);
    let mut x = ms;
    let mut s = String::new();
    while x > 0 {
        let d = (x % 36) as u32;
        s.insert(0, std::char::from_digit(d, 36).unwrap_or('0'));
        x /= 36;
    }
    format!("r{}-{s}", std::process::id())
}

/// Draws `[####----] 42%  tick k/n  ETA` on stderr.
pub struct Progress {
    start: Instant,
    last_draw: Instant,
    tty: bool,
    last_pct: u64,
    unit: &'static str,
    /// Appended to the bar (e.g. a failure count).
    pub note: String,
}

impl Progress {
    pub fn new() -> Self {
        Self::counting("tick")
    }

    /// A bar counting `unit`s.
    pub fn counting(unit: &'static str) -> Self {
        Self {
            start: Instant::now(),
            last_draw: Instant::now() - Duration::from_secs(1),
            tty: std::io::stderr().is_terminal(),
            last_pct: u64::MAX,
            unit,
            note: String::new(),
        }
    }

    pub fn update(&mut self, k: u64, n: u64) {
        let pct = (k * 100).checked_div(n).unwrap_or(100);
        let due = if self.tty {
            self.last_draw.elapsed() > Duration::from_millis(100) || k == n
        } else {
            pct / 25 != self.last_pct / 25 || self.last_pct == u64::MAX
        };
        if !due || pct == self.last_pct {
            return;
        }
        self.last_pct = pct;
        self.last_draw = Instant::now();
        let width = 30;
        let filled = (pct as usize * width) / 100;
        let elapsed = self.start.elapsed().as_secs_f64();
        let eta = if k > 0 {
            elapsed * (n - k) as f64 / k as f64
        } else {
            0.0
        };
        let bar = format!(
            "  [{}{}] {pct:>3}%  {} {k}/{n}  elapsed {elapsed:.1} s  ETA {eta:.1} s{}",
            "#".repeat(filled),
            "-".repeat(width - filled),
            self.unit,
            self.note
        );
        let mut err = std::io::stderr();
        if self.tty {
            let _ = write!(err, "\r{bar}");
            if k == n {
                let _ = writeln!(err);
            }
        } else {
            let _ = writeln!(err, "{bar}");
        }
        let _ = err.flush();
    }
}

fn print_summary(run_id: &str, v: &Value) {
    let f = |k: &str| v[k].as_f64().unwrap_or(0.0);
    let u = |k: &str| v[k].as_u64().unwrap_or(0);
    let sim = f("sim_s");
    let wall = f("wall_s");
    println!("run {run_id}: {}", v["end"].as_str().unwrap_or("?"));
    println!(
        "  ticks      {}/{} ({sim:.2} s simulated in {wall:.2} s wall, {:.1}x real time)",
        u("ticks_done"),
        u("ticks_total"),
        if wall > 0.0 { sim / wall } else { 0.0 }
    );
    println!(
        "  faults     {} rejected commands, {} deadline misses; {} limit events",
        u("rejected_commands"),
        u("deadline_misses"),
        u("limit_events")
    );
    let fe = &v["final_error"];
    if u("ticks_done") == 0 {
        println!(
            "  stream digest {}",
            v["stream_digest"].as_str().unwrap_or("?")
        );
        return;
    }
    println!(
        "  final error axial {:+.4} m, normal {:.4} m, attitude {:.3} deg (true)",
        fe["axial_m"].as_f64().unwrap_or(f64::NAN),
        fe["normal_m"].as_f64().unwrap_or(f64::NAN),
        fe["attitude_deg"].as_f64().unwrap_or(f64::NAN)
    );
    match v["settle_time_s"].as_f64() {
        Some(t) => println!("  settled at {t:.2} s"),
        None => println!("  not settled (errors out of tolerance at the end)"),
    }
    println!(
        "  Eq. 7 (e_pos < tolerance and e_att < tolerance from the settle time on): {}",
        if v["success"].as_bool().unwrap_or(false) {
            "PASS"
        } else {
            "FAIL"
        }
    );
    println!(
        "  stream digest {}",
        v["stream_digest"].as_str().unwrap_or("?")
    );
    let ee = &v["ee_position_o"];
    println!(
        "  end-effector at [{:.4}, {:.4}, {:.4}] m in O",
        ee[0].as_f64().unwrap_or(0.0),
        ee[1].as_f64().unwrap_or(0.0),
        ee[2].as_f64().unwrap_or(0.0)
    );
    if let Some(links) = v["flex"].as_array().filter(|l| !l.is_empty()) {
        for l in links {
            println!(
                "  flexible   {}: peak tip deflection {:.3} mm, tip rotation {:.4} deg, elastic energy {:.3e} J",
                l["link"].as_str().unwrap_or("?"),
                l["peak_tip_deflection_m"].as_f64().unwrap_or(0.0) * 1e3,
                l["peak_tip_rotation_rad"].as_f64().unwrap_or(0.0).to_degrees(),
                l["peak_elastic_energy_j"].as_f64().unwrap_or(0.0)
            );
        }
        let o = &v["ee_flex_offset"];
        println!(
            "  flexibility moved the end-effector from the rigid arm's pose by {:.3} mm at most \
             ({:.3} mm rms), {:.4} deg",
            o["peak_m"].as_f64().unwrap_or(0.0) * 1e3,
            o["rms_m"].as_f64().unwrap_or(0.0) * 1e3,
            o["peak_deg"].as_f64().unwrap_or(0.0)
        );
    }
    let c = &v["contact"];
    if c.is_object() {
        let f = |k: &str| c[k].as_f64().unwrap_or(0.0);
        match c["first_contact_s"].as_f64() {
            None => println!("  contact    none (no pair touched)"),
            Some(t0) => {
                println!(
                    "  contact    first at {t0:.2} s, {} begins, {:.2} s touching, peak normal force {:.2} N",
                    c["begins"].as_u64().unwrap_or(0),
                    f("contact_s"),
                    f("peak_normal_force_n")
                );
                for p in c["pairs"].as_array().into_iter().flatten() {
                    if p["begins"].as_u64().unwrap_or(0) > 0 {
                        println!(
                            "             {} / {}: {} begins, {:.2} s, peak {:.2} N, max penetration {:.3} mm",
                            p["a"].as_str().unwrap_or("?"),
                            p["b"].as_str().unwrap_or("?"),
                            p["begins"].as_u64().unwrap_or(0),
                            p["contact_s"].as_f64().unwrap_or(0.0),
                            p["peak_normal_force_n"].as_f64().unwrap_or(0.0),
                            p["max_penetration_m"].as_f64().unwrap_or(0.0) * 1e3
                        );
                    }
                    if p["cores_overlapped"].as_u64().unwrap_or(0) > 0 {
                        println!(
                            "  warning    {} / {} went deeper than its shapes' rounding (their convex cores overlapped \
                             {} times): the contact is too soft or has too few sub-steps, or the bodies started \
                             inside each other (`spacehil check` says)",
                            p["a"].as_str().unwrap_or("?"),
                            p["b"].as_str().unwrap_or("?"),
                            p["cores_overlapped"]
                        );
                    }
                }
                println!(
                    "  disturbance to the servicer: impulse {:.3} N s, angular impulse {:.3} N m s \
                     about the base CoM; base rate changed by {:.4} deg/s at most",
                    f("impulse_n_s"),
                    f("angular_impulse_n_m_s"),
                    f("base_rate_change_deg_s")
                );
                println!(
                    "  target pushed to {:.2} mm/s by contact",
                    f("target_speed_m_s") * 1e3
                );
            }
        }
    }
}

fn last_line(lines: &mpsc::Receiver<String>, keep: &mut Vec<String>) -> Option<String> {
    while let Ok(l) = lines.try_recv() {
        keep.push(l);
    }
    keep.iter().rev().find(|l| !l.trim().is_empty()).cloned()
}

fn spawn_lines(child: &mut Child, stdout: bool) -> mpsc::Receiver<String> {
    let (tx, rx) = mpsc::channel();
    let reader: Box<dyn std::io::Read + Send> = if stdout {
        Box::new(child.stdout.take().expect("piped stdout"))
    } else {
        Box::new(child.stderr.take().expect("piped stderr"))
    };
    std::thread::spawn(move || {
        for line in BufReader::new(reader).lines().map_while(Result::ok) {
            if tx.send(line).is_err() {
                break;
            }
        }
    });
    rx
}

fn kill(child: &mut Child) {
    let _ = child.kill();
    let _ = child.wait();
}

/// Where and how `run --log` records.
#[derive(Clone, Debug, clap::Args)]
pub struct LogArgs {
    /// Record the run into this MCAP file (a recorder process joins the run).
    #[arg(long, value_name = "FILE.mcap")]
    pub log: Option<PathBuf>,
    /// With --log: close and flush a chunk every this many simulated seconds.
    #[arg(long, default_value_t = 1.0)]
    pub flush_every_s: f64,
    /// Also write the run's summary (final errors, settle time, Eq. 7, peak efforts, the
    /// error time series) to this JSON file.
    #[arg(long, value_name = "FILE.json")]
    pub summary_json: Option<PathBuf>,
    /// With --log: the run id written into the log (default: --run-id, else
    /// `<scenario>-seed<seed>`).
    #[arg(long, value_name = "ID")]
    pub log_run_id: Option<String>,
}

fn write_summary(path: &Option<PathBuf>, v: &Value) -> Result<()> {
    if let Some(p) = path {
        std::fs::write(p, serde_json::to_string(v)?)
            .map_err(|e| anyhow!("{}: {e}", p.display()))?;
    }
    Ok(())
}

/// What an in-process run gave.
pub struct InProcessOutcome {
    pub summary: RunSummary,
    /// Why it stopped early, if it did.
    pub error: Option<String>,
    /// The recorder thread's result, when logging.
    pub log: Option<Result<LogSummary, String>>,
}

/// One run with plant and GNC in this thread and, with `log`, a recorder thread.
pub fn run_in_process(
    s: &Scenario,
    node_opts: &mut NodeOptions,
    log: Option<ThreadLog>,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<InProcessOutcome> {
    let mut plant = Plant::new(s)?;
    let controller = spacehil_gnc::Gnc::new(s).map_err(|e| anyhow!("gnc: {e}"))?;
    let inner = InProcessPort::new(controller, &node_opts.run_id);
    let (result, recorded) = match log {
        None => {
            let mut port = inner;
            (
                run_node(&mut plant, s, &mut port, node_opts, progress),
                None,
            )
        }
        Some(thread_log) => {
            // The same Hello as with a recorder process, so the same log.
            node_opts.require_recorder = true;
            let (mut port, writer) = TeePort::new(inner, s, thread_log);
            let r = run_node(&mut plant, s, &mut port, node_opts, progress);
            drop(port);
            let w = writer
                .join()
                .map_err(|_| anyhow!("the recorder thread panicked"))?;
            (r, Some(w))
        }
    };
    let (summary, error) = match result {
        Ok(summary) => (summary, None),
        Err(b) => (b.1, Some(b.0.to_string())),
    };
    Ok(InProcessOutcome {
        summary,
        error,
        log: recorded,
    })
}

/// Run metadata the launcher adds to a log (the recorder gets the rest from Hello).
fn log_metadata(opts: &RunOptions, gnc_cmd: &Option<String>) -> BTreeMap<String, String> {
    let mut m = BTreeMap::new();
    m.insert(
        "on_bad_command".to_string(),
        bad_command_name(opts.on_bad_command).to_string(),
    );
    m.insert(
        "flight_software".to_string(),
        gnc_cmd.clone().unwrap_or_else(|| "spacehil gnc".into()),
    );
    if let Some(d) = opts.duration {
        m.insert("duration_s".to_string(), d.to_string());
    }
    m
}

fn bad_command_name(b: super::node::BadCommand) -> &'static str {
    match b {
        super::node::BadCommand::Abort => "abort",
        super::node::BadCommand::HoldLast => "hold-last",
        super::node::BadCommand::Zero => "zero",
    }
}

pub fn run(
    scenario: &Path,
    opts: &RunOptions,
    run_id: Option<String>,
    in_process: bool,
    gnc_cmd: Option<String>,
    log: &LogArgs,
) -> Result<()> {
    let s = opts.scenario(scenario)?;
    // The log names the run by the id given, else by scenario and seed: the IPC run id
    // of an unnamed run is fresh each time and stays out of the (reproducible) log.
    let log_run_id = log
        .log_run_id
        .clone()
        .or(run_id.clone())
        .unwrap_or_else(|| {
            let stem = scenario
                .file_stem()
                .map(|f| f.to_string_lossy().to_string())
                .unwrap_or_else(|| "run".into());
            format!("{stem}-seed{}", s.spec.run.seed)
        });
    let run_id = run_id.unwrap_or_else(fresh_run_id);
    if let Some(path) = &log.log {
        let dir = path
            .parent()
            .filter(|d| !d.as_os_str().is_empty())
            .unwrap_or(Path::new("."));
        if !dir.is_dir() {
            return Err(anyhow!(
                "--log {}: the folder {} does not exist",
                path.display(),
                dir.display()
            ));
        }
    }
    if in_process && gnc_cmd.is_some() {
        return Err(anyhow!(
            "--gnc-cmd runs a separate flight-software process: drop --in-process"
        ));
    }
    let ticks = s.control_ticks();
    eprintln!(
        "spacehil run {run_id}: {} ({} ticks of {} ms, {}{})",
        scenario.display(),
        ticks,
        s.spec.run.control_period_ns as f64 * 1e-6,
        if opts.realtime {
            "realtime"
        } else {
            "lockstep"
        },
        if in_process { ", in-process" } else { "" }
    );
    if in_process {
        let mut node_opts = opts.node_options(&s, &run_id);
        let thread_log = log.log.as_ref().map(|path| ThreadLog {
            out: path.clone(),
            log_run_id,
            metadata: log_metadata(opts, &gnc_cmd),
            options: LogOptions {
                flush_every_ns: (log.flush_every_s * 1e9).round() as i64,
                ..Default::default()
            },
        });
        let mut bar = Progress::new();
        let out = run_in_process(&s, &mut node_opts, thread_log, &mut |k, n| bar.update(k, n))?;
        let (summary, err, recorded) = (out.summary, out.error, out.log);
        let v = summary_json(&summary);
        print_summary(&run_id, &v);
        write_summary(&log.summary_json, &v)?;
        if let (Some(path), Some(w)) = (&log.log, &recorded) {
            match w {
                Ok(l) => println!(
                    "  log        {} ({} messages, {:.1} MB)",
                    path.display(),
                    l.messages,
                    std::fs::metadata(path).map(|m| m.len()).unwrap_or(0) as f64 / 1e6
                ),
                Err(e) => println!("  log        {}: {e}", path.display()),
            }
        }
        if let Some(e) = err {
            return Err(anyhow!("{e}"));
        }
        if let Some(Err(e)) = recorded {
            return Err(anyhow!("recorder: {e}"));
        }
        return Ok(());
    }
    let exe = std::env::current_exe()?;
    let scenario_abs = std::fs::canonicalize(scenario)?;
    let mut plant_args: Vec<String> = vec![
        "plant".into(),
        "--scenario".into(),
        scenario_abs.display().to_string(),
        "--run-id".into(),
        run_id.clone(),
        "--progress".into(),
        "--latency-ticks".into(),
        opts.latency_ticks.to_string(),
        "--peer-timeout-ms".into(),
        opts.peer_timeout_ms.to_string(),
        "--spin-us".into(),
        opts.spin_us.to_string(),
        "--on-bad-command".into(),
        bad_command_name(opts.on_bad_command).into(),
    ];
    let overrides_args: Vec<String> = match &opts.overrides {
        Some(o) => vec![
            "--overrides".into(),
            std::fs::canonicalize(o)?.display().to_string(),
        ],
        None => vec![],
    };
    plant_args.extend(overrides_args.iter().cloned());
    let mut recorder = match &log.log {
        None => None,
        Some(path) => {
            plant_args.push("--require-recorder".into());
            plant_args.extend([
                "--recorder-timeout-ms".into(),
                opts.recorder_timeout_ms.to_string(),
            ]);
            let mut args: Vec<String> = vec![
                "recorder".into(),
                "--scenario".into(),
                scenario_abs.display().to_string(),
                "--run-id".into(),
                run_id.clone(),
                "--log-run-id".into(),
                log_run_id.clone(),
                "--out".into(),
                path.display().to_string(),
                "--flush-every-s".into(),
                log.flush_every_s.to_string(),
                "--startup-timeout-ms".into(),
                opts.startup_timeout_ms.to_string(),
                "--stall-timeout-ms".into(),
                (2 * opts.peer_timeout_ms + 1000).to_string(),
            ];
            args.extend(overrides_args.iter().cloned());
            for (k, v) in log_metadata(opts, &gnc_cmd) {
                args.extend(["--meta".into(), format!("{k}={v}")]);
            }
            let child = Proc::new(&exe)
                .args(&args)
                .stdout(Stdio::piped())
                .stderr(Stdio::piped())
                .stdin(Stdio::null())
                .spawn()
                .map_err(|e| anyhow!("cannot start the recorder: {e}"))?;
            Some(child)
        }
    };
    if let Some(d) = opts.duration {
        plant_args.extend(["--duration".into(), d.to_string()]);
    }
    if let Some(seed) = opts.seed {
        plant_args.extend(["--seed".into(), seed.to_string()]);
    }
    if opts.realtime {
        plant_args.push("--realtime".into());
    }
    let mut plant = match Proc::new(&exe)
        .args(&plant_args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .stdin(Stdio::null())
        .spawn()
    {
        Ok(c) => c,
        Err(e) => {
            if let Some(r) = recorder.as_mut() {
                kill(r);
            }
            return Err(anyhow!("cannot start the plant: {e}"));
        }
    };
    let gnc_spawn = match &gnc_cmd {
        Some(cmd) => {
            let cmd = cmd
                .replace("{run_id}", &run_id)
                .replace("{scenario}", &scenario_abs.display().to_string());
            Proc::new("sh")
                .arg("-c")
                .arg(cmd)
                .env("SPACEHIL_RUN_ID", &run_id)
                .env("SPACEHIL_SCENARIO", &scenario_abs)
                .stdout(Stdio::null())
                .stderr(Stdio::piped())
                .stdin(Stdio::null())
                .spawn()
        }
        None => Proc::new(&exe)
            .args([
                "gnc",
                "--scenario",
                &scenario_abs.display().to_string(),
                "--run-id",
                &run_id,
                "--peer-timeout-ms",
                &opts.peer_timeout_ms.to_string(),
                "--spin-us",
                &opts.spin_us.to_string(),
            ])
            .args(&overrides_args)
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .stdin(Stdio::null())
            .spawn(),
    };
    let mut gnc = match gnc_spawn {
        Ok(c) => c,
        Err(e) => {
            kill(&mut plant);
            if let Some(r) = recorder.as_mut() {
                kill(r);
            }
            return Err(anyhow!("cannot start the flight software: {e}"));
        }
    };
    match &recorder {
        Some(r) => eprintln!(
            "  plant pid {}, gnc pid {}, recorder pid {}",
            plant.id(),
            gnc.id(),
            r.id()
        ),
        None => eprintln!("  plant pid {}, gnc pid {}", plant.id(), gnc.id()),
    }
    let mut rec_out = recorder.as_mut().map(|r| spawn_lines(r, true));
    let rec_err = recorder.as_mut().map(|r| spawn_lines(r, false));
    let mut rec_status: Option<ExitStatus> = None;
    let mut rec_log: Vec<String> = Vec::new();
    let mut recorded: Option<Value> = None;
    let mut rec_failed_first = false;
    let mut gnc_failed_first = false;
    let mut plant_stopped_by_launcher = false;
    let plant_out = spawn_lines(&mut plant, true);
    let plant_err = spawn_lines(&mut plant, false);
    let gnc_err = spawn_lines(&mut gnc, false);
    let mut bar = Progress::new();
    let mut summary: Option<Value> = None;
    let (mut plant_log, mut gnc_log) = (Vec::new(), Vec::new());
    let mut plant_status: Option<ExitStatus> = None;
    let mut gnc_status: Option<ExitStatus> = None;
    let mut first_exit: Option<Instant> = None;
    loop {
        while let Ok(line) = plant_out.try_recv() {
            if let Some(rest) = line.strip_prefix("progress ") {
                let mut it = rest
                    .split_whitespace()
                    .filter_map(|x| x.parse::<u64>().ok());
                if let (Some(k), Some(n)) = (it.next(), it.next()) {
                    bar.update(k, n);
                }
            } else if let Some(rest) = line.strip_prefix("summary ") {
                summary = serde_json::from_str(rest).ok();
            }
        }
        if plant_status.is_none() {
            plant_status = plant.try_wait()?;
        }
        if gnc_status.is_none() {
            gnc_status = gnc.try_wait()?;
            if gnc_status.is_some_and(|s| !s.success()) && plant_status.is_none() {
                gnc_failed_first = true;
            }
        }
        if let (Some(r), None) = (recorder.as_mut(), rec_status) {
            rec_status = r.try_wait()?;
            if rec_status.is_some_and(|s| !s.success() && s.code().is_some())
                && plant_status.is_none()
            {
                rec_failed_first = true;
                // A recorder that gave up with an error (it could not create the file, say):
                // the run cannot be recorded, stop it now. A killed one the plant notices.
                kill(&mut plant);
                plant_status = plant.try_wait()?;
            }
        }
        if (plant_status.is_some() || gnc_status.is_some()) && first_exit.is_none() {
            first_exit = Some(Instant::now());
        }
        if plant_status.is_some() && gnc_status.is_some() {
            break;
        }
        // One side ended: the other must follow within the fault bound, else it is stopped.
        if let Some(t) = first_exit {
            if t.elapsed() > Duration::from_millis(opts.peer_timeout_ms) + Duration::from_secs(2) {
                if plant_status.is_none() {
                    kill(&mut plant);
                    plant_status = plant.try_wait()?;
                    plant_log.push(
                        "plant: stopped by the launcher (did not exit after its peer)".into(),
                    );
                    plant_stopped_by_launcher = true;
                }
                if gnc_status.is_none() {
                    kill(&mut gnc);
                    gnc_status = gnc.try_wait()?;
                    gnc_log
                        .push("gnc: stopped by the launcher (did not exit after the plant)".into());
                }
                break;
            }
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    if let Some(r) = recorder.as_mut() {
        // It closes the log on End, or on noticing the plant is gone.
        let bound = Duration::from_millis(2 * opts.peer_timeout_ms + 3000);
        let t = Instant::now();
        while rec_status.is_none() {
            rec_status = r.try_wait()?;
            if rec_status.is_none() && t.elapsed() > bound {
                kill(r);
                rec_status = r.try_wait()?;
                rec_log.push(
                    "recorder: stopped by the launcher (did not exit after the plant)".into(),
                );
            }
            std::thread::sleep(Duration::from_millis(5));
        }
    }
    if let Some(rx) = rec_out.as_mut() {
        std::thread::sleep(Duration::from_millis(20));
        while let Ok(line) = rx.try_recv() {
            if let Some(rest) = line.strip_prefix("recorded ") {
                recorded = serde_json::from_str(rest).ok();
            }
        }
    }
    std::thread::sleep(Duration::from_millis(20));
    while let Ok(line) = plant_out.try_recv() {
        if let Some(rest) = line.strip_prefix("summary ") {
            summary = serde_json::from_str(rest).ok();
        }
    }
    let plant_last = last_line(&plant_err, &mut plant_log);
    let gnc_last = last_line(&gnc_err, &mut gnc_log);
    if let Some(v) = &summary {
        print_summary(&run_id, v);
        write_summary(&log.summary_json, v)?;
    }
    let describe = |s: Option<ExitStatus>| match s {
        Some(s) if s.code().is_some() => format!("exit code {}", s.code().unwrap_or(-1)),
        Some(_) => "killed by a signal".to_string(),
        None => "still running".to_string(),
    };
    let rec_last = rec_err.as_ref().and_then(|rx| last_line(rx, &mut rec_log));
    if let Some(path) = &log.log {
        match &recorded {
            Some(r) => println!(
                "  log        {} ({} messages, {:.1} MB{}); view it in Foxglove, inspect with `spacehil log info {}`",
                path.display(),
                r["messages"].as_u64().unwrap_or(0),
                r["bytes"].as_f64().unwrap_or(0.0) / 1e6,
                if r["lost"].is_null() { String::new() } else { format!(", {}", r["lost"].as_str().unwrap_or("")) },
                path.display()
            ),
            None => println!(
                "  log        {} was not closed by the recorder ({}); `spacehil log info` reads what was flushed",
                path.display(),
                rec_last
                    .clone()
                    .unwrap_or_else(|| format!("recorder: {}", describe(rec_status)))
            ),
        }
    }
    let rec_ok = recorder.is_none() || rec_status.is_some_and(|s| s.success());
    let plant_ok = plant_status.is_some_and(|s| s.success());
    let gnc_ok = gnc_status.is_some_and(|s| s.success());
    if rec_failed_first {
        if let Some(l) = &rec_last {
            return Err(anyhow!("{}", l.trim_start_matches("error: ")));
        }
    }
    // The plant had nothing to say (it was still waiting for the flight software to join).
    if gnc_failed_first && plant_stopped_by_launcher {
        return Err(anyhow!(
            "the flight software (pid {}) ended with {} before the plant: {}",
            gnc.id(),
            describe(gnc_status),
            gnc_last
                .map(|l| l.trim_start_matches("error: ").to_string())
                .unwrap_or_else(|| "it printed nothing".into())
        ));
    }
    match (plant_ok, gnc_ok) {
        (true, true) if !rec_ok => Err(anyhow!(
            "{}",
            rec_last
                .map(|l| l.trim_start_matches("error: ").to_string())
                .unwrap_or_else(|| format!("recorder: {}", describe(rec_status)))
        )),
        (true, true) => Ok(()),
        (false, _) => Err(anyhow!(
            "{}",
            plant_last
                .map(|l| l.trim_start_matches("error: ").to_string())
                .unwrap_or_else(|| format!(
                    "plant (pid {}) ended with {}",
                    plant.id(),
                    describe(plant_status)
                ))
        )),
        (true, false) => Err(anyhow!(
            "{}",
            gnc_last
                .map(|l| l.trim_start_matches("error: ").to_string())
                .unwrap_or_else(|| format!(
                    "gnc (pid {}) ended with {}",
                    gnc.id(),
                    describe(gnc_status)
                ))
        )),
    }
}
