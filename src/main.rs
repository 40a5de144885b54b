//! The `spacehil` command line: a thin dispatcher over the crates.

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

fn main() -> ExitCode {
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
        Command::Bench {
            what:
                BenchCommand::Plant {
                    scenario,
                    json,
                    repeats,
                },
        } => commands::bench::plant(&scenario, json, repeats),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
