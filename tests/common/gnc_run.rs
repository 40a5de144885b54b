//! In-process closed-loop runs of the shipped scenario with edits.
#![allow(dead_code)]

use std::path::PathBuf;

use spacehil_bridge::ports::InProcessPort;
use spacehil_config::Scenario;
use spacehil_gnc::Gnc;
use spacehil_mission::RunSummary;
use spacehil_plant::Plant;
use spacehil_runtime::lockstep::{run_node, BadCommandPolicy, NodeOptions};
use spacehil_testkit::Edit;

pub fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

pub fn scenario(tag: &str, edit: &dyn Fn(String) -> String) -> Scenario {
    let text = std::fs::read_to_string(repo().join("config/scenarios/motion_sync.toml")).unwrap();
    let text = edit(text).edit(
        "robot = \"../robots/servicer.urdf\"",
        &format!(
            "robot = \"{}\"",
            repo().join("config/robots/servicer.urdf").display()
        ),
    );
    let dir = std::env::temp_dir().join(format!("spacehil-gnc-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("scenario.toml");
    std::fs::write(&path, text).unwrap();
    Scenario::from_file(&path).unwrap_or_else(|e| panic!("{e}"))
}

/// Runs a scenario in-process; returns the summary and the GNC (for its counters).
pub fn run(s: &Scenario) -> (RunSummary, Gnc) {
    let mut plant = Plant::new(s).unwrap();
    let gnc = Gnc::new(s).unwrap();
    let mut port = InProcessPort::new(gnc, "test");
    let opts = NodeOptions {
        run_id: "test".into(),
        ticks: s.control_ticks(),
        realtime: false,
        command_latency_ticks: 0,
        on_bad_command: BadCommandPolicy::Abort,
        require_recorder: false,
        startup_timeout: std::time::Duration::from_secs(1),
        stall_timeout: std::time::Duration::from_secs(1),
    };
    let summary = run_node(&mut plant, s, &mut port, &opts, &mut |_, _| {})
        .unwrap_or_else(|e| panic!("{}", e.error));
    (summary, port.controller)
}

pub use spacehil_testkit::allocations;

#[global_allocator]
static GLOBAL: spacehil_testkit::Counting = spacehil_testkit::Counting;
