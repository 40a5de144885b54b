//! The `spacehil` command line: a thin dispatcher over the crates.

use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};

mod commands;

/// spacehil: a HIL-style simulator for space manipulators in in-orbit servicing.
#[derive(Parser)]
#[command(name = "spacehil", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Print a robot's kinematic tree: links, joints, types, axes, masses, joint order.
    Model {
        /// URDF file of the robot.
        urdf: PathBuf,
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Evaluate kinematics and dynamics at one state and print them as JSON.
    ///
    /// The state file is a JSON object with `R0` (3x3, base frame B -> inertial I, row-major)
    /// or `quat_wxyz`, `r0` (base CoM in I), `qm`, `u0` = [omega_B; r0_dot_I], `um`, and
    /// optionally `tau` = [n_B; f_I; taum] and `udot_id` (both zero when absent), arrays in
    /// the joint order `spacehil model` prints.
    Dynamics {
        /// URDF file of the robot.
        urdf: PathBuf,
        /// JSON state file.
        #[arg(long)]
        state: PathBuf,
        /// Also print the Jacobian of this link's URDF frame origin (repeatable).
        #[arg(long = "link", value_name = "NAME")]
        links: Vec<String>,
    },
    /// Run a scenario: plant and flight software (with --log, a recorder too) as processes
    /// over iceoryx2, or in one process.
    ///
    /// Prints progress and a summary; exits 0 when the run completed, non-zero with the
    /// reason when it did not. `--gnc-cmd` runs another controller in place of ours: it is
    /// run with `sh -c`, `{run_id}` and `{scenario}` in it are replaced, and the
    /// environment carries SPACEHIL_RUN_ID, SPACEHIL_SCENARIO and SPACEHIL_RUN_SECRET (the
    /// run's secret, 32 hex digits: only a participant holding it may join; the SDK reads
    /// it from there). It may start when it likes (see --startup-timeout-s); its stdout and
    /// stderr are kept (see --gnc-output), its response times reported, and --junit writes
    /// the verdict for CI.
    Run(Box<RunArgs>),
    /// A Monte Carlo campaign of a scenario: dispersed runs in parallel, success rate,
    /// per-run CSV, plots (Fig. 4 of the paper, Design of a versatile space manipulator functional engineering simulator for IOS, and settle times) and a report.
    ///
    /// The scenario's [montecarlo] table says what varies (see README). `--shard i/N` runs a
    /// deterministic subset, `spacehil montecarlo merge DIR... --out DIR` combines shards.
    #[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
    Montecarlo {
        #[command(subcommand)]
        sub: Option<commands::montecarlo::McCommand>,
        #[command(flatten)]
        args: commands::montecarlo::McArgs,
    },
    /// The recorder side of a run, as a process (normally started by `spacehil run --log`):
    /// joins the handshake and writes every sample to MCAP.
    Recorder {
        #[command(flatten)]
        args: commands::log::RecorderArgs,
    },
    /// Inspect or export an MCAP log.
    Log {
        #[command(subcommand)]
        what: LogCommand,
    },
    /// Re-run one side of a logged run and compare it with the log, field by field.
    Replay {
        #[command(subcommand)]
        what: ReplayCommand,
    },
    /// The plant side of a run, as a process (normally started by `spacehil run`).
    Plant {
        /// Scenario TOML file.
        #[arg(long)]
        scenario: PathBuf,
        /// Run id: the flight software and the recorder join the same one.
        #[arg(long)]
        run_id: String,
        #[command(flatten)]
        opts: commands::node::RunOptions,
        /// Print `progress K N` and `summary {json}` lines on stdout.
        #[arg(long)]
        progress: bool,
    },
    /// The flight-software side of a run, as a process: navigation, motion-synchronization
    /// guidance and computed-torque control (the scenario's [gnc] table).
    Gnc {
        /// Scenario TOML file (its [gnc] table and robot).
        #[arg(long)]
        scenario: PathBuf,
        /// Run id of the plant to join.
        #[arg(long)]
        run_id: String,
        #[command(flatten)]
        opts: commands::node::RunOptions,
        /// Answer every measurement with a zero command at once (for transport benchmarks).
        #[arg(long)]
        echo: bool,
        /// Fly against a bench on another host: start `spacehil gateway --connect` to it
        /// first (tcp/BENCH:PORT, the bench's `spacehil run --remote-gnc`), and wait up to
        /// 120 s (or --startup-timeout-s, if longer) for its plant.
        #[arg(long, value_name = "tcp/BENCH:PORT")]
        connect: Option<String>,
    },
    /// Carry a run between two hosts over Zenoh (the `spacehil-gateway` binary: build it
    /// with `cargo build --release -p spacehil-gateway`). On the flight host: `spacehil
    /// gateway --connect tcp/BENCH:PORT --run-id ID`, then start the flight software with
    /// that run id; `spacehil gateway --help` lists every option.
    #[command(disable_help_flag = true)]
    Gateway {
        /// The gateway's arguments (`--connect tcp/BENCH:PORT --run-id ID`, `--help`).
        #[arg(
            trailing_var_arg = true,
            allow_hyphen_values = true,
            value_name = "ARGS"
        )]
        args: Vec<String>,
    },
    /// Test a flight-software binary before trusting a HIL result with it: handshake and
    /// version refusal, End handling, determinism, replay of its own log, the final
    /// measurement, response time and realtime deadlines, a NaN and a late measurement.
    /// PASS/FAIL per check with the reason; exits non-zero on any FAIL.
    Conformance(commands::conformance::ConformanceArgs),
    /// Validate a scenario (and its robot) and print what it sets up.
    Check {
        /// Scenario TOML file.
        scenario: PathBuf,
    },
    /// Benchmarks.
    Bench {
        #[command(subcommand)]
        what: BenchCommand,
    },
}

#[derive(Subcommand)]
enum LogCommand {
    /// Channels, message counts, duration, run metadata and the run's pass/fail summary;
    /// a truncated log (a killed recorder) is read up to its last flushed chunk.
    Info {
        /// MCAP file.
        file: PathBuf,
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
    /// Plot the run's true end-effector errors (axial, normal, attitude) against time with
    /// the thresholds, as PNG and SVG.
    Plot {
        /// MCAP file.
        file: PathBuf,
        /// Folder for errors.png and errors.svg (default: <log>_plots next to the log).
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Export one interface topic as CSV (one row per message, one column per number).
    Export {
        /// MCAP file.
        file: PathBuf,
        /// Topic: /measurement, /truth, /command, /telemetry, /event, /end or /hello.
        #[arg(long)]
        topic: String,
        /// CSV output (the only format; the flag states it).
        #[arg(long)]
        csv: bool,
        /// Write to this file instead of stdout.
        #[arg(short, long)]
        output: Option<PathBuf>,
    },
}

#[derive(Subcommand)]
enum ReplayCommand {
    /// Feed the logged Hello and Measurements to a flight-software process tick by tick and
    /// compare its commands with the logged ones; exits non-zero if any differ.
    ///
    /// Without --gnc-cmd it runs `spacehil gnc` on the log's own scenario and robot files.
    /// In CMD, `{run_id}` and `{scenario}` (the log's scenario, extracted) are replaced; the
    /// environment carries SPACEHIL_RUN_ID, SPACEHIL_SCENARIO and SPACEHIL_RUN_SECRET (the
    /// replay's secret, which the flight software must answer with, as in a run).
    Gnc {
        /// MCAP file of the run.
        file: PathBuf,
        /// Flight software to replay against (default: `spacehil gnc`).
        #[arg(long, value_name = "CMD")]
        gnc_cmd: Option<String>,
        /// Largest difference that still counts as equal (default 0: bit for bit).
        #[arg(long, default_value_t = 0.0)]
        tolerance: f64,
        /// Longest wait for a command [ms].
        #[arg(long, default_value_t = 5000)]
        peer_timeout_ms: u64,
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
    /// Re-run the plant from the logged scenario and seed with the logged commands, and
    /// check that every Truth and Measurement matches the log bit for bit.
    Plant {
        /// MCAP file of the run.
        file: PathBuf,
        /// Largest difference that still counts as equal (default 0: bit for bit).
        #[arg(long, default_value_t = 0.0)]
        tolerance: f64,
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
}

#[derive(Subcommand)]
enum BenchCommand {
    /// Nanoseconds per call of forward dynamics, inverse dynamics, H and C u.
    Dynamics {
        /// URDF file of the robot.
        urdf: PathBuf,
        /// Print JSON (`fd_ns`, `id_ns`, `h_ns`, `cu_ns`) instead of text.
        #[arg(long)]
        json: bool,
        /// Number of timed repeats (the median is reported).
        #[arg(long, default_value_t = 15)]
        repeats: usize,
    },
    /// Round trip per tick of the bare transport (Measurement out, Command back) to a
    /// `spacehil gnc` process over iceoryx2, next to the in-process transport.
    Bridge {
        /// Scenario TOML file (sets the robot for the PD-hold peer).
        scenario: PathBuf,
        /// Round trips to time.
        #[arg(long, default_value_t = 20_000)]
        ticks: u64,
        /// Print JSON.
        #[arg(long)]
        json: bool,
        /// Busy-wait budget before blocking [us].
        #[arg(long, default_value_t = 50)]
        spin_us: u64,
    },
    /// Throughput of the recorder's write path (messages/s, MB/s) on a real run's messages.
    Recorder {
        /// Scenario TOML file.
        scenario: PathBuf,
        /// Print JSON.
        #[arg(long)]
        json: bool,
        /// Number of timed repeats (the median is reported).
        #[arg(long, default_value_t = 3)]
        repeats: usize,
    },
    /// Plant step cost with contact touching, apart, and without a contact model, in
    /// closed loop on a scenario with `[contact]` (default: the capture scenario).
    Contact {
        /// Scenario TOML file with a `[contact]` table.
        #[arg(default_value = "config/scenarios/capture_contact.toml")]
        scenario: PathBuf,
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Nanoseconds per plant step (RK4, servicer + target + orbit) of a scenario.
    Plant {
        /// Scenario TOML file.
        scenario: PathBuf,
        /// Print JSON (`step_ns`, `control_period_ns_wall`) instead of text.
        #[arg(long)]
        json: bool,
        /// Number of timed repeats (the median is reported).
        #[arg(long, default_value_t = 15)]
        repeats: usize,
    },
}

/// The arguments of `spacehil run`.
#[derive(Debug, clap::Args)]
struct RunArgs {
    /// Scenario TOML file (not with --from-mc).
    #[arg(required_unless_present = "from_mc")]
    scenario: Option<PathBuf>,
    /// Re-run run K of the Monte Carlo campaign in DIR exactly (with --index K).
    #[arg(
        long,
        value_name = "DIR",
        requires = "index",
        conflicts_with = "scenario"
    )]
    from_mc: Option<PathBuf>,
    /// The run of --from-mc.
    #[arg(long, value_name = "K", requires = "from_mc")]
    index: Option<u64>,
    #[command(flatten)]
    opts: commands::node::RunOptions,
    /// Run id (default: a fresh one); services are named spacehil/<run_id>/<topic>.
    #[arg(long)]
    run_id: Option<String>,
    /// Plant and flight software in this process, messages by function call.
    #[arg(long)]
    in_process: bool,
    /// Flight software to run instead of `spacehil gnc`.
    #[arg(long, value_name = "CMD")]
    gnc_cmd: Option<String>,
    /// Fly against flight software on another host: start no local flight software, listen
    /// on this endpoint (tcp/ADDR:PORT; the gateway carries the run over Zenoh) and print
    /// the command to start there.
    #[arg(long, value_name = "tcp/ADDR:PORT", conflicts_with_all = ["gnc_cmd", "in_process"])]
    remote_gnc: Option<String>,
    /// With --remote-gnc: how long to wait for the flight host to join [s].
    #[arg(long, default_value_t = commands::gateway::REMOTE_WAIT_S, requires = "remote_gnc")]
    remote_wait_s: u64,
    #[command(flatten)]
    log: commands::run::LogArgs,
}

/// `spacehil run`: a scenario, or (`--from-mc DIR --index K`) run K of a campaign again,
/// checked against the campaign's record of it.
fn run_or_rerun(args: RunArgs) -> anyhow::Result<()> {
    let RunArgs {
        scenario,
        from_mc,
        index,
        mut opts,
        run_id,
        in_process,
        gnc_cmd,
        remote_gnc,
        remote_wait_s,
        mut log,
    } = args;
    let mut scratch_summary = None;
    if from_mc.is_some() && log.summary_json.is_none() {
        let p = std::env::temp_dir().join(format!("spacehil-from-mc-{}.json", std::process::id()));
        log.summary_json = Some(p.clone());
        scratch_summary = Some(p);
    }
    let scenario = match (&from_mc, index) {
        (Some(dir), Some(k)) => {
            let (s, overrides, duration) = spacehil_campaign::from_mc(dir, k)?;
            if opts.overrides.is_some() {
                return Err(anyhow::anyhow!(
                    "--from-mc sets the overrides: drop --overrides"
                ));
            }
            opts.overrides = Some(overrides);
            opts.duration = opts.duration.or(duration);
            if log.log_run_id.is_none() {
                let c = spacehil_campaign::read_json(&dir.join("campaign.json"))?;
                let seed = c["seed"].as_u64().unwrap_or(0);
                log.log_run_id = Some(spacehil_campaign::log_run_id(&s, seed, k));
            }
            s
        }
        _ => scenario.expect("clap requires a scenario without --from-mc"),
    };
    let remote = remote_gnc.map(|endpoint| commands::run::Remote {
        endpoint,
        wait: std::time::Duration::from_secs(remote_wait_s),
    });
    let ran = commands::run::run(&scenario, &opts, run_id, in_process, gnc_cmd, remote, &log);
    let checked = match (&from_mc, index, &log.summary_json) {
        (Some(dir), Some(k), Some(p)) if ran.is_ok() => {
            spacehil_campaign::check_rerun(dir, k, p).map(|line| println!("{line}"))
        }
        _ => Ok(()),
    };
    if let Some(p) = scratch_summary {
        let _ = std::fs::remove_file(p);
    }
    ran.and(checked.map_err(anyhow::Error::from))
}

fn main() -> ExitCode {
    // Output into a closed pipe (`spacehil log info F | head -1`) ends the process quietly,
    // as it does for any Unix tool, instead of a panic in println!.
    // SAFETY: setting a signal's disposition to its default before any thread starts.
    unsafe { libc::signal(libc::SIGPIPE, libc::SIG_DFL) };
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Model { urdf, json } => commands::model::run(&urdf, json),
        Command::Dynamics { urdf, state, links } => commands::dynamics::run(&urdf, &state, &links),
        Command::Bench {
            what:
                BenchCommand::Dynamics {
                    urdf,
                    json,
                    repeats,
                },
        } => commands::bench::dynamics(&urdf, json, repeats),
        Command::Check { scenario } => commands::check::run(&scenario),
        Command::Conformance(args) => commands::conformance::run(&args),
        Command::Run(args) => run_or_rerun(*args),
        Command::Montecarlo { sub, args } => commands::montecarlo::run(&args, &sub),
        Command::Replay {
            what:
                ReplayCommand::Gnc {
                    file,
                    gnc_cmd,
                    tolerance,
                    peer_timeout_ms,
                    json,
                },
        } => commands::replay::gnc(&file, gnc_cmd.as_deref(), tolerance, peer_timeout_ms, json),
        Command::Replay {
            what:
                ReplayCommand::Plant {
                    file,
                    tolerance,
                    json,
                },
        } => commands::replay::plant(&file, tolerance, json),
        Command::Bench {
            what:
                BenchCommand::Recorder {
                    scenario,
                    json,
                    repeats,
                },
        } => commands::bench::recorder(&scenario, json, repeats),
        Command::Recorder { args } => commands::log::recorder(&args),
        Command::Log {
            what: LogCommand::Info { file, json },
        } => commands::log::info(&file, json),
        Command::Log {
            what: LogCommand::Plot { file, out },
        } => commands::log::plot(&file, out.as_deref()),
        Command::Log {
            what:
                LogCommand::Export {
                    file,
                    topic,
                    csv: _,
                    output,
                },
        } => commands::log::export(&file, &topic, output.as_deref()),
        Command::Plant {
            scenario,
            run_id,
            opts,
            progress,
        } => commands::node::plant(&scenario, &run_id, &opts, progress),
        Command::Gnc {
            scenario,
            run_id,
            opts,
            echo,
            connect,
        } => commands::node::gnc(&scenario, &run_id, &opts, echo, connect.as_deref()),
        Command::Gateway { args } => commands::gateway::exec(&args),
        Command::Bench {
            what:
                BenchCommand::Plant {
                    scenario,
                    json,
                    repeats,
                },
        } => commands::bench::plant(&scenario, json, repeats),
        Command::Bench {
            what: BenchCommand::Contact { scenario, json },
        } => commands::bench::contact(&scenario, json),
        Command::Bench {
            what:
                BenchCommand::Bridge {
                    scenario,
                    ticks,
                    json,
                    spin_us,
                },
        } => commands::bench::bridge(&scenario, ticks, json, spin_us),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            let _ = writeln!(std::io::stderr(), "error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
