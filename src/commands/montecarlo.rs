//! `spacehil montecarlo`: the command line of a campaign (see the `spacehil_campaign`
//! crate), with a progress bar and the campaign's summary.

use std::path::PathBuf;

use anyhow::{anyhow, Result};
use spacehil_campaign::{self as campaign, Shard};
use spacehil_campaign::{Observer, Options};

use crate::commands::progress::Progress;

/// Options of a campaign.
#[derive(Clone, Debug, clap::Args)]
pub struct McArgs {
    /// Scenario TOML file; its [montecarlo] table says what varies.
    #[arg(required = true)]
    pub scenario: Option<PathBuf>,
    /// Runs in the campaign (default: montecarlo.runs of the scenario).
    #[arg(long)]
    pub runs: Option<u64>,
    /// Runs at a time (at least 1).
    #[arg(long, default_value_t = 1, value_parser = at_least_one)]
    pub jobs: usize,
    /// Campaign seed (default: montecarlo.seed, else run.seed of the scenario).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Campaign folder (created; must be empty or hold the same campaign, which then
    /// resumes: runs already done are kept, see --restart).
    #[arg(long, required = true)]
    pub out: Option<PathBuf>,
    /// Plant and GNC of every run in this process (threads), not as process groups.
    #[arg(long)]
    pub in_process: bool,
    /// Keep no MCAP log per run.
    #[arg(long)]
    pub no_logs: bool,
    /// Run only the runs k with k mod N = i (0-based), for a job array: `--shard i/N`.
    #[arg(long, value_name = "I/N")]
    pub shard: Option<String>,
    /// Override the scenario's duration [s].
    #[arg(long)]
    pub duration: Option<f64>,
    /// Run every run again, even those an earlier (interrupted) call of the same campaign
    /// finished in this folder.
    #[arg(long)]
    pub restart: bool,
    /// Write the campaign as JUnit XML for a CI system: a test case per run, with its
    /// seed and the scenario's [success] criteria as properties and a failure element when
    /// it failed or missed one (a run not done yet fails too). Written even when
    /// interrupted.
    #[arg(long, value_name = "FILE.xml")]
    pub junit: Option<PathBuf>,
}

/// A count that must be at least 1 (`--jobs 0` is a mistake, not "one").
fn at_least_one(text: &str) -> Result<usize, String> {
    match text.parse::<usize>() {
        Ok(0) => Err("must be at least 1".into()),
        Ok(n) => Ok(n),
        Err(e) => Err(format!("{e}: expected a whole number of at least 1")),
    }
}

/// `montecarlo merge`.
#[derive(Clone, Debug, clap::Subcommand)]
pub enum McCommand {
    /// Combine the shards of one campaign (folders written with --shard) into one folder
    /// with the outputs of the whole campaign.
    Merge {
        /// Shard folders.
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
        /// Folder for the merged campaign.
        #[arg(long)]
        out: PathBuf,
    },
}

/// The campaign's messages on stderr and its progress as a bar.
struct Terminal {
    bar: Progress,
}

impl Observer for Terminal {
    fn note(&mut self, line: &str) {
        eprintln!("{line}");
    }

    fn progress(&mut self, done: u64, total: u64, failed: u64) {
        if failed > 0 {
            self.bar.note = format!("  ({failed} failed)");
        }
        self.bar.update(done, total);
    }
}

impl McArgs {
    /// The campaign these arguments ask for.
    fn options(&self) -> Result<Options> {
        let scenario = self.scenario.clone().ok_or_else(|| {
            anyhow!("give a scenario: spacehil montecarlo <scenario.toml> --out DIR")
        })?;
        let out = self
            .out
            .clone()
            .ok_or_else(|| anyhow!("give the campaign folder with --out DIR"))?;
        Ok(Options {
            scenario,
            out,
            runs: self.runs,
            jobs: self.jobs,
            seed: self.seed,
            in_process: self.in_process,
            logs: !self.no_logs,
            shard: self.shard.as_deref().map(Shard::parse).transpose()?,
            duration: self.duration,
            restart: self.restart,
            exe: std::env::current_exe()?,
            // Ctrl-C (or a batch system's SIGTERM) stops the campaign cleanly.
            stop: spacehil_campaign::StopToken::on_signals(),
        })
    }
}

pub fn run(args: &McArgs, sub: &Option<McCommand>) -> Result<()> {
    if let Some(McCommand::Merge { dirs, out }) = sub {
        print!("{}", campaign::merge(dirs, out)?.text(out));
        return Ok(());
    }
    let options = args.options()?;
    if let Some(path) = &args.junit {
        super::output::check_output(
            "--junit",
            path,
            std::slice::from_ref(&options.scenario),
            true,
        )?;
    }
    let mut terminal = Terminal {
        bar: Progress::counting("run"),
    };
    let done = campaign::run(&options, &mut terminal)?;
    let dir = std::fs::canonicalize(&options.out)?;
    print!("{}", done.aggregate.text(&dir));
    if let Some(path) = &args.junit {
        let base = spacehil_config::Scenario::from_file(&options.scenario)?;
        let xml = campaign::results::campaign_junit(&dir, &base)?;
        std::fs::write(path, xml).map_err(|e| anyhow!("{}: {e}", path.display()))?;
        println!("  junit      {}", path.display());
    }
    let (wall, jobs, mode) = (done.wall_s, done.jobs, done.mode);
    if done.interrupted {
        return Err(anyhow!(
            "interrupted after {wall:.1} s: the outputs cover the runs done so far; the same command resumes the campaign in {}",
            dir.display()
        ));
    }
    println!(
        "  took {wall:.1} s: {:.1} runs per minute ({jobs} at a time, {mode})",
        done.runs_run as f64 / wall * 60.0
    );
    Ok(())
}
