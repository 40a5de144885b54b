//! Runs with real processes over real iceoryx2 shared memory: completion, determinism,
//! isolation of run ids, peers killed mid-run, interface mismatch, bad commands.

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use spacehil_bridge::ipc::{wait_until, Participant, WaitPolicy};
use spacehil_interface::{
    layout_hash, Command as Cmd, End, Header, Hello, Kind, Measurement, Ready, Role,
    INTERFACE_VERSION,
};
use spacehil_testkit::cli::{scratch, shipped, text, unique};

#[path = "run/capture.rs"]
mod capture;
#[path = "run/remote.rs"]
mod remote;

spacehil_testkit::cli_harness!();

fn scenario() -> PathBuf {
    shipped("motion_sync")
}

fn digest(out: &std::process::Output) -> String {
    let text = String::from_utf8_lossy(&out.stdout);
    text.lines()
        .find_map(|l| l.trim().strip_prefix("stream digest "))
        .unwrap_or_else(|| {
            panic!(
                "no digest in: {text}\n{}",
                String::from_utf8_lossy(&out.stderr)
            )
        })
        .to_string()
}

#[test]
fn runs_complete_and_same_seed_gives_the_same_stream() {
    let sc = scenario();
    let sc = sc.to_str().unwrap();
    let a = run(&["run", sc, "--duration", "2", "--seed", "3"]);
    assert!(a.status.success(), "{}", String::from_utf8_lossy(&a.stderr));
    let text = String::from_utf8_lossy(&a.stdout);
    assert!(
        text.contains(": completed") && text.contains("ticks      200/200"),
        "{text}"
    );
    let b = run(&["run", sc, "--duration", "2", "--seed", "3"]);
    let inproc = run(&["run", sc, "--duration", "2", "--seed", "3", "--in-process"]);
    let other = run(&["run", sc, "--duration", "2", "--seed", "4"]);
    assert_eq!(digest(&a), digest(&b), "same seed, same stream");
    assert_eq!(
        digest(&a),
        digest(&inproc),
        "two processes and one process give the same stream"
    );
    assert_ne!(digest(&a), digest(&other), "another seed, another stream");
}

#[test]
fn a_flexible_forearm_runs_deterministically_and_reports_its_deflection() {
    let sc =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("config/scenarios/motion_sync_flexible.toml");
    let sc = sc.to_str().unwrap();
    let dir = std::env::temp_dir().join(unique("flex"));
    std::fs::create_dir_all(&dir).unwrap();
    let json = dir.join("summary.json");
    let a = run(&[
        "run",
        sc,
        "--duration",
        "2",
        "--summary-json",
        json.to_str().unwrap(),
    ]);
    assert!(a.status.success(), "{}", String::from_utf8_lossy(&a.stderr));
    let text = String::from_utf8_lossy(&a.stdout);
    assert!(
        text.contains("flexible   link4: peak tip deflection"),
        "{text}"
    );
    assert!(
        text.contains("flexibility moved the end-effector"),
        "{text}"
    );
    let b = run(&["run", sc, "--duration", "2", "--in-process"]);
    assert_eq!(
        digest(&a),
        digest(&b),
        "processes and in-process give the same stream"
    );
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    assert_eq!(v["flex"][0]["link"], "link4");
    let offset = v["ee_flex_offset"]["peak_m"].as_f64().unwrap();
    let tip = v["flex"][0]["peak_tip_deflection_m"].as_f64().unwrap();
    // The arm is moving: the forearm bends, by a little (a stiff tube, slow motion).
    assert!(offset > 1e-7 && offset < 1e-3, "{offset}");
    assert!(tip > 1e-8 && tip < 1e-3, "{tip}");
    // The rigid default reports no flexible link.
    let rigid = dir.join("rigid.json");
    let r = run(&[
        "run",
        scenario().to_str().unwrap(),
        "--duration",
        "1",
        "--in-process",
        "--summary-json",
        rigid.to_str().unwrap(),
    ]);
    assert!(r.status.success());
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&rigid).unwrap()).unwrap();
    assert_eq!(v["flex"].as_array().unwrap().len(), 0);
    assert_eq!(v["ee_flex_offset"]["peak_m"].as_f64().unwrap(), 0.0);
    assert!(!String::from_utf8_lossy(&r.stdout).contains("flexib"));
}

#[test]
fn the_capture_contact_scenario_touches_the_handle_and_reports_it() {
    let sc = Path::new(env!("CARGO_MANIFEST_DIR")).join("config/scenarios/capture_contact.toml");
    let sc = sc.to_str().unwrap();
    let dir = std::env::temp_dir().join(unique("capture"));
    std::fs::create_dir_all(&dir).unwrap();
    // Close in sooner and faster than the shipped case, to keep the test short.
    let overrides = dir.join("overrides.json");
    std::fs::write(
        &overrides,
        r#"{"target.capture.approach.start_s": 14.0, "target.capture.approach.speed_m_s": 0.05}"#,
    )
    .unwrap();
    let json = dir.join("summary.json");
    let log = dir.join("capture.mcap");
    let args = |extra: &[&str]| {
        let mut a = vec![
            "run",
            sc,
            "--duration",
            "20",
            "--overrides",
            overrides.to_str().unwrap(),
        ];
        a.extend_from_slice(extra);
        a.iter().map(|s| s.to_string()).collect::<Vec<_>>()
    };
    let a = Command::new(exe())
        .args(args(&[
            "--summary-json",
            json.to_str().unwrap(),
            "--log",
            log.to_str().unwrap(),
        ]))
        .output()
        .unwrap();
    assert!(a.status.success(), "{}", String::from_utf8_lossy(&a.stderr));
    let text = String::from_utf8_lossy(&a.stdout);
    assert!(
        text.contains("contact    first at") && text.contains("ee_link / target"),
        "{text}"
    );
    assert!(
        text.contains("disturbance to the servicer: impulse"),
        "{text}"
    );
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    let c = &v["contact"];
    let first = c["first_contact_s"].as_f64().unwrap();
    assert!(
        first > 14.0 && first < 20.0,
        "touches after closing in: {first}"
    );
    assert!(c["begins"].as_u64().unwrap() >= 1);
    // The peak against the law (k = 1e6 N/m^1.5, exponent 1.5, e = 0.5): at the deepest
    // point the penetration rate is 0, so the force there is the elastic k d^1.5 alone and
    // the peak is at least that; the Hunt-Crossley damping, at most 1.5 (1 - e) times the
    // elastic force per unit of the rate over the impact speed, cannot make it an order of
    // magnitude more at a 5 cm/s approach. And no less than the mean force over the touch.
    let peak = c["peak_normal_force_n"].as_f64().unwrap();
    let tool = c["pairs"]
        .as_array()
        .unwrap()
        .iter()
        .find(|p| p["a"] == "ee_link")
        .unwrap();
    let elastic = 1e6 * tool["max_penetration_m"].as_f64().unwrap().powf(1.5);
    assert_eq!(
        tool["peak_normal_force_n"].as_f64(),
        Some(peak),
        "only the tool"
    );
    let mean = c["impulse_n_s"].as_f64().unwrap() / c["contact_s"].as_f64().unwrap();
    assert!(
        elastic <= peak && peak < 10.0 * elastic && mean <= peak,
        "peak {peak} N against the law's elastic force {elastic} N at the deepest point and the \
         mean {mean} N"
    );
    // What the servicer got, the target got: impulse = m_target * its speed (1000 kg).
    let impulse = c["impulse_n_s"].as_f64().unwrap();
    let speed = c["target_speed_m_s"].as_f64().unwrap();
    assert!(
        (impulse - 1000.0 * speed).abs() < 1e-3 * impulse,
        "{impulse} vs {}",
        1000.0 * speed
    );
    assert_eq!(
        v["success"], true,
        "still within Eq. 7 while pressing on the handle"
    );
    let pairs = c["pairs"].as_array().unwrap();
    assert!(pairs
        .iter()
        .any(|p| p["a"] == "ee_link" && p["begins"].as_u64().unwrap() >= 1));
    assert!(
        pairs
            .iter()
            .filter(|p| p["a"] != "ee_link")
            .all(|p| p["begins"] == 0),
        "only the tool touches"
    );
    let b = Command::new(exe())
        .args(args(&["--in-process"]))
        .output()
        .unwrap();
    assert_eq!(
        digest(&a),
        digest(&b),
        "processes and in-process give the same stream"
    );
    let info = run(&["log", "info", log.to_str().unwrap()]);
    let info = String::from_utf8_lossy(&info.stdout);
    assert!(info.contains("contact        first at "), "{info}");
    // The log's summary times contact from the events, at the plant's step, as the run's
    // summary does: the two agree on the first touch.
    let logged: serde_json::Value =
        serde_json::from_slice(&run(&["log", "info", log.to_str().unwrap(), "--json"]).stdout)
            .unwrap();
    let logged_first: f64 = logged["summary"]["first_contact_s"]
        .as_str()
        .and_then(|t| t.parse().ok())
        .unwrap();
    assert_eq!(
        logged_first, first,
        "the log and the run on the first contact"
    );
    let replay = run(&["replay", "plant", log.to_str().unwrap()]);
    let replayed = String::from_utf8_lossy(&replay.stdout);
    assert!(
        replay.status.success() && replayed.contains("identical"),
        "{replayed}"
    );
}

#[test]
fn parallel_runs_with_different_ids_do_not_interfere() {
    let sc = scenario();
    let sc = sc.to_str().unwrap();
    let reference = digest(&run(&[
        "run",
        sc,
        "--duration",
        "3",
        "--seed",
        "5",
        "--in-process",
    ]));
    let children: Vec<Child> = (0..2)
        .map(|i| {
            Command::new(exe())
                .args([
                    "run",
                    sc,
                    "--duration",
                    "3",
                    "--seed",
                    "5",
                    "--run-id",
                    &unique(&format!("par{i}")),
                ])
                .stdout(Stdio::piped())
                .stderr(Stdio::piped())
                .spawn()
                .unwrap()
        })
        .collect();
    for c in children {
        let out = c.wait_with_output().unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        assert_eq!(digest(&out), reference);
    }
}

/// Starts a long run; returns the launcher, its stderr lines, and the (plant, gnc) pids.
#[allow(clippy::zombie_processes)] // the callers wait for (or kill) the launcher
/// A long run, returned once its pids are known and (lockstep: its first progress is
/// every 1% of ticks, a while in realtime) it ticks.
fn start_long_run(tag: &str, extra: &[&str]) -> (Child, mpsc::Receiver<String>, u32, u32, String) {
    let lockstep = !extra.contains(&"--realtime");
    let sc = scenario();
    let id = unique(tag);
    let mut args = vec![
        "run",
        sc.to_str().unwrap(),
        "--duration",
        "3000",
        "--run-id",
        &id,
    ];
    args.extend_from_slice(extra);
    let mut child = Command::new(exe())
        .args(&args)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let (tx, rx) = mpsc::channel();
    let stderr = child.stderr.take().unwrap();
    std::thread::spawn(move || {
        for l in BufReader::new(stderr).lines().map_while(Result::ok) {
            let _ = tx.send(l);
        }
    });
    let deadline = Instant::now() + Duration::from_secs(20);
    loop {
        let l = rx
            .recv_timeout(deadline - Instant::now())
            .expect("launcher prints the pids");
        if let Some(rest) = l.trim().strip_prefix("plant pid ") {
            let mut it = rest.split(", gnc pid ");
            let plant = it.next().unwrap().parse().unwrap();
            let gnc = it.next().unwrap().parse().unwrap();
            // A fault after the start, while ticking (a kill in startup is another test).
            while lockstep
                && !rx
                    .recv_timeout(deadline - Instant::now())
                    .expect("the run starts ticking")
                    .contains("ticking; joined")
            {}
            return (child, rx, plant, gnc, id);
        }
    }
}

fn kill9(pid: u32) {
    let ok = Command::new("kill")
        .args(["-9", &pid.to_string()])
        .status()
        .unwrap()
        .success();
    assert!(ok);
}

/// Waits for the launcher to exit, at most `bound`; returns its status and stderr.
fn wait_bounded(
    mut child: Child,
    rx: &mpsc::Receiver<String>,
    bound: Duration,
) -> (std::process::ExitStatus, String, Duration) {
    let start = Instant::now();
    loop {
        if let Some(s) = child.try_wait().unwrap() {
            std::thread::sleep(Duration::from_millis(50));
            let text: Vec<String> = rx.try_iter().collect();
            return (s, text.join("\n"), start.elapsed());
        }
        if start.elapsed() > bound {
            let _ = child.kill();
            panic!("the run did not stop within {bound:?} after the peer died");
        }
        std::thread::sleep(Duration::from_millis(10));
    }
}

fn pseudo_random_ms(seed: u32) -> u64 {
    let t = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .subsec_nanos();
    200 + ((t ^ seed.wrapping_mul(2_654_435_761)) % 800) as u64
}

#[test]
fn killing_the_gnc_stops_the_run_and_names_it() {
    let (child, rx, _plant, gnc, _) = start_long_run("kg", &[]);
    std::thread::sleep(Duration::from_millis(pseudo_random_ms(gnc)));
    kill9(gnc);
    let (status, err, took) = wait_bounded(child, &rx, Duration::from_secs(5));
    assert!(!status.success());
    assert!(
        err.contains(&format!("peer gnc (pid {gnc}, last tick")) && err.contains("died"),
        "{err}"
    );
    eprintln!("gnc killed: run stopped after {took:?}");
}

#[test]
fn killing_the_plant_stops_the_run_and_names_it() {
    let (child, rx, plant, _gnc, id) = start_long_run("kp", &[]);
    std::thread::sleep(Duration::from_millis(pseudo_random_ms(plant)));
    kill9(plant);
    let (status, err, took) = wait_bounded(child, &rx, Duration::from_secs(5));
    assert!(!status.success());
    assert!(err.contains(&format!("plant (pid {plant})")), "{err}");
    eprintln!("plant killed: run stopped after {took:?}");
    // The killed plant's shared memory is reclaimed: the same run id works again.
    let again = run(&[
        "run",
        scenario().to_str().unwrap(),
        "--duration",
        "0.5",
        "--run-id",
        &id,
    ]);
    assert!(
        again.status.success(),
        "{}",
        String::from_utf8_lossy(&again.stderr)
    );
}

#[test]
fn killing_a_peer_of_a_realtime_run_stops_it() {
    let (child, rx, _plant, gnc, _) = start_long_run("rt", &["--realtime"]);
    std::thread::sleep(Duration::from_millis(500));
    kill9(gnc);
    let (status, err, _) = wait_bounded(child, &rx, Duration::from_secs(5));
    assert!(!status.success());
    assert!(err.contains(&format!("gnc (pid {gnc}")), "{err}");
}

/// What a misbehaving flight software does at one tick.
#[derive(Clone, Copy)]
enum Fault {
    Nan(u64),
    WrongTick(u64),
    WrongLength(u64),
    /// Answers this tick only after sleeping this long.
    Late(u64, Duration),
    /// Computes (spins on the CPU) this long before answering this tick.
    Busy(u64, Duration),
}

/// A hand-written flight software on the bridge API: answers Hello with `version`, then
/// sends zero commands, with NaN in joint 0 at tick `nan_at`.
fn fake_gnc(
    run_id: &str,
    version: u32,
    nan_at: Option<u64>,
) -> std::thread::JoinHandle<Result<(), String>> {
    fake_gnc_with(run_id, version, nan_at.map(Fault::Nan))
}

/// Like [`fake_gnc`], misbehaving as `fault` says.
fn fake_gnc_with(
    run_id: &str,
    version: u32,
    fault: Option<Fault>,
) -> std::thread::JoinHandle<Result<(), String>> {
    let run_id = run_id.to_string();
    std::thread::spawn(move || {
        let p = Participant::new("gnc", &run_id).map_err(|e| e.to_string())?;
        let hello_rx = p
            .receiver::<Hello>("hello", 1, 1)
            .map_err(|e| e.to_string())?;
        let ready_tx = p
            .sender::<Ready>("ready", 16, 0)
            .map_err(|e| e.to_string())?;
        let meas_rx = p
            .receiver::<Measurement>("measurement", 16, 0)
            .map_err(|e| e.to_string())?;
        let end_rx = p.receiver::<End>("end", 1, 1).map_err(|e| e.to_string())?;
        let cmd_tx = p
            .sender::<Cmd>("command", 16, 0)
            .map_err(|e| e.to_string())?;
        let policy = WaitPolicy::default();
        let hello = wait_until(
            &hello_rx,
            &policy,
            Instant::now() + Duration::from_secs(10),
            None,
            || hello_rx.try_recv(),
        )
        .map_err(|e| e.to_string())?
        .ok_or("no hello")?;
        let mut header = Header::new(Kind::Ready, &run_id, hello.header.n as usize, 0, 0);
        header.interface_version = version;
        ready_tx
            .send(&Ready {
                header,
                layout_hash: layout_hash(),
                role: Role::Gnc as u32,
                pid: std::process::id(),
                auth: 0,
            })
            .map_err(|e| e.to_string())?;
        let start = Instant::now();
        loop {
            if end_rx.try_recv().map_err(|e| e.to_string())?.is_some() {
                return Ok(());
            }
            let Some(m) = meas_rx.try_recv().map_err(|e| e.to_string())? else {
                if start.elapsed() > Duration::from_secs(30)
                    || !spacehil_bridge::ipc::pid_alive(hello.pid)
                {
                    return Err("the plant left without an End".into());
                }
                std::thread::sleep(Duration::from_micros(50));
                continue;
            };
            let mut c = Cmd::zero(m.header.tick, m.header.n as usize);
            c.header = Header::new(
                Kind::Command,
                &run_id,
                m.header.n as usize,
                m.header.tick,
                m.header.t_ns,
            );
            match fault {
                Some(Fault::Nan(k)) if k == m.header.tick => c.joint_effort[0] = f64::NAN,
                Some(Fault::WrongTick(k)) if k == m.header.tick => c.header.tick += 1,
                Some(Fault::WrongLength(k)) if k == m.header.tick => c.header.n -= 1,
                Some(Fault::Late(k, d)) if k == m.header.tick => std::thread::sleep(d),
                Some(Fault::Busy(k, d)) if k == m.header.tick => {
                    let t = Instant::now();
                    while t.elapsed() < d {
                        std::hint::spin_loop();
                    }
                }
                _ => {}
            }
            cmd_tx.send(&c).map_err(|e| e.to_string())?;
        }
    })
}

fn plant_alone(run_id: &str, extra: &[&str]) -> std::process::Output {
    let sc = scenario();
    let mut args = vec![
        "plant",
        "--scenario",
        sc.to_str().unwrap(),
        "--run-id",
        run_id,
        "--duration",
        "0.3",
        "--progress",
    ];
    args.extend_from_slice(extra);
    Command::new(exe())
        .args(&args)
        .env("SPACEHIL_REPORT_FAILURE", "1")
        .output()
        .unwrap()
}

/// The `(kind, role)` of the typed failure a participant reported on stderr.
fn typed_failure(out: &std::process::Output) -> (String, Option<String>) {
    let err = String::from_utf8_lossy(&out.stderr);
    let line = err
        .lines()
        .find_map(|l| l.strip_prefix("failure "))
        .unwrap_or_else(|| panic!("no failure line: {err}"));
    let v: serde_json::Value = serde_json::from_str(line).unwrap();
    (
        v["kind"].as_str().unwrap().to_string(),
        v["role"].as_str().map(str::to_string),
    )
}

/// The plant alone (with `extra` arguments) against a fake flight software that commits
/// `fault`; the fake's end awaited.
fn plant_against(tag: &str, fault: Fault, extra: &[&str]) -> std::process::Output {
    let id = unique(tag);
    let fake = fake_gnc_with(&id, INTERFACE_VERSION, Some(fault));
    let out = plant_alone(&id, extra);
    let _ = fake.join();
    out
}

fn succeeded(out: &std::process::Output) {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn a_peer_with_another_interface_version_is_refused() {
    let id = unique("ver");
    let fake = fake_gnc(&id, 99, None);
    let out = plant_alone(&id, &[]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains(&format!(
            "peer speaks interface version 99, this side speaks version {INTERFACE_VERSION}"
        )),
        "{err}"
    );
    assert_eq!(typed_failure(&out), ("mismatch".into(), None));
    drop(fake);
}

#[test]
fn a_nan_command_triggers_the_fault_policy() {
    let id = unique("nan");
    let fake = fake_gnc(&id, INTERFACE_VERSION, Some(5));
    let out = plant_alone(&id, &[]);
    assert!(!out.status.success(), "abort is the default");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("command rejected: joint_effort[0] is NaN at tick 5 (policy: abort)"),
        "{err}"
    );
    assert_eq!(
        typed_failure(&out),
        ("bad_command".into(), Some("gnc".into()))
    );
    let summary: serde_json::Value = serde_json::from_str(
        String::from_utf8_lossy(&out.stdout)
            .lines()
            .find_map(|l| l.strip_prefix("summary "))
            .unwrap(),
    )
    .unwrap();
    assert_eq!(
        summary["error"]["kind"], "bad_command",
        "the summary says it too"
    );
    let _ = fake.join();

    let id = unique("nanhold");
    let fake = fake_gnc(&id, INTERFACE_VERSION, Some(5));
    let out = plant_alone(&id, &["--on-bad-command", "hold-last"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    let summary: serde_json::Value = serde_json::from_str(
        text.lines()
            .find_map(|l| l.strip_prefix("summary "))
            .unwrap(),
    )
    .unwrap();
    assert_eq!(summary["rejected_commands"], 1);
    assert_eq!(summary["completed"], true);
    assert!(fake.join().unwrap().is_ok());
}

#[test]
fn a_plant_without_peer_says_who_is_missing() {
    let out = Command::new(exe())
        .args([
            "plant",
            "--scenario",
            scenario().to_str().unwrap(),
            "--run-id",
            &unique("alone"),
            "--duration",
            "0.1",
            "--startup-timeout-ms",
            "300",
        ])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("no gnc joined the run"), "{err}");
    assert!(
        !err.contains("failure {"),
        "the typed line is for a launcher only: {err}"
    );
}

#[test]
fn a_participant_that_starts_seconds_after_the_others_joins() {
    // Every participant reclaims, as it starts, what dead runs left; that once removed the
    // files of a live node 2 s after it began (its monitor token is read-write for life),
    // so a flight software 3 s late found the plant dead and never joined.
    let sc = scenario();
    let sc = sc.to_str().unwrap();
    let log = scratch("late").join("late.mcap");
    let gnc = format!(
        "sleep 3; exec {} gnc --scenario {{scenario}} --run-id {{run_id}}",
        exe()
    );
    let out = Command::new(exe())
        .args(["run", sc, "--duration", "1", "--gnc-cmd", &gnc, "--log"])
        .arg(&log)
        .output()
        .unwrap();
    succeeded(&out);
    assert!(text(&out).contains(": completed"), "{}", text(&out));
    // The other order: the flight software first, the plant 3 s later.
    let id = unique("lateplant");
    let gnc = Command::new(exe())
        .args(["gnc", "--scenario", sc, "--run-id", &id])
        .args(["--startup-timeout-ms", "20000"])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_secs(3));
    let plant = plant_alone(&id, &[]);
    let gnc = gnc.wait_with_output().unwrap();
    succeeded(&plant);
    succeeded(&gnc);
}

#[test]
fn a_realtime_run_reports_its_timing_in_the_summary_the_log_and_a_plot() {
    let dir = scratch("timing");
    let sc = scenario();
    let sc = sc.to_str().unwrap();
    let (log, json) = (dir.join("rt.mcap"), dir.join("rt.json"));
    let out = run(&[
        "run",
        sc,
        "--duration",
        "2",
        "--realtime",
        "--force",
        "--log",
        log.to_str().unwrap(),
        "--summary-json",
        json.to_str().unwrap(),
    ]);
    succeeded(&out);
    let said = text(&out);
    assert!(said.contains("  response   p50 "), "{said}");
    assert!(said.contains("  wake-up    late by p50 "), "{said}");
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let t = &v["timing"];
    assert_eq!(t["response"]["count"], 200, "{t}");
    assert_eq!(t["wake_late"]["count"], 200, "{t}");
    let (p50, p99, max) = (
        t["response"]["p50_us"].as_f64().unwrap(),
        t["response"]["p99_us"].as_f64().unwrap(),
        t["response"]["max_us"].as_f64().unwrap(),
    );
    assert!(0.0 < p50 && p50 <= p99 && p99 <= max, "{t}");
    // The log: every tick's timing on /timing, the quantiles in the summary metadata.
    let l = spacehil_recorder::Log::read(&log).unwrap();
    assert_eq!(l.on("/timing").count(), 200);
    let s = l.summary().unwrap();
    assert_eq!(s["response_ticks"], "200");
    assert!(s.contains_key("wake_late_p999_us"), "{s:?}");
    let info = run(&["log", "info", log.to_str().unwrap()]);
    assert!(
        text(&info).contains("response       p50 "),
        "{}",
        text(&info)
    );
    let plots = dir.join("plots");
    let plot = run(&[
        "log",
        "plot",
        log.to_str().unwrap(),
        "--out",
        plots.to_str().unwrap(),
    ]);
    succeeded(&plot);
    assert!(plots.join("timing.png").is_file());
    // A lockstep log keeps no timing (it is the same from run to run) unless asked.
    let lock = dir.join("lock.mcap");
    succeeded(&run(&[
        "run",
        sc,
        "--duration",
        "1",
        "--force",
        "--log",
        lock.to_str().unwrap(),
    ]));
    assert!(spacehil_recorder::Log::read(&lock)
        .unwrap()
        .channel("/timing")
        .is_none());
    succeeded(&run(&[
        "run",
        sc,
        "--duration",
        "1",
        "--force",
        "--log-timing",
        "--log",
        lock.to_str().unwrap(),
    ]));
    assert_eq!(
        spacehil_recorder::Log::read(&lock)
            .unwrap()
            .on("/timing")
            .count(),
        100
    );
}

#[test]
fn the_launcher_writes_why_a_run_failed_typed() {
    let dir = scratch("error_json");
    let error_json = dir.join("error.json");
    let run = |gnc_cmd: &str| {
        Command::new(exe())
            .args(["run", scenario().to_str().unwrap(), "--duration", "1"])
            .args(["--gnc-cmd", gnc_cmd, "--startup-timeout-ms", "1500"])
            .arg("--error-json")
            .arg(&error_json)
            .arg("--force")
            .output()
            .unwrap()
    };
    let typed = || -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(&error_json).unwrap()).unwrap()
    };
    // A flight software that says why it gives up: its own failure, its words.
    let out = run("echo 'flight: no star tracker' >&2; exit 3");
    assert!(!out.status.success());
    let v = typed();
    assert_eq!(
        (v["kind"].as_str(), v["role"].as_str()),
        (Some("failed"), Some("gnc")),
        "{v}"
    );
    assert!(
        v["message"]
            .as_str()
            .unwrap()
            .contains("flight: no star tracker"),
        "{v}"
    );
    // One killed by a signal nobody in the run sent: the machine's (a campaign retries it).
    let out = run("kill -9 $$");
    assert!(!out.status.success());
    let v = typed();
    assert_eq!(
        (v["kind"].as_str(), v["role"].as_str()),
        (Some("killed"), Some("gnc")),
        "{v}"
    );
    // A run that completes leaves no file.
    let example = spacehil_testkit::profile_dir().join("examples/damping_controller");
    let out = run(example.to_str().unwrap());
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(!error_json.exists());
}

fn foreign_run(gnc_cmd: &str) -> std::process::Output {
    let out = Command::new(exe())
        .args([
            "run",
            scenario().to_str().unwrap(),
            "--duration",
            "1",
            "--gnc-cmd",
            gnc_cmd,
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{gnc_cmd}: {}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout).to_string();
    assert!(
        text.contains(": completed") && text.contains("0 rejected commands"),
        "{text}"
    );
    out
}

#[test]
fn a_rust_controller_built_on_the_bridge_alone_drives_the_plant() {
    // Built with the tests (`cargo test --all-targets` builds the examples): a test never
    // runs cargo itself.
    let example = spacehil_testkit::profile_dir().join("examples/damping_controller");
    assert!(
        example.exists(),
        "{} is not built: run the tests with --all-targets (scripts/test.sh does)",
        example.display()
    );
    foreign_run(example.to_str().unwrap());
}

#[test]
fn a_python_controller_with_ctypes_drives_the_plant() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let python = root.join(".venv/bin/python");
    let has_iceoryx2 = Command::new(&python)
        .args(["-c", "import iceoryx2"])
        .status()
        .is_ok_and(|s| s.success());
    if !has_iceoryx2 {
        assert!(
            std::env::var("CI").is_err(),
            "CI installs iceoryx2 in .venv (scripts/requirements.txt)"
        );
        eprintln!("skipped: no .venv with iceoryx2 (run scripts/test.sh once)");
        return;
    }
    let script = root.join("examples/python/raw_protocol_damping.py");
    foreign_run(&format!("{} {}", python.display(), script.display()));
}

#[test]
fn realtime_runs_are_paced_and_latency_shifts_commands() {
    let sc = scenario();
    let sc = sc.to_str().unwrap();
    let t0 = Instant::now();
    let rt = run(&["run", sc, "--duration", "0.5", "--realtime"]);
    assert!(
        rt.status.success(),
        "{}",
        String::from_utf8_lossy(&rt.stderr)
    );
    assert!(
        t0.elapsed() >= Duration::from_millis(500),
        "paced to the wall clock"
    );
    let text = String::from_utf8_lossy(&rt.stdout);
    assert!(text.contains("deadline misses"), "{text}");
    let base = digest(&run(&["run", sc, "--duration", "1", "--in-process"]));
    let late = run(&["run", sc, "--duration", "1", "--latency-ticks", "3"]);
    assert!(late.status.success());
    let late_in = run(&[
        "run",
        sc,
        "--duration",
        "1",
        "--latency-ticks",
        "3",
        "--in-process",
    ]);
    assert_ne!(digest(&late), base, "delayed commands change the run");
    assert_eq!(digest(&late), digest(&late_in), "and deterministically so");
}

/// A recorder stand-in: joins the handshake, then drains the lossless `rec/truth` topic,
/// sleeping `delay` per sample, and stops draining (but stays alive) after `stop_after`.
fn fake_recorder(
    run_id: &str,
    delay: Duration,
    stop_after: Option<usize>,
) -> std::thread::JoinHandle<usize> {
    use spacehil_interface::Truth;
    let run_id = run_id.to_string();
    std::thread::spawn(move || {
        let p = Participant::new("recorder", &run_id).unwrap();
        let hello_rx = p.receiver::<Hello>("hello", 1, 1).unwrap();
        let truth_rx = p
            .lossless_receiver::<Truth>("rec/truth", spacehil_bridge::ports::RECORDER_BUFFER)
            .unwrap();
        let end_rx = p
            .lossless_receiver::<End>("rec/end", spacehil_bridge::ports::RECORDER_BUFFER)
            .unwrap();
        let policy = WaitPolicy::default();
        let hello = wait_until(
            &hello_rx,
            &policy,
            Instant::now() + Duration::from_secs(10),
            None,
            || hello_rx.try_recv(),
        )
        .unwrap()
        .unwrap();
        // Lossless delivery reaches only connected receivers: connect before answering.
        truth_rx.connect().unwrap();
        end_rx.connect().unwrap();
        let ready_tx = p.sender::<Ready>("ready", 16, 0).unwrap();
        let header = Header::new(Kind::Ready, &run_id, hello.header.n as usize, 0, 0);
        ready_tx
            .send(&Ready {
                header,
                layout_hash: layout_hash(),
                role: Role::Recorder as u32,
                pid: std::process::id(),
                auth: 0,
            })
            .unwrap();
        let mut count = 0;
        let start = Instant::now();
        while start.elapsed() < Duration::from_secs(30) {
            if stop_after.is_some_and(|n| count >= n) {
                // Stay alive but stop draining until the plant gives up.
                while spacehil_bridge::ipc::pid_alive(hello.pid)
                    && start.elapsed() < Duration::from_secs(20)
                {
                    std::thread::sleep(Duration::from_millis(5));
                }
                return count;
            }
            if let Some(_t) = truth_rx.try_recv().unwrap() {
                count += 1;
                std::thread::sleep(delay);
                continue;
            }
            if end_rx.try_recv().unwrap().is_some() {
                while truth_rx.try_recv().unwrap().is_some() {
                    count += 1;
                }
                return count;
            }
            std::thread::sleep(Duration::from_micros(100));
        }
        count
    })
}

#[test]
fn a_slow_recorder_slows_the_run_and_loses_nothing() {
    let id = unique("slowrec");
    let gnc = fake_gnc(&id, INTERFACE_VERSION, None);
    let rec = fake_recorder(&id, Duration::from_millis(1), None);
    let t0 = Instant::now();
    let out = plant_alone(&id, &["--require-recorder"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let got = rec.join().unwrap();
    assert_eq!(got, 31, "every Truth of the 30 ticks, plus the final one");
    assert!(
        t0.elapsed() >= Duration::from_millis(31),
        "the recorder's pace set the run's"
    );
    assert!(gnc.join().unwrap().is_ok());
}

#[test]
fn a_recorder_that_stops_draining_stops_the_run() {
    let id = unique("stuckrec");
    let _gnc = fake_gnc(&id, INTERFACE_VERSION, None);
    let _rec = fake_recorder(&id, Duration::ZERO, Some(0));
    let sc = scenario();
    let out = Command::new(exe())
        .args([
            "plant",
            "--scenario",
            sc.to_str().unwrap(),
            "--run-id",
            &id,
            "--duration",
            "5",
        ])
        .args(["--require-recorder", "--recorder-timeout-ms", "300"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("recorder stopped draining") && err.contains("300 ms"),
        "{err}"
    );
}

#[test]
fn wrong_tick_and_wrong_length_commands_are_rejected() {
    for (fault, want) in [
        (Fault::WrongTick(4), "command for tick 5 at tick 4"),
        (
            Fault::WrongLength(2),
            "command for 6 joints; the robot has 7",
        ),
    ] {
        let out = plant_against("bad", fault, &[]);
        assert!(!out.status.success());
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            err.contains(want) && err.contains("(policy: abort)"),
            "{err}"
        );
    }
    succeeded(&plant_against(
        "badzero",
        Fault::WrongTick(4),
        &["--on-bad-command", "zero"],
    ));
}

#[test]
fn a_slow_flight_software_at_work_is_no_stall_in_lockstep() {
    // Silent 2.5 times the peer timeout, but using the CPU all along (a busy machine, a
    // heavy cycle): lockstep waits for it.
    succeeded(&plant_against(
        "busy",
        Fault::Busy(3, Duration::from_millis(2500)),
        &["--peer-timeout-ms", "1000"],
    ));
}

#[test]
fn a_silent_flight_software_that_sleeps_is_a_stall_in_lockstep_named_in_bounded_time() {
    // Alive but asleep, using no CPU: not at work, so a stall after the first look (one
    // bound for the baseline, one more), however busy the machine.
    // The fake in a process of its own: its pid's CPU time is the plant's sign of work,
    // and the other tests' fakes, threads of this process, keep polling.
    let id = unique("sleepy");
    let mut fake = Command::new(std::env::current_exe().unwrap())
        .args(["--ignored", "--exact", "sleeping_fake_flight_software"])
        .env("SPACEHIL_TEST_FAKE_RUN_ID", &id)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    // Named before the peer wakes (it would answer then, and the run complete).
    let out = plant_alone(&id, &["--peer-timeout-ms", "500"]);
    let _ = fake.kill();
    let _ = fake.wait();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("peer gnc"), "{err}");
    assert!(err.contains("stalled: no answer for"), "{err}");
}

/// Not a test of its own: the sleeping flight software of the test above, run by it as a
/// process (`SPACEHIL_TEST_FAKE_RUN_ID` names the run; without it, nothing to do).
#[test]
#[ignore]
fn sleeping_fake_flight_software() {
    if let Ok(id) = std::env::var("SPACEHIL_TEST_FAKE_RUN_ID") {
        let fake = fake_gnc_with(
            &id,
            INTERFACE_VERSION,
            Some(Fault::Late(3, Duration::from_secs(5))),
        );
        let _ = fake.join();
    }
}

#[test]
fn a_late_command_in_realtime_is_a_counted_deadline_miss() {
    let id = unique("late");
    let fake = fake_gnc_with(
        &id,
        INTERFACE_VERSION,
        Some(Fault::Late(3, Duration::from_millis(25))),
    );
    let out = plant_alone(&id, &["--realtime"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    let summary: serde_json::Value = serde_json::from_str(
        text.lines()
            .find_map(|l| l.strip_prefix("summary "))
            .unwrap(),
    )
    .unwrap();
    assert!(
        summary["deadline_misses"].as_u64().unwrap() >= 1,
        "{summary}"
    );
    assert_eq!(
        summary["rejected_commands"], 0,
        "the late command is dropped, not rejected"
    );
    assert_eq!(summary["completed"], true);
    let _ = fake.join();
}

#[test]
fn the_default_scenario_passes_eq7_as_two_processes() {
    let out = run(&["run", scenario().to_str().unwrap()]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("): PASS"), "{text}");
    assert!(text.contains("settled at "), "{text}");
    assert!(text.contains("0 limit events"), "{text}");
}
