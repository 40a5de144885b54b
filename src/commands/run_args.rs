//! The command lines `spacehil run` starts its participants with: the plant, the
//! flight software (ours, or `--gnc-cmd`) and the recorder, and the recording options
//! ([`LogArgs`]) they carry.

use std::path::Path;
use std::process::Command as Proc;

use super::node::RunOptions;
use std::collections::BTreeMap;
use std::path::PathBuf;

use spacehil_recorder::live::LiveAddr;

/// The flight software's command: ours, or `--gnc-cmd` through `sh -c`.
pub(super) fn gnc_command(
    exe: &Path,
    scenario_abs: &Path,
    run_id: &str,
    opts: &RunOptions,
    gnc_cmd: &Option<String>,
    overrides_args: &[String],
) -> Proc {
    match gnc_cmd {
        Some(line) => {
            let mut c = spacehil_runtime::supervisor::flight_software(line, run_id, scenario_abs);
            // The SDK's handshake waits as long as the plant does.
            c.env(
                "SPACEHIL_STARTUP_TIMEOUT_S",
                opts.startup_timeout().as_secs_f64().to_string(),
            );
            c
        }
        None => {
            let mut c = Proc::new(exe);
            c.args([
                "gnc",
                "--scenario",
                &scenario_abs.display().to_string(),
                "--run-id",
                run_id,
                "--peer-timeout-ms",
                &opts.peer_timeout_ms.to_string(),
                "--spin-us",
                &opts.spin_us.to_string(),
            ])
            .args(opts.startup_args())
            .args(overrides_args);
            c
        }
    }
}

/// The plant's command line; `recorder` when a recorder takes part.
pub(super) fn plant_args(
    scenario_abs: &Path,
    opts: &RunOptions,
    run_id: &str,
    overrides_args: &[String],
    recorder: bool,
) -> Vec<String> {
    let mut args: Vec<String> = vec![
        "plant".into(),
        "--scenario".into(),
        scenario_abs.display().to_string(),
        "--run-id".into(),
        run_id.to_string(),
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
    args.extend(opts.startup_args());
    args.extend(overrides_args.iter().cloned());
    if let Some(d) = opts.duration {
        args.extend(["--duration".into(), d.to_string()]);
    }
    if let Some(seed) = opts.seed {
        args.extend(["--seed".into(), seed.to_string()]);
    }
    if opts.realtime {
        args.push("--realtime".into());
    }
    if opts.log_timing {
        args.push("--log-timing".into());
    }
    if recorder {
        args.push("--require-recorder".into());
        args.extend([
            "--recorder-timeout-ms".into(),
            opts.recorder_timeout_ms.to_string(),
        ]);
    }
    args
}

/// The recorder's command line: writing `log.log`, feeding `log.live`, or both.
pub(super) fn recorder_args(
    scenario_abs: &Path,
    opts: &RunOptions,
    run_id: &str,
    log_run_id: &str,
    log: &LogArgs,
    gnc_cmd: &Option<String>,
    overrides_args: &[String],
) -> Vec<String> {
    let mut args: Vec<String> = vec![
        "recorder".into(),
        "--scenario".into(),
        scenario_abs.display().to_string(),
        "--run-id".into(),
        run_id.to_string(),
        "--log-run-id".into(),
        log_run_id.to_string(),
        "--flush-every-s".into(),
        log.flush_every_s.to_string(),
        "--stall-timeout-ms".into(),
        (2 * opts.peer_timeout_ms + 1000).to_string(),
    ];
    args.extend(opts.startup_args());
    if let Some(path) = &log.log {
        args.extend(["--out".into(), path.display().to_string()]);
    }
    if let Some(live) = &log.live {
        args.extend(["--live".into(), live.to_string()]);
        args.extend(["--live-wait-s".into(), log.live_wait_s.to_string()]);
    }
    if log.force {
        args.push("--force".into());
    }
    args.extend(overrides_args.iter().cloned());
    for (k, v) in log_metadata(opts, gnc_cmd) {
        args.extend(["--meta".into(), format!("{k}={v}")]);
    }
    args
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
    /// When the run fails, write why, typed, to this JSON file: `kind` (died, killed,
    /// stopped, stalled, never_joined, infrastructure, failed, diverged, bad_command,
    /// mismatch, intruder, input, interrupted), `role` (the participant that failed, or
    /// null) and `message`. Nothing is written when the run completes.
    #[arg(long, value_name = "FILE.json")]
    pub error_json: Option<PathBuf>,
    /// Write the verdict as JUnit XML for a CI system: one test case, the scenario's
    /// [success] criteria each a property (PASS or FAIL with what was measured), a failure
    /// element naming what was not met or why the run failed. Written whether the run
    /// passes or not.
    #[arg(long, value_name = "FILE.xml")]
    pub junit: Option<PathBuf>,
    /// Where the flight software's stdout and stderr go, each line with the wall time
    /// since it started and the stream (default: `<log>.gnc.txt` beside --log, else
    /// `spacehil-<run id>.gnc.txt` in the temporary folder; the summary says where). With
    /// --log they are also logged on /gnc/console (foxglove.Log, at the tick they were
    /// read; the first 20000 lines).
    #[arg(long, value_name = "FILE.txt")]
    pub gnc_output: Option<PathBuf>,
    /// The cap of the --gnc-output file [MB]: a chattier flight software's further lines
    /// are counted and left out (the file says so at its end).
    #[arg(long, value_name = "MB", default_value_t = 64.0)]
    pub gnc_output_max_mb: f64,
    /// With --log: the run id written into the log (default: --run-id, else
    /// `<scenario>-seed<seed>`).
    #[arg(long, value_name = "ID")]
    pub log_run_id: Option<String>,
    /// Overwrite an existing --log, --summary-json, --error-json, --junit or --gnc-output
    /// file (never an input of the run).
    #[arg(long)]
    pub force: bool,
    /// Stream the run live to Foxglove or Lichtblick: a Foxglove WebSocket server on
    /// [ADDR:]PORT (ADDR 127.0.0.1 unless given; 0.0.0.0 to be seen from other hosts)
    /// with the log's topics. A slow or absent viewer never slows the run. With or
    /// without --log.
    #[arg(long, value_name = "[ADDR:]PORT")]
    pub live: Option<LiveAddr>,
    /// With --live: hold the run's start until a viewer subscribes, at most this long [s]
    /// (to watch a fast lockstep run from its first tick).
    #[arg(long, value_name = "S", default_value_t = 0.0, requires = "live")]
    pub live_wait_s: f64,
}

impl LogArgs {
    /// Where the flight software's console goes in run `run_id`.
    pub(super) fn gnc_output(&self, run_id: &str) -> PathBuf {
        match (&self.gnc_output, &self.log) {
            (Some(p), _) => p.clone(),
            (None, Some(log)) => {
                let mut name = log.file_stem().unwrap_or_default().to_os_string();
                name.push(".gnc.txt");
                log.with_file_name(name)
            }
            (None, None) => std::env::temp_dir().join(format!("spacehil-{run_id}.gnc.txt")),
        }
    }

    /// Whether a recorder takes part (a log, a live view or both).
    pub(super) fn recorder(&self) -> bool {
        self.log.is_some() || self.live.is_some()
    }
}

/// Run metadata the launcher adds to a log (the recorder gets the rest from Hello).
pub(super) fn log_metadata(
    opts: &RunOptions,
    gnc_cmd: &Option<String>,
) -> BTreeMap<String, String> {
    spacehil_recorder::writer::launcher_metadata(
        bad_command_name(opts.on_bad_command),
        gnc_cmd.as_deref().unwrap_or("spacehil gnc"),
        opts.duration,
    )
}

fn bad_command_name(b: super::node::BadCommand) -> &'static str {
    match b {
        super::node::BadCommand::Abort => "abort",
        super::node::BadCommand::HoldLast => "hold-last",
        super::node::BadCommand::Zero => "zero",
    }
}
