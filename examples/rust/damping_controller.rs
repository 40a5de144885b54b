//! A foreign flight software in Rust that depends only on `spacehil-bridge` and
//! `spacehil-interface`: it answers the plant's Hello and commands joint damping `tau = -c q_dot` until the plant ends the run.
//!
//! ```sh
//! cargo build --release -p spacehil --example damping_controller
//! spacehil run config/scenarios/motion_sync.toml --gnc-cmd "target/release/examples/damping_controller"
//! ```
//! Damping alone does not track the capture point: the run completes and FAILs Eq. 7.
//! The run id comes in `SPACEHIL_RUN_ID` (or as the first argument).

use std::process::ExitCode;
use std::time::Duration;

use spacehil_bridge::auth::RunSecret;
use spacehil_bridge::ipc::WaitPolicy;
use spacehil_bridge::ports::IpcGncPort;
use spacehil_interface::{Command, Hello, Measurement};
use spacehil_interface::{Controller, Refusal};

struct Damping {
    c: f64,
}

impl Controller for Damping {
    fn on_hello(&mut self, hello: &Hello) -> Result<(), Refusal> {
        eprintln!(
            "damping controller: {} joints, control period {} ns",
            hello.header.n, hello.control_period_ns
        );
        Ok(())
    }

    fn on_measurement(&mut self, m: &Measurement, cmd: &mut Command) {
        for i in 0..m.header.n as usize {
            cmd.joint_effort[i] = -self.c * m.joint_rate[i];
        }
    }
}

fn main() -> ExitCode {
    let run_id = std::env::var("SPACEHIL_RUN_ID")
        .ok()
        .or_else(|| std::env::args().nth(1));
    let Some(run_id) = run_id else {
        eprintln!("error: damping controller: no run id (set SPACEHIL_RUN_ID or pass it)");
        return ExitCode::FAILURE;
    };
    // The launcher hands a run's secret to the controllers it starts.
    let secret = match RunSecret::from_env() {
        Ok(s) => s,
        Err(e) => {
            eprintln!("error: damping controller: {e}");
            return ExitCode::FAILURE;
        }
    };
    let result = IpcGncPort::new(&run_id, WaitPolicy::default(), secret)
        .and_then(|mut port| port.serve(&mut Damping { c: 0.5 }, Duration::from_secs(10)));
    match result {
        Ok(outcome) => {
            eprintln!("damping controller: {} commands sent", outcome.ticks);
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: damping controller: {e}");
            ExitCode::FAILURE
        }
    }
}
