//! Logged runs with the real recorder process: the log holds every byte of the tick
//! streams, two runs give identical files, killed participants leave readable logs,
//! `log info` / `log export` read complete and truncated files, and replay catches a
//! changed controller.

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use spacehil_interface::{
    digest_message, name_str, Command as Cmd, End, EndReason, Measurement, Telemetry, Truth,
    DIGEST_START,
};
use spacehil_recorder::Log;
use spacehil_testkit::cli::{shipped, text};

spacehil_testkit::cli_harness!();

fn scenario() -> PathBuf {
    shipped("motion_sync")
}

fn scratch(tag: &str) -> PathBuf {
    spacehil_testkit::cli::scratch(&format!("log-{tag}"))
}

fn logged_run(path: &Path, seed: &str, duration: &str) -> std::process::Output {
    let sc = scenario();
    let out = run(&[
        "run",
        sc.to_str().unwrap(),
        "--duration",
        duration,
        "--seed",
        seed,
        "--log",
        path.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", text(&out));
    out
}

fn printed_digest(out: &std::process::Output) -> String {
    String::from_utf8_lossy(&out.stdout)
        .lines()
        .find_map(|l| l.trim().strip_prefix("stream digest ").map(String::from))
        .expect("a digest")
}

#[test]
fn a_logged_run_holds_every_sample_and_two_runs_give_identical_files() {
    let d = scratch("same");
    let (a, b) = (d.join("a.mcap"), d.join("b.mcap"));
    let out = logged_run(&a, "7", "3");
    logged_run(&b, "7", "3");
    let (ba, bb) = (std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
    assert!(ba == bb, "same seed: byte-identical logs");
    let inproc = d.join("inproc.mcap");
    let sc = scenario();
    let o = run(&[
        "run",
        sc.to_str().unwrap(),
        "--duration",
        "3",
        "--seed",
        "7",
        "--in-process",
        "--log",
        inproc.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(
        std::fs::read(&inproc).unwrap() == ba,
        "in-process (recorder thread) and three processes give the same log"
    );
    let c = d.join("c.mcap");
    logged_run(&c, "8", "3");
    assert_ne!(ba, std::fs::read(&c).unwrap(), "another seed, another log");

    let log = Log::read(&a).unwrap();
    assert!(log.truncated.is_none());
    let m: Vec<Measurement> = log.decoded("/measurement").unwrap();
    let t: Vec<Truth> = log.decoded("/truth").unwrap();
    let cmds: Vec<Cmd> = log.decoded("/command").unwrap();
    let tel: Vec<Telemetry> = log.decoded("/telemetry").unwrap();
    let ends: Vec<End> = log.decoded("/end").unwrap();
    assert_eq!(
        (m.len(), t.len(), cmds.len(), tel.len()),
        (301, 301, 300, 300)
    );
    assert_eq!(ends.len(), 1);
    assert_eq!(ends[0].reason, EndReason::Completed as u32);
    for (k, ((m, t), c)) in m.iter().zip(&t).zip(&cmds).enumerate() {
        assert_eq!(
            (m.header.tick, t.header.tick, c.header.tick),
            (k as u64, k as u64, k as u64)
        );
    }
    // The plant's digest of every Measurement, Truth and applied Command, recomputed
    // from the log: every byte of the tick streams is in the file.
    let mut h = DIGEST_START;
    for k in 0..300 {
        h = digest_message(h, &m[k]);
        h = digest_message(h, &t[k]);
        h = digest_message(h, &cmds[k]);
    }
    assert_eq!(format!("{h:016x}"), printed_digest(&out));
    // Log time is the scenario's epoch (2030-01-01T00:00:00Z) plus simulation time.
    let epoch = 1_893_456_000_000_000_000;
    assert_eq!(log.epoch_ns(), epoch);
    let truth_ch = log.channel("/truth").unwrap().id;
    let times: Vec<u64> = log
        .messages
        .iter()
        .filter(|x| x.channel == truth_ch)
        .map(|x| x.log_time_ns)
        .collect();
    assert_eq!(times[1], epoch + 10_000_000);
    assert_eq!(*times.last().unwrap(), epoch + 3_000_000_000);
    assert_eq!(log.sim_time_ns(times[1]), 10_000_000);
    // Metadata, attachments and summary.
    let run_md = log.run().unwrap();
    assert_eq!(run_md["seed"], "7");
    assert_eq!(run_md["run_id"], "motion_sync-seed7");
    assert_eq!(
        run_md["interface_version"],
        spacehil_interface::INTERFACE_VERSION.to_string()
    );
    assert!(log.attachment("motion_sync.toml").is_some());
    assert!(log.attachment("../robots/servicer.urdf").is_some());
    let s = log.summary().unwrap();
    assert_eq!(s["end_reason"], "completed");
    // The adaptive integrator's statistics: five events at the last tick, and the summary
    // metadata made of them.
    assert_eq!(s["integrator"], "Dormand-Prince 5(4)");
    let events: Vec<spacehil_interface::Event> = log.decoded("/event").unwrap();
    let stats: Vec<_> = events
        .iter()
        .filter(|e| e.kind == spacehil_interface::EventKind::IntegrationStats as u32)
        .collect();
    assert_eq!(stats.len(), 5);
    assert!(stats.iter().all(|e| e.header.tick == 300));
    let steps = stats[0].value as u64;
    assert!(steps >= 300, "one step a tick at least: {steps}");
    assert_eq!(s["integration_steps"], steps.to_string());
    assert_eq!(
        s["integration_rejected"],
        (stats[0].limit as u64).to_string()
    );
    assert_eq!(s["smallest_step_s"], stats[1].value.to_string());
    assert_eq!(s["ee_error_estimate_m"], stats[2].value.to_string());
    assert!(stats[2].value > 0.0 && stats[2].value < 1e-6);
    // One FrameTransforms per Truth, naming every link.
    let tf_ch = log.channel("/tf").unwrap().id;
    let first_tf = log.messages.iter().find(|x| x.channel == tf_ch).unwrap();
    let v: serde_json::Value = serde_json::from_slice(&first_tf.data).unwrap();
    let children: Vec<&str> = v["transforms"]
        .as_array()
        .unwrap()
        .iter()
        .map(|t| t["child_frame_id"].as_str().unwrap())
        .collect();
    for f in ["target", "capture", "ee_desired", "base_link", "ee_link"] {
        assert!(children.contains(&f), "{f} in {children:?}");
    }
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn replay_reproduces_the_controller_and_the_plant_and_catches_a_changed_gain() {
    let d = scratch("replay");
    let f = d.join("run.mcap");
    logged_run(&f, "5", "2");
    let f = f.to_str().unwrap();
    let same = run(&["replay", "gnc", f]);
    assert!(same.status.success(), "{}", text(&same));
    assert!(
        text(&same).contains("identical: 200 messages"),
        "{}",
        text(&same)
    );
    let plant = run(&["replay", "plant", f]);
    assert!(plant.status.success(), "{}", text(&plant));
    assert!(
        text(&plant).contains("identical: 402 messages"),
        "{}",
        text(&plant)
    );

    // The same flight software with one gain changed.
    let robot = Path::new(env!("CARGO_MANIFEST_DIR")).join("config/robots/servicer.urdf");
    let original = std::fs::read_to_string(scenario()).unwrap();
    assert!(original.contains("task_bandwidth_hz"));
    let changed: String = original
        .lines()
        .map(|l| {
            if l.trim_start().starts_with("robot = ") && !l.contains("gnc") {
                format!("robot = \"{}\"", robot.display())
            } else if l.trim_start().starts_with("task_bandwidth_hz") {
                "task_bandwidth_hz = 0.31".to_string()
            } else {
                l.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join("\n");
    let sc = d.join("changed.toml");
    std::fs::write(&sc, changed).unwrap();
    let cmd = format!(
        "{} gnc --scenario {} --run-id {{run_id}} --seed 5 --duration 2",
        exe(),
        sc.display()
    );
    // The tick the changed gain first acts at, found independently: a run of the changed
    // controller, whose commands part from the logged ones there.
    let other = d.join("changed.mcap");
    let o = run(&[
        "run",
        sc.to_str().unwrap(),
        "--duration",
        "2",
        "--seed",
        "5",
        "--log",
        other.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let a: Vec<Cmd> = Log::read(Path::new(f))
        .unwrap()
        .decoded("/command")
        .unwrap();
    let b: Vec<Cmd> = Log::read(&other).unwrap().decoded("/command").unwrap();
    let acts = a
        .iter()
        .zip(&b)
        .position(|(x, y)| x.joint_effort != y.joint_effort)
        .expect("the changed gain changes the commands");
    let diff = run(&["replay", "gnc", f, "--gnc-cmd", &cmd]);
    assert!(!diff.status.success(), "{}", text(&diff));
    let t = text(&diff);
    assert!(
        t.contains(&format!("first difference at tick {acts}\n")),
        "{acts}: {t}"
    );
    assert!(t.contains("joint_effort[0]"), "{t}");
    // A tolerance above every difference accepts it.
    let loose = run(&["replay", "gnc", f, "--gnc-cmd", &cmd, "--tolerance", "1e6"]);
    assert!(loose.status.success(), "{}", text(&loose));
    let _ = std::fs::remove_dir_all(&d);
}

/// Starts a long logged run; returns the launcher, its stderr lines, and the
/// (plant, gnc, recorder) pids.
#[allow(clippy::zombie_processes)] // the callers wait for (or kill) the launcher
fn start_logged(log: &Path, extra: &[&str]) -> (Child, mpsc::Receiver<String>, [u32; 3]) {
    let lockstep = !extra.contains(&"--realtime");
    let sc = scenario();
    let mut args = vec![
        "run",
        sc.to_str().unwrap(),
        "--duration",
        "3000",
        "--log",
        log.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    let mut child = Command::new(exe())
        .args(&args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let (tx, rx) = mpsc::channel();
    let stderr = child.stderr.take().unwrap();
    let stdout = child.stdout.take().unwrap();
    let tx2 = tx.clone();
    std::thread::spawn(move || {
        for l in BufReader::new(stderr).lines().map_while(Result::ok) {
            let _ = tx.send(l);
        }
    });
    std::thread::spawn(move || {
        for l in BufReader::new(stdout).lines().map_while(Result::ok) {
            let _ = tx2.send(l);
        }
    });
    let deadline = Instant::now() + Duration::from_secs(20);
    loop {
        let l = rx
            .recv_timeout(deadline - Instant::now())
            .expect("launcher prints the pids");
        if let Some(rest) = l.trim().strip_prefix("plant pid ") {
            let nums: Vec<u32> = rest
                .split(|c: char| !c.is_ascii_digit())
                .filter_map(|x| x.parse().ok())
                .collect();
            // Lockstep: once it ticks (every participant joined, the log created), so
            // that a fault hits a running run however slow the start (realtime's first
            // progress comes after 1% of the run).
            while lockstep
                && !rx
                    .recv_timeout(deadline - Instant::now())
                    .expect("the run starts ticking")
                    .contains("ticking; joined")
            {}
            return (child, rx, [nums[0], nums[1], nums[2]]);
        }
    }
}

fn kill9(pid: u32) {
    assert!(Command::new("kill")
        .args(["-9", &pid.to_string()])
        .status()
        .unwrap()
        .success());
}

fn wait_bounded(mut child: Child, rx: &mpsc::Receiver<String>, bound: Duration) -> (bool, String) {
    let start = Instant::now();
    loop {
        if let Some(s) = child.try_wait().unwrap() {
            std::thread::sleep(Duration::from_millis(50));
            let text: Vec<String> = rx.try_iter().collect();
            return (s.success(), text.join("\n"));
        }
        assert!(
            start.elapsed() < bound,
            "the run did not stop within {bound:?}"
        );
        std::thread::sleep(Duration::from_millis(10));
    }
}

#[test]
fn killing_the_recorder_of_a_realtime_run_stops_it_and_leaves_a_readable_log() {
    let d = scratch("killrec");
    let f = d.join("run.mcap");
    let (child, rx, [_, _, recorder]) = start_logged(&f, &["--realtime"]);
    // Once a second of it is flushed (the recorder flushes every simulated second),
    // however slow the start.
    let flushed_by = Instant::now() + Duration::from_secs(20);
    let flushed = || {
        Log::read(&f)
            .ok()
            .and_then(|l| l.decoded::<Truth>("/truth").ok())
            .map_or(0, |t| t.len())
    };
    while flushed() < 100 && Instant::now() < flushed_by {
        std::thread::sleep(Duration::from_millis(100));
    }
    std::thread::sleep(Duration::from_millis(300));
    kill9(recorder);
    let (ok, err) = wait_bounded(child, &rx, Duration::from_secs(5));
    assert!(!ok, "the run must fail without its recorder");
    assert!(
        err.contains(&format!("recorder (pid {recorder}")),
        "the error names the recorder: {err}"
    );
    let log = Log::read(&f).unwrap();
    assert!(log.truncated.is_some());
    let truths: Vec<Truth> = log.decoded("/truth").unwrap();
    assert!(
        truths.len() >= 100,
        "at least a flushed second: {}",
        truths.len()
    );
    for (k, t) in truths.iter().enumerate() {
        assert_eq!(t.header.tick, k as u64);
    }
    let info = run(&["log", "info", f.to_str().unwrap()]);
    assert!(info.status.success(), "{}", text(&info));
    assert!(text(&info).contains("TRUNCATED"), "{}", text(&info));
    let _ = std::fs::remove_dir_all(&d);
}

fn end_of(log: &Log) -> End {
    let ends: Vec<End> = log.decoded("/end").unwrap();
    assert_eq!(ends.len(), 1);
    ends[0]
}

#[test]
fn killing_the_plant_or_the_gnc_leaves_a_closed_log_that_says_why() {
    let d = scratch("killpeer");
    let f = d.join("plant.mcap");
    let (child, rx, [plant, _, _]) = start_logged(&f, &[]);
    std::thread::sleep(Duration::from_millis(700));
    kill9(plant);
    let (ok, _) = wait_bounded(child, &rx, Duration::from_secs(8));
    assert!(!ok);
    let log = Log::read(&f).unwrap();
    assert!(log.truncated.is_none(), "the recorder closed the log");
    let end = end_of(&log);
    assert_eq!(end.reason, EndReason::PeerLost as u32);
    // The launcher saw how it went and told the recorder.
    assert!(
        name_str(&end.text).contains(&format!("plant (pid {plant}) was killed by SIGKILL")),
        "{}",
        name_str(&end.text)
    );
    assert_eq!(log.summary().unwrap()["end_reason"], "peer lost");

    let f = d.join("gnc.mcap");
    let (child, rx, [_, gnc, _]) = start_logged(&f, &[]);
    std::thread::sleep(Duration::from_millis(700));
    kill9(gnc);
    let (ok, _) = wait_bounded(child, &rx, Duration::from_secs(8));
    assert!(!ok);
    let log = Log::read(&f).unwrap();
    assert!(log.truncated.is_none());
    let end = end_of(&log);
    assert_eq!(end.reason, EndReason::PeerLost as u32);
    assert!(
        name_str(&end.text).contains(&format!("gnc (pid {gnc}")),
        "{}",
        name_str(&end.text)
    );
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn log_info_and_export_read_complete_and_truncated_files() {
    let d = scratch("info");
    let f = d.join("run.mcap");
    logged_run(&f, "3", "4");
    let fs = f.to_str().unwrap();
    let info = run(&["log", "info", fs]);
    let t = text(&info);
    assert!(info.status.success(), "{t}");
    for want in [
        "complete",
        "/truth",
        "401",
        "foxglove.FrameTransforms",
        "motion_sync.toml",
        "Eq. 7",
    ] {
        assert!(t.contains(want), "{want} in {t}");
    }
    let j = run(&["log", "info", fs, "--json"]);
    let v: serde_json::Value = serde_json::from_slice(&j.stdout).unwrap();
    assert_eq!(v["complete"], true);
    assert_eq!(v["run"]["seed"], "3");

    // CSV: one row per Truth, values exactly as logged.
    let csv = d.join("truth.csv");
    let e = run(&[
        "log",
        "export",
        fs,
        "--topic",
        "/truth",
        "--csv",
        "-o",
        csv.to_str().unwrap(),
    ]);
    assert!(e.status.success(), "{}", text(&e));
    let body = std::fs::read_to_string(&csv).unwrap();
    let mut lines = body.lines();
    let head: Vec<&str> = lines.next().unwrap().split(',').collect();
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    let truths: Vec<Truth> = Log::read(&f).unwrap().decoded("/truth").unwrap();
    assert_eq!(rows.len(), truths.len());
    let col = |name: &str| {
        head.iter()
            .position(|h| *h == name)
            .unwrap_or_else(|| panic!("{name} in {head:?}"))
    };
    let (ax, j2) = (col("ee_error_axial_m"), col("joint_position[joint2]"));
    for (r, t) in rows.iter().zip(&truths) {
        assert_eq!(r.len(), head.len());
        assert_eq!(
            r[ax].parse::<f64>().unwrap().to_bits(),
            t.ee_error_axial_m.to_bits()
        );
        assert_eq!(
            r[j2].parse::<f64>().unwrap().to_bits(),
            t.joint_position[1].to_bits()
        );
    }

    // The errors as a picture.
    let plots = d.join("plots");
    let p = run(&["log", "plot", fs, "--out", plots.to_str().unwrap()]);
    assert!(p.status.success(), "{}", text(&p));
    assert_eq!(
        &std::fs::read(plots.join("errors.png")).unwrap()[..4],
        b"\x89PNG"
    );
    assert!(std::fs::read_to_string(plots.join("errors.svg"))
        .unwrap()
        .contains("<svg"));

    // A truncated copy: read up to its last whole chunk, with what was lost.
    let bytes = std::fs::read(&f).unwrap();
    let cut = d.join("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() * 6 / 10]).unwrap();
    let info = run(&["log", "info", cut.to_str().unwrap()]);
    let t = text(&info);
    assert!(info.status.success(), "{t}");
    assert!(
        t.contains("TRUNCATED") && t.contains("read up to t ="),
        "{t}"
    );
    let e = run(&[
        "log",
        "export",
        cut.to_str().unwrap(),
        "--topic",
        "/command",
        "--csv",
    ]);
    assert!(e.status.success(), "{}", text(&e));
    assert!(String::from_utf8_lossy(&e.stderr).contains("exported what was readable"));
    let n = String::from_utf8_lossy(&e.stdout).lines().count();
    assert!(n > 1 && n < 401, "{n} rows");

    // Bad input: clear errors.
    let junk = d.join("junk.mcap");
    std::fs::write(&junk, "not a log").unwrap();
    let bad = run(&["log", "info", junk.to_str().unwrap()]);
    assert!(!bad.status.success());
    assert!(text(&bad).contains("not an MCAP file"), "{}", text(&bad));
    let bad = run(&["log", "export", fs, "--topic", "/nope", "--csv"]);
    assert!(!bad.status.success());
    assert!(
        text(&bad).contains("no topic /nope") && text(&bad).contains("/truth"),
        "{}",
        text(&bad)
    );
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_flexible_run_logs_plots_and_exports_its_beam() {
    let d = scratch("flexlog");
    let f = d.join("flex.mcap");
    let fs = f.to_str().unwrap();
    let sc =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("config/scenarios/motion_sync_flexible.toml");
    let r = run(&[
        "run",
        sc.to_str().unwrap(),
        "--duration",
        "1",
        "--in-process",
        "--log",
        fs,
    ]);
    assert!(r.status.success(), "{}", text(&r));
    // The summary metadata carries the flexible peaks.
    let info = run(&["log", "info", fs]);
    assert!(
        text(&info).contains("flexible       end-effector offset from the rigid arm"),
        "{}",
        text(&info)
    );
    // The export is cut to the 24 elastic coordinates and the one flexible link.
    let csv = d.join("truth.csv");
    let e = run(&[
        "log",
        "export",
        fs,
        "--topic",
        "/truth",
        "--csv",
        "-o",
        csv.to_str().unwrap(),
    ]);
    assert!(e.status.success(), "{}", text(&e));
    let body = std::fs::read_to_string(&csv).unwrap();
    let head: Vec<&str> = body.lines().next().unwrap().split(',').collect();
    assert!(head.contains(&"elastic_position[23]") && !head.contains(&"elastic_position[24]"));
    assert!(
        head.contains(&"flex_tip_deflection_m[2]") && !head.contains(&"flex_tip_deflection_m[3]")
    );
    assert!(
        head.contains(&"flex_elastic_energy_j[0]") && !head.contains(&"flex_elastic_energy_j[1]")
    );
    // The plots include the beam's.
    let plots = d.join("plots");
    let p = run(&["log", "plot", fs, "--out", plots.to_str().unwrap()]);
    assert!(p.status.success(), "{}", text(&p));
    assert_eq!(
        &std::fs::read(plots.join("flex.png")).unwrap()[..4],
        b"\x89PNG"
    );
    assert!(std::fs::read_to_string(plots.join("flex.svg"))
        .unwrap()
        .contains("link4"));
}
