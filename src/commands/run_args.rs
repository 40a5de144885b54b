//! The command lines `spacehil run` starts its participants with: the plant, the
//! flight software (ours, or `--gnc-cmd`) and the recorder.

use std::path::Path;
use std::process::Command as Proc;

use super::node::RunOptions;
use super::run::{bad_command_name, log_metadata, LogArgs};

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
        Some(line) => spacehil_runtime::supervisor::flight_software(line, run_id, scenario_abs),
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
                "--startup-timeout-ms",
                &opts.startup_timeout_ms.to_string(),
            ])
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
        "--startup-timeout-ms".into(),
        opts.startup_timeout_ms.to_string(),
    ];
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
        "--startup-timeout-ms".into(),
        opts.startup_timeout_ms.to_string(),
        "--stall-timeout-ms".into(),
        (2 * opts.peer_timeout_ms + 1000).to_string(),
    ];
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
