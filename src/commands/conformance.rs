//! `spacehil conformance`: the battery of `spacehil-conformance` on a binary, its verdicts
//! printed (text or JSON) and written as JUnit XML.

use std::path::{Path, PathBuf};
use std::time::Duration;

use anyhow::{anyhow, Result};
use serde_json::json;
use spacehil_conformance::junit::junit;
use spacehil_conformance::{Battery, Check, Report};

/// The arguments of `spacehil conformance`.
#[derive(Debug, clap::Args)]
pub struct ConformanceArgs {
    /// The flight software under test, a command line run through `sh -c` ({run_id} and
    /// {scenario} are replaced; SPACEHIL_RUN_ID, SPACEHIL_RUN_SECRET and
    /// SPACEHIL_SCENARIO are set).
    #[arg(long, value_name = "CMD")]
    pub gnc_cmd: String,
    /// Scenario TOML file to fly.
    #[arg(long, default_value = "config/scenarios/motion_sync.toml")]
    pub scenario: PathBuf,
    /// Simulated seconds of each nominal flight.
    #[arg(long, default_value_t = 2.0)]
    pub duration: f64,
    /// How long the binary may take to exit once the plant ended the run [ms].
    #[arg(long, default_value_t = 2000)]
    pub exit_bound_ms: u64,
    /// Also write the verdicts as JUnit XML (for CI systems) to this file.
    #[arg(long, value_name = "FILE.xml")]
    pub junit: Option<PathBuf>,
    /// Write over an existing --junit file.
    #[arg(long)]
    pub force: bool,
    /// Print the verdicts as JSON instead of text.
    #[arg(long)]
    pub json: bool,
}

fn print_check(c: &Check) {
    let verdict = if c.passed { "PASS" } else { "FAIL" };
    println!("  {verdict}  {:<20} {}", c.name, c.reason);
}

/// `spacehil conformance`.
pub fn run(args: &ConformanceArgs) -> Result<()> {
    if !args.scenario.is_file() {
        return Err(anyhow!(
            "{}: no such scenario file (pass --scenario FILE; the default is relative to a \
             spacehil checkout)",
            args.scenario.display()
        ));
    }
    let scenario_path = std::fs::canonicalize(&args.scenario)?;
    let opts = super::node::RunOptions {
        duration: Some(args.duration),
        ..default_run_options()
    };
    let scenario = opts.scenario(&scenario_path)?;
    if let Some(j) = &args.junit {
        super::output::check_output(
            "--junit",
            j,
            std::slice::from_ref(&scenario_path),
            args.force,
        )?;
    }
    let exit_bound = Duration::from_millis(args.exit_bound_ms);
    if !args.json {
        println!(
            "spacehil conformance of `{}` on {} ({:.1} s, {} ticks per flight)",
            args.gnc_cmd,
            args.scenario.display(),
            args.duration,
            scenario.control_ticks()
        );
    }
    let quiet = args.json;
    let mut show = |c: &Check| {
        if !quiet {
            print_check(c)
        }
    };
    let spacehil_exe = std::env::current_exe()?;
    let battery = Battery {
        gnc_cmd: &args.gnc_cmd,
        spacehil_exe: &spacehil_exe,
        scenario_path: &scenario_path,
        scenario: &scenario,
        exit_bound,
    };
    let Report { checks, response } = battery.run(&mut show)?;
    let failed: Vec<&str> = checks
        .iter()
        .filter(|c| !c.passed)
        .map(|c| c.name)
        .collect();
    if let Some(j) = &args.junit {
        write_file(j, &junit(&checks, &args.gnc_cmd))?;
    }
    if args.json {
        println!(
            "{}",
            json!({"gnc_cmd": args.gnc_cmd, "scenario": args.scenario, "passed": failed.is_empty(),
                   "checks": checks, "response_time": response})
        );
    } else {
        println!(
            "{} of {} checks passed: {}",
            checks.len() - failed.len(),
            checks.len(),
            if failed.is_empty() { "PASS" } else { "FAIL" }
        );
    }
    if failed.is_empty() {
        Ok(())
    } else {
        Err(anyhow!("conformance failed: {}", failed.join(", ")))
    }
}

fn write_file(path: &Path, text: &str) -> Result<()> {
    std::fs::write(path, text).map_err(|e| anyhow!("{}: {e}", path.display()))
}

/// The run options of a plain `spacehil run`.
fn default_run_options() -> super::node::RunOptions {
    use clap::Parser;
    #[derive(clap::Parser)]
    struct Defaults {
        #[command(flatten)]
        opts: super::node::RunOptions,
    }
    Defaults::parse_from(["defaults"]).opts
}
