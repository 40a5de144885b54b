//! Faults and intruders, with real processes and real shared memory. The tests here run
//! one at a time (they damage shared memory on purpose).
//!
//! Soak: runs with a recorder, each with one fault injected at a random time (seeded): a
//! participant killed (SIGKILL) or stopped (SIGSTOP) for long, or briefly (then the run
//! must go on), or the launcher killed or interrupted. For every run: the launcher exits
//! within a bound (no hang), names the participant that failed (role and pid), the log
//! reads back, no process of the run is left, and the same run id starts again.
//! `SPACEHIL_SOAK_RUNS` sets the number of runs (default 12; `scripts/soak.sh N` for long
//! soaks); the figures are printed at the end.

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use spacehil_testkit::cli::{shipped, unique};

spacehil_testkit::cli_harness!();

fn scenario() -> PathBuf {
    shipped("motion_sync")
}

fn signal(pid: u32, sig: &str) {
    let _ = Command::new("kill")
        .args([&format!("-{sig}"), &pid.to_string()])
        .status();
}

fn alive(pid: u32) -> bool {
    std::fs::read_to_string(format!("/proc/{pid}/stat")).is_ok_and(|s| {
        !matches!(
            s.rsplit(')')
                .next()
                .and_then(|r| r.trim_start().chars().next()),
            Some('Z') | Some('X')
        )
    })
}

#[derive(Clone, Copy, Debug)]
enum Fault {
    Kill(&'static str),
    /// Stopped for longer than the peers wait.
    LongStop(&'static str),
    /// Stopped for 0.2 s and resumed: the run goes on (then it is interrupted).
    BriefStop(&'static str),
    KillLauncher,
    InterruptLauncher,
    /// A local process answers Hello without the run's secret: ignored, the run goes on
    /// (then it is interrupted).
    Rogue,
    /// A local process holds the run's command topic before the run starts: refused,
    /// naming it.
    Squat,
}

struct Launched {
    child: Child,
    lines: mpsc::Receiver<String>,
    /// The lines read so far.
    seen: Vec<String>,
    pids: Vec<(String, u32)>,
}

impl Launched {
    /// Reads the launcher's new lines; whether it has said the run is ticking.
    fn ticking(&mut self) -> bool {
        self.seen.extend(self.lines.try_iter());
        self.seen.iter().any(|l| l.contains("ticking; joined"))
    }
}

fn launch(run_id: &str, log: &Path, duration: &str) -> Launched {
    let error_json = log.with_extension("error.json");
    let mut child = Command::new(exe())
        .args([
            "run",
            scenario().to_str().unwrap(),
            "--duration",
            duration,
            "--run-id",
            run_id,
            "--log",
            log.to_str().unwrap(),
            "--error-json",
            error_json.to_str().unwrap(),
            "--force",
        ])
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Both streams, as they come (the summary on stdout says how long the plant waited).
    let (tx, lines) = mpsc::channel();
    let stdout = child.stdout.take().unwrap();
    let to = tx.clone();
    std::thread::spawn(move || {
        for l in BufReader::new(stdout).lines().map_while(Result::ok) {
            let _ = to.send(l);
        }
    });
    let stderr = child.stderr.take().unwrap();
    std::thread::spawn(move || {
        for l in BufReader::new(stderr).lines().map_while(Result::ok) {
            let _ = tx.send(l);
        }
    });
    // "  plant pid A, gnc pid B, recorder pid C"
    let deadline = Instant::now() + Duration::from_secs(20);
    let pids = loop {
        let l = lines
            .recv_timeout(deadline.saturating_duration_since(Instant::now()))
            .expect("the launcher prints the pids");
        if l.trim_start().starts_with("plant pid ") {
            break l
                .split(',')
                .filter_map(|part| {
                    let mut w = part.split_whitespace();
                    match (w.next(), w.next(), w.next()) {
                        (Some(role), Some("pid"), Some(pid)) => {
                            Some((role.to_string(), pid.parse().ok()?))
                        }
                        _ => None,
                    }
                })
                .collect();
        }
    };
    Launched {
        child,
        lines,
        seen: Vec::new(),
        pids,
    }
}

fn pid_of(l: &Launched, role: &str) -> u32 {
    l.pids.iter().find(|(r, _)| r == role).map(|p| p.1).unwrap()
}

/// Waits for the launcher, at most `bound`; its exit status, stderr and when it exited.
fn wait(l: &mut Launched, bound: Duration) -> Option<(std::process::ExitStatus, String, Instant)> {
    let start = Instant::now();
    loop {
        if let Some(s) = l.child.try_wait().unwrap() {
            let at = Instant::now();
            std::thread::sleep(Duration::from_millis(30));
            l.seen.extend(l.lines.try_iter());
            return Some((s, l.seen.join("\n"), at));
        }
        if start.elapsed() > bound {
            return None;
        }
        std::thread::sleep(Duration::from_millis(2));
    }
}

fn percentile(v: &mut [f64], p: f64) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    v.sort_by(f64::total_cmp);
    v[((v.len() - 1) as f64 * p).round() as usize]
}

/// One test at a time in this binary.
static SERIAL: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn serial() -> std::sync::MutexGuard<'static, ()> {
    SERIAL.lock().unwrap_or_else(|e| e.into_inner())
}

#[test]
fn random_faults_never_hang_and_blame_the_right_participant() {
    let _one = serial();
    let runs: usize = std::env::var("SPACEHIL_SOAK_RUNS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(12);
    let dir = std::env::temp_dir().join(format!("spacehil-soak-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(
        std::env::var("SPACEHIL_SOAK_SEED")
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(15),
    );
    let roles = ["plant", "gnc", "recorder"];
    let mut problems: Vec<String> = Vec::new();
    let (mut hangs, mut wrong_blame) = (0, 0);
    let mut latency_ticking: Vec<f64> = Vec::new();
    let mut latency_startup: Vec<f64> = Vec::new();
    let stall_s = 1.0; // the default --peer-timeout-ms
    for k in 0..runs {
        let role = roles[rng.random_range(0..3)];
        let fault = match rng.random_range(0..9) {
            0 | 1 => Fault::Kill(role),
            2 => Fault::LongStop(role),
            3 => Fault::BriefStop(role),
            4 => Fault::KillLauncher,
            5 => Fault::InterruptLauncher,
            6 => Fault::Rogue,
            7 => Fault::Squat,
            _ => Fault::Kill(role),
        };
        // From the start (before Hello) to well into the ticks.
        let at = Duration::from_millis(rng.random_range(0..1500));
        let run_id = format!("soak{}-{k}", std::process::id());
        let log = dir.join(format!("{k}.mcap"));
        // The rogue and the squatter are there before the run.
        let mut rogue = matches!(fault, Fault::Rogue).then(|| rogue_ready(&run_id));
        let squatter = matches!(fault, Fault::Squat).then(|| {
            let p = spacehil_bridge::ipc::Participant::new("squatter", &run_id).unwrap();
            let held = p
                .sender::<spacehil_interface::Command>("command", 16, 0)
                .unwrap();
            (p, held)
        });
        let mut l = launch(&run_id, &log, "600");
        if matches!(fault, Fault::LongStop(_)) {
            // A stop shorter than the startup bound (the others wait for late joiners) is
            // no fault: stop it once it ticks.
            let bound = Instant::now() + Duration::from_secs(20);
            while !l.ticking() && Instant::now() < bound {
                std::thread::sleep(Duration::from_millis(2));
            }
        }
        std::thread::sleep(at);
        let ticking = l.ticking();
        let fault_at = Instant::now();
        let what = format!("run {k}: {fault:?} at {at:?}");
        let mut expect: Option<String> = None;
        // The typed failure --error-json holds: its kind and the participant.
        let mut expect_typed: Option<(&str, &str)> = None;
        let mut latency_from = fault_at;
        let mut early = None;
        match fault {
            Fault::Kill(r) => {
                let pid = pid_of(&l, r);
                signal(pid, "KILL");
                expect = Some(format!("{r} (pid {pid}"));
                expect_typed = Some(("killed", r));
            }
            Fault::LongStop(r) => {
                let pid = pid_of(&l, r);
                signal(pid, "STOP");
                early = wait(&mut l, Duration::from_secs(3));
                signal(pid, "CONT");
                expect = Some(format!("{r} (pid {pid}"));
                expect_typed = Some(("stopped", r));
                latency_from = fault_at + Duration::from_secs_f64(stall_s);
            }
            Fault::BriefStop(r) => {
                let pid = pid_of(&l, r);
                signal(pid, "STOP");
                std::thread::sleep(Duration::from_millis(200));
                signal(pid, "CONT");
                std::thread::sleep(Duration::from_millis(500));
                if let Ok(Some(s)) = l.child.try_wait() {
                    problems.push(format!("{what}: a 0.2 s stop ended the run ({s})"));
                }
                latency_from = Instant::now();
                signal(l.child.id(), "INT");
            }
            Fault::Rogue => {
                let answered = rogue.take().map(|r| r.join().unwrap());
                if let Ok(Some(s)) = l.child.try_wait() {
                    problems.push(format!("{what}: a rogue's Ready ended the run ({s})"));
                }
                if answered.is_none() {
                    problems.push(format!("{what}: the rogue never saw a Hello"));
                }
                latency_from = Instant::now();
                signal(l.child.id(), "INT");
                expect_typed = Some(("interrupted", ""));
            }
            Fault::Squat => {
                expect = Some(format!(
                    "process {} already publishes on spacehil/{run_id}/command",
                    std::process::id()
                ));
            }
            Fault::KillLauncher => signal(l.child.id(), "KILL"),
            Fault::InterruptLauncher => {
                signal(l.child.id(), "INT");
                expect_typed = Some(("interrupted", ""));
            }
        }
        let Some((status, err, exited)) = early.or_else(|| wait(&mut l, Duration::from_secs(15)))
        else {
            hangs += 1;
            problems.push(format!("{what}: the launcher did not exit within 15 s"));
            let _ = l.child.kill();
            continue;
        };
        // Every process of the run ends with it (the launcher's children die with it).
        let gone_by = Instant::now() + Duration::from_secs(3);
        while l.pids.iter().any(|(_, p)| alive(*p)) && Instant::now() < gone_by {
            std::thread::sleep(Duration::from_millis(5));
        }
        let all_gone = Instant::now();
        if let Some((r, p)) = l.pids.iter().find(|(_, p)| alive(*p)) {
            hangs += 1;
            problems.push(format!("{what}: {r} (pid {p}) outlived the launcher"));
            signal(*p, "KILL");
        }
        let stopped = if matches!(fault, Fault::KillLauncher) {
            all_gone
        } else {
            exited
        };
        // A stop counts from its naming: the plant says how long it waited ("no answer for
        // N ms").
        if matches!(fault, Fault::LongStop(_)) {
            let waited_ms = err
                .split("no answer for ")
                .nth(1)
                .and_then(|r| r.split(' ').next())
                .and_then(|n| n.parse::<u64>().ok());
            if let Some(ms) = waited_ms {
                latency_from = fault_at + Duration::from_millis(ms);
            }
        }
        let latency = stopped
            .saturating_duration_since(latency_from)
            .as_secs_f64();
        eprintln!(
            "{what}: stopped after {latency:.3} s ({}), {}",
            if ticking { "ticking" } else { "startup" },
            err.lines()
                .find(|l| l.starts_with("error: "))
                .unwrap_or("exit 0")
        );
        if ticking {
            latency_ticking.push(latency);
        } else {
            latency_startup.push(latency);
        }
        match (&expect, fault) {
            (Some(who), _) => {
                let error = err.lines().find(|l| l.starts_with("error: ")).unwrap_or("");
                if status.success() || !error.contains(who.as_str()) {
                    wrong_blame += 1;
                    problems.push(format!("{what}: expected blame on {who}: {error}"));
                }
            }
            (None, Fault::InterruptLauncher | Fault::BriefStop(_) | Fault::Rogue)
                if !err.contains("interrupted by SIGINT") =>
            {
                problems.push(format!("{what}: no word of the interrupt: {err}"));
            }
            _ => {}
        }
        if let Some((kind, role)) = expect_typed {
            let typed = std::fs::read_to_string(log.with_extension("error.json"))
                .ok()
                .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok());
            let got = typed.as_ref().map(|v| {
                (
                    v["kind"].as_str().unwrap_or("?").to_string(),
                    v["role"].as_str().unwrap_or("").to_string(),
                )
            });
            // A launcher interrupted before its run started has no run to stop.
            let startup_interrupt = kind == "interrupted" && status.success();
            if !startup_interrupt && got != Some((kind.to_string(), role.to_string())) {
                wrong_blame += 1;
                problems.push(format!(
                    "{what}: expected the typed failure {kind} of {role:?}, got {typed:?}"
                ));
            }
        }
        // Whatever the recorder wrote reads back (up to its last chunk).
        if log.exists() {
            let info = Command::new(exe())
                .args(["log", "info", log.to_str().unwrap()])
                .output()
                .unwrap();
            if !info.status.success() && std::fs::metadata(&log).map(|m| m.len()).unwrap_or(0) > 8 {
                problems.push(format!(
                    "{what}: the log does not read back: {}",
                    String::from_utf8_lossy(&info.stderr)
                ));
            }
        }
        drop(squatter);
        // The run id is free again.
        let mut again = launch(&run_id, &dir.join(format!("{k}-again.mcap")), "0.3");
        match wait(&mut again, Duration::from_secs(30)) {
            Some((s, _, _)) if s.success() => {}
            Some((_, e, _)) => problems.push(format!("{what}: the same run id failed next: {e}")),
            None => {
                hangs += 1;
                problems.push(format!("{what}: the rerun with the same id hung"));
                let _ = again.child.kill();
            }
        }
    }
    let p99_t = percentile(&mut latency_ticking, 0.99);
    let p99_s = percentile(&mut latency_startup, 0.99);
    eprintln!(
        "soak: {runs} faults injected, {hangs} hangs, {wrong_blame} wrong blames; stop latency \
         p99 {p99_t:.3} s while ticking ({} runs), {p99_s:.3} s in startup ({} runs) \
         (stops counted from the naming of a stopped peer)",
        latency_ticking.len(),
        latency_startup.len()
    );
    let _ = std::fs::remove_dir_all(&dir);
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}

/// A child whose end is awaited with a bound (a hang fails the test; it is no timing).
struct Spawned(Child);

impl Spawned {
    fn wait_bounded(self, bound: Duration) -> std::process::Output {
        let pid = self.0.id();
        let (tx, rx) = mpsc::channel();
        std::thread::spawn(move || {
            let _ = tx.send(self.0.wait_with_output());
        });
        match rx.recv_timeout(bound) {
            Ok(out) => out.unwrap(),
            Err(_) => {
                signal(pid, "KILL");
                panic!("pid {pid} did not end within {bound:?}");
            }
        }
    }
}

fn spawn(args: &[&str], envs: &[(&str, &str)]) -> Spawned {
    let mut cmd = Command::new(exe());
    cmd.args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    for (k, v) in envs {
        cmd.env(k, v);
    }
    Spawned(cmd.spawn().unwrap())
}

/// `spacehil ARGS`, its end awaited at most `bound`.
fn bounded(args: &[&str], envs: &[(&str, &str)], bound: Duration) -> std::process::Output {
    spawn(args, envs).wait_bounded(bound)
}

/// A realtime run of `duration` seconds on `id`.
fn realtime_run(id: &str, duration: &str) -> Spawned {
    let sc = scenario();
    let args = [
        "run",
        sc.to_str().unwrap(),
        "--realtime",
        "--duration",
        duration,
        "--run-id",
        id,
    ];
    spawn(&args, &[])
}

fn stderr(o: &std::process::Output) -> String {
    String::from_utf8_lossy(&o.stderr).to_string()
}

fn short_run(run_id: &str) -> std::process::Output {
    bounded(
        &[
            "run",
            scenario().to_str().unwrap(),
            "--duration",
            "0.3",
            "--run-id",
            run_id,
        ],
        &[],
        Duration::from_secs(60),
    )
}

/// The iceoryx2 files (shared memory and service files) that exist now.
fn iceoryx2_files() -> std::collections::BTreeSet<PathBuf> {
    let mut out = std::collections::BTreeSet::new();
    let mut stack = vec![PathBuf::from("/dev/shm"), PathBuf::from("/tmp/iceoryx2")];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).into_iter().flatten().flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else if e.file_name().to_string_lossy().starts_with("iox2_") {
                out.insert(p);
            }
        }
    }
    out
}

/// A plant alone on `run_id` (it waits for a flight software that never comes), killed
/// once it made its services; returns the files it left.
fn killed_plant(run_id: &str) -> Vec<PathBuf> {
    let before = iceoryx2_files();
    let mut plant = Command::new(exe())
        .args([
            "plant",
            "--scenario",
            scenario().to_str().unwrap(),
            "--run-id",
            run_id,
        ])
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    wait_for_node(run_id);
    // Its services made (the command topic is the last), however slow the machine.
    let by = Instant::now() + Duration::from_secs(20);
    let last = format!("service_name = \"spacehil/{run_id}/command\"");
    while !std::fs::read_dir("/tmp/iceoryx2/services")
        .into_iter()
        .flatten()
        .flatten()
        .any(|e| std::fs::read_to_string(e.path()).is_ok_and(|t| t.contains(&last)))
    {
        assert!(
            Instant::now() < by,
            "the plant of {run_id} made no command service"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    std::thread::sleep(Duration::from_millis(200));
    signal(plant.id(), "KILL");
    let _ = plant.wait();
    iceoryx2_files().difference(&before).cloned().collect()
}

/// Waits (bounded) until a participant of `run_id` has its iceoryx2 node: a fixed sleep
/// is outlasted by a slow start on a loaded machine.
fn wait_for_node(run_id: &str) {
    let by = Instant::now() + Duration::from_secs(20);
    while spacehil_bridge::ipc::participants_of(run_id).is_empty() {
        assert!(Instant::now() < by, "no participant of {run_id} started");
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// What a creator killed between creating a segment and sizing it leaves.
fn empty_and_old(path: &Path) {
    std::fs::OpenOptions::new()
        .write(true)
        .open(path)
        .unwrap()
        .set_len(0)
        .unwrap();
    make_old(path);
}

fn make_old(path: &Path) {
    let f = std::fs::OpenOptions::new().write(true).open(path).unwrap();
    f.set_modified(std::time::SystemTime::now() - Duration::from_secs(30))
        .unwrap();
}

/// `(service file, dynamic segment)` of every service of run `id`, from iceoryx2 0.10's
/// files: the service file (TOML) names the service and its unique id, and the dynamic
/// segment is `/dev/shm/iox2_<hash>_<unique_value << 64 | payload_value>.dynamic`.
fn services_of_run(id: &str) -> Vec<(PathBuf, Option<PathBuf>)> {
    let mut out = Vec::new();
    let shm: Vec<String> = std::fs::read_dir("/dev/shm")
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().to_string())
        .collect();
    for e in std::fs::read_dir("/tmp/iceoryx2/services")
        .into_iter()
        .flatten()
        .flatten()
    {
        let Ok(text) = std::fs::read_to_string(e.path()) else {
            continue;
        };
        let field = |k: &str| {
            text.lines()
                .find_map(|l| l.strip_prefix(&format!("{k} = ")))
                .map(|v| v.trim_matches('"').to_string())
        };
        if !field("service_name").is_some_and(|n| n.starts_with(&format!("spacehil/{id}/"))) {
            continue;
        }
        let (Some(p), Some(u)) = (field("payload_value"), field("unique_value")) else {
            continue;
        };
        let uid = (u.parse::<u128>().unwrap() << 64) | p.parse::<u128>().unwrap();
        let dynamic = shm
            .iter()
            .find(|n| n.ends_with(&format!("_{uid}.dynamic")))
            .map(|n| PathBuf::from("/dev/shm").join(n));
        out.push((e.path(), dynamic));
    }
    out
}

#[test]
fn a_segment_left_empty_by_a_killed_creator_is_reclaimed() {
    let _one = serial();
    // A creator killed between shm_open and ftruncate leaves a zero-size segment: iceoryx2
    // 0.10 retries opening it forever (in the dead-node cleanup of every later participant).
    let id = unique("zero");
    killed_plant(&id);
    let services = services_of_run(&id);
    let dynamics: Vec<&PathBuf> = services.iter().filter_map(|(_, d)| d.as_ref()).collect();
    assert!(
        !dynamics.is_empty(),
        "the killed plant left no services: {services:?}"
    );
    for d in &dynamics {
        empty_and_old(d);
    }
    let out = short_run(&id);
    assert!(out.status.success(), "{}", stderr(&out));
}

#[test]
fn what_a_dead_run_left_is_removed_by_the_next_launcher_of_any_id() {
    let _one = serial();
    // Without it every later participant reads it all as it starts: on a host that ran
    // thousands of killed runs a start took seconds instead of milliseconds.
    let dead = unique("left");
    let shm_before = shm_files();
    killed_plant(&dead);
    let shm_left: Vec<PathBuf> = shm_files()
        .into_iter()
        .filter(|p| !shm_before.contains(p))
        .collect();
    // What iceoryx2's own dead-node cleanup cannot reclaim: the dead node's records are
    // gone (a cleanup killed halfway), its services still list it.
    let nodes = Path::new(NODES);
    let records = node_records_of_run(&dead);
    assert_eq!(records.len(), 1, "the dead plant's node records");
    for id in &records {
        std::fs::remove_dir_all(nodes.join(id)).unwrap();
        let _ = std::fs::remove_file(nodes.join(format!("iox2_{id}.node_monitor_context")));
    }
    let services = services_of_run(&dead);
    assert!(!services.is_empty(), "the killed plant left its services");
    for (file, _) in &services {
        // As if the run had been killed two minutes ago.
        std::fs::File::open(file)
            .unwrap()
            .set_modified(std::time::SystemTime::now() - Duration::from_secs(120))
            .unwrap();
    }
    // Its ports' segments and event sockets, and a live listener's socket that must stay.
    let old = std::time::SystemTime::now() - Duration::from_secs(120);
    assert!(!shm_left.is_empty(), "the killed plant left segments");
    for p in &shm_left {
        std::fs::File::open(p).unwrap().set_modified(old).unwrap();
    }
    let socket = |tag: &str| {
        Path::new("/tmp/iceoryx2").join(format!("iox2_{}{tag}.event", std::process::id()))
    };
    let (dead_socket, live_socket) = (socket("0"), socket("1"));
    drop(std::os::unix::net::UnixDatagram::bind(&dead_socket).unwrap());
    let live = std::os::unix::net::UnixDatagram::bind(&live_socket).unwrap();
    for p in [&dead_socket, &live_socket] {
        // A socket cannot be opened to set its time: touch sets it through the path.
        let touched = Command::new("touch")
            .args(["-d", "2 minutes ago"])
            .arg(p)
            .status()
            .unwrap();
        assert!(touched.success());
    }
    let out = short_run(&unique("next"));
    assert!(out.status.success(), "{}", stderr(&out));
    let left = services_of_run(&dead);
    assert!(left.is_empty(), "still there: {left:?}");
    let still: Vec<&PathBuf> = shm_left.iter().filter(|p| p.exists()).collect();
    assert!(still.is_empty(), "segments still there: {still:?}");
    assert!(
        !dead_socket.exists(),
        "a socket nobody listens on is still there"
    );
    assert!(live_socket.exists(), "a live listener's socket was removed");
    drop(live);
    let _ = std::fs::remove_file(&live_socket);
}

const NODES: &str = "/tmp/iceoryx2/nodes";

/// iceoryx2's files in /dev/shm now.
fn shm_files() -> Vec<PathBuf> {
    std::fs::read_dir("/dev/shm")
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .filter(|p| {
            p.file_name()
                .unwrap()
                .to_string_lossy()
                .starts_with("iox2_")
        })
        .collect()
}

/// The ids of the node records (directories under [`NODES`]) whose files name `run_id`.
fn node_records_of_run(run_id: &str) -> Vec<String> {
    let mut ids = Vec::new();
    for d in std::fs::read_dir(NODES).unwrap().flatten() {
        let names_the_run = std::fs::read_dir(d.path())
            .into_iter()
            .flatten()
            .flatten()
            .any(|f| {
                std::fs::read(f.path()).is_ok_and(|b| String::from_utf8_lossy(&b).contains(run_id))
            });
        if d.path().is_dir() && names_the_run {
            ids.push(d.file_name().to_string_lossy().to_string());
        }
    }
    ids
}

/// Node `id`'s records under `nodes` as an interrupted cleanup leaves them two minutes
/// later: no monitor token, nothing changed since.
fn tokenless_and_old(nodes: &Path, id: &str) {
    std::fs::remove_file(nodes.join(format!("iox2_{id}.node_monitor"))).unwrap();
    std::fs::File::open(nodes.join(id))
        .unwrap()
        .set_modified(std::time::SystemTime::now() - Duration::from_secs(120))
        .unwrap();
}

#[test]
fn a_run_and_its_sweep_follow_an_iceoryx2_config_that_moves_its_root() {
    let _one = serial();
    // iceoryx2 reads `config/iceoryx2.toml` in the working folder (then the user's, then
    // /etc/iceoryx2): every participant, and the launcher's sweep, use the root it names.
    let dir = std::env::temp_dir().join(format!("spacehil-root-{}", unique("")));
    let root = dir.join("iox2");
    std::fs::create_dir_all(dir.join("config")).unwrap();
    std::fs::write(
        dir.join("config/iceoryx2.toml"),
        format!("[global]\nroot-path = \"{}/\"\n", root.display()),
    )
    .unwrap();
    let in_dir = |args: &[&str]| {
        let mut cmd = Command::new(exe());
        cmd.current_dir(&dir)
            .args(args)
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped());
        Spawned(cmd.spawn().unwrap())
    };
    let sc = scenario();
    let sc = sc.to_str().unwrap();
    // A plant killed there leaves its node records; without their token (a cleanup
    // interrupted) only the sweep removes them.
    let dead = unique("moved");
    let plant = in_dir(&["plant", "--scenario", sc, "--run-id", &dead]);
    let nodes = root.join("nodes");
    let by = Instant::now() + Duration::from_secs(20);
    let id = loop {
        let made = std::fs::read_dir(&nodes)
            .into_iter()
            .flatten()
            .flatten()
            .find(|d| {
                std::fs::read_to_string(d.path().join("iox2_node.details"))
                    .is_ok_and(|t| t.contains(&dead))
            })
            .map(|d| d.file_name().to_string_lossy().to_string());
        // Its monitor token is made after its details: killed between the two, there is
        // no token to take away (a busy machine once did that).
        let token = |id: &str| nodes.join(format!("iox2_{id}.node_monitor"));
        if let Some(id) = made.filter(|id| token(id).exists()) {
            break id;
        }
        assert!(
            Instant::now() < by,
            "the plant made no node under {}",
            root.display()
        );
        std::thread::sleep(Duration::from_millis(20));
    };
    signal(plant.0.id(), "KILL");
    let _ = plant.wait_bounded(Duration::from_secs(10));
    tokenless_and_old(&nodes, &id);
    let next = unique("moved");
    let out = in_dir(&["run", sc, "--duration", "0.3", "--run-id", &next])
        .wait_bounded(Duration::from_secs(60));
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(!nodes.join(&id).exists(), "the sweep looked elsewhere");
    // Nothing of either run under the default root.
    let default_services = std::fs::read_dir("/tmp/iceoryx2/services")
        .into_iter()
        .flatten()
        .flatten()
        .filter(|e| {
            std::fs::read_to_string(e.path()).is_ok_and(|t| t.contains(&dead) || t.contains(&next))
        })
        .count();
    assert_eq!(default_services, 0);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn node_records_without_a_monitor_token_are_removed_by_the_next_launcher() {
    let _one = serial();
    // A dead node's cleanup interrupted after it removed the monitor token leaves records
    // iceoryx2 never lists again (the test suite left dozens): the sweep finds them on disk.
    let dead = unique("tokenless");
    killed_plant(&dead);
    let nodes = Path::new(NODES);
    let records = node_records_of_run(&dead);
    assert_eq!(records.len(), 1, "the dead plant's node records");
    let id = &records[0];
    tokenless_and_old(nodes, id);
    let out = short_run(&unique("after"));
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(
        !nodes.join(id).exists(),
        "the token-less records of {id} are left"
    );
    assert!(!nodes
        .join(format!("iox2_{id}.node_monitor_context"))
        .exists());
}

#[test]
fn a_service_left_half_made_by_a_killed_creator_is_reclaimed() {
    let _one = serial();
    // A creator killed while it made a service leaves its file read-write (unfinished) and
    // its dynamic segment empty: every later open said `HangsInCreation`.
    use std::os::unix::fs::PermissionsExt;
    let id = unique("half");
    killed_plant(&id);
    let services = services_of_run(&id);
    assert!(!services.is_empty());
    for (file, dynamic) in &services {
        std::fs::set_permissions(file, std::fs::Permissions::from_mode(0o600)).unwrap();
        make_old(file);
        if let Some(d) = dynamic {
            empty_and_old(d);
        }
    }
    let out = short_run(&id);
    assert!(out.status.success(), "{}", stderr(&out));
}

#[test]
fn participants_killed_while_they_make_their_services_leave_the_id_usable_at_once() {
    let _one = serial();
    let dir = std::env::temp_dir().join(unique("mid"));
    std::fs::create_dir_all(&dir).unwrap();
    // The launcher killed 0 to 165 ms after its start: its three children die with it
    // before, while and after they make their services (the parent-death signal).
    for k in 0..12u64 {
        let id = unique(&format!("mid{k}"));
        let log = dir.join(format!("{k}.mcap"));
        let mut launcher = Command::new(exe())
            .args(["run", scenario().to_str().unwrap(), "--run-id", &id])
            .args(["--log", log.to_str().unwrap()])
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        std::thread::sleep(Duration::from_millis(k * 15));
        signal(launcher.id(), "KILL");
        let _ = launcher.wait();
        let out = short_run(&id);
        assert!(
            out.status.success(),
            "killed after {} ms: {}",
            k * 15,
            stderr(&out)
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_run_id_in_use_by_a_live_process_is_refused_naming_it() {
    let _one = serial();
    let id = unique("busy");
    let mut first = Command::new(exe())
        .args([
            "plant",
            "--scenario",
            scenario().to_str().unwrap(),
            "--run-id",
            &id,
        ])
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    wait_for_node(&id);
    let out = bounded(
        &[
            "plant",
            "--scenario",
            scenario().to_str().unwrap(),
            "--run-id",
            &id,
        ],
        &[],
        Duration::from_secs(30),
    );
    signal(first.id(), "KILL");
    let _ = first.wait();
    assert!(!out.status.success());
    let err = stderr(&out);
    assert!(
        err.contains(&format!(
            "run id \"{id}\" is in use: its plant is process {}",
            first.id()
        )),
        "{err}"
    );
}

#[test]
fn a_gnc_killed_before_hello_stops_the_run_at_once_and_is_named() {
    let _one = serial();
    let dir = std::env::temp_dir().join(unique("early"));
    std::fs::create_dir_all(&dir).unwrap();
    let log = dir.join("run.mcap");
    let start = Instant::now();
    let out = bounded(
        &[
            "run",
            scenario().to_str().unwrap(),
            "--gnc-cmd",
            "kill -9 $$",
            "--log",
            log.to_str().unwrap(),
            "--startup-timeout-ms",
            "60000",
        ],
        &[],
        Duration::from_secs(90),
    );
    let took = start.elapsed();
    let err = stderr(&out);
    assert!(!out.status.success());
    assert!(
        err.contains("gnc (pid") && err.contains("was killed by SIGKILL"),
        "{err}"
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        !stdout.contains("was not closed") || log.exists(),
        "{stdout}"
    );
    // The others do not wait out the startup bound (60 s here) once a participant is gone
    // (a bound on behaviour, with a wide margin: it takes about 0.3 s).
    eprintln!("gnc killed before Hello: the run stopped after {took:?}");
    assert!(took < Duration::from_secs(30), "{took:?}: {err}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_gnc_cmd_that_forks_is_ended_with_everything_it_started() {
    let _one = serial();
    let dir = std::env::temp_dir().join(unique("fork"));
    std::fs::create_dir_all(&dir).unwrap();
    let pidfile = dir.join("pid");
    // A shell that starts a stalled controller in the background and waits: nothing joins.
    let cmd = format!("sleep 1000 & echo $! > {}; wait", pidfile.display());
    let out = bounded(
        &[
            "run",
            scenario().to_str().unwrap(),
            "--gnc-cmd",
            &cmd,
            "--startup-timeout-ms",
            "800",
        ],
        &[],
        Duration::from_secs(30),
    );
    assert!(!out.status.success());
    let err = stderr(&out);
    assert!(err.contains("no gnc joined the run"), "{err}");
    let pid: u32 = std::fs::read_to_string(&pidfile)
        .unwrap()
        .trim()
        .parse()
        .unwrap();
    let gone_by = Instant::now() + Duration::from_secs(3);
    while alive(pid) && Instant::now() < gone_by {
        std::thread::sleep(Duration::from_millis(10));
    }
    assert!(
        !alive(pid),
        "the controller the shell forked (pid {pid}) was left running"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_brief_stop_of_a_realtime_run_is_no_fault() {
    let _one = serial();
    // Ctrl-Z then `fg` interrupts the waits (EINTR): the run goes on, a few deadlines missed.
    let id = unique("ctrlz");
    let child = realtime_run(&id, "3");
    // Once plant and gnc are started (slow on a busy machine), a little into the run.
    let found_by = Instant::now() + Duration::from_secs(20);
    let mut ids = bridge_pids(&id);
    while ids.len() < 2 && Instant::now() < found_by {
        std::thread::sleep(Duration::from_millis(50));
        ids = bridge_pids(&id);
    }
    std::thread::sleep(Duration::from_millis(300));
    assert!(!ids.is_empty(), "no participants of {id} found");
    for pid in &ids {
        signal(*pid, "STOP");
    }
    std::thread::sleep(Duration::from_millis(200));
    for pid in &ids {
        signal(*pid, "CONT");
    }
    let out = child.wait_bounded(Duration::from_secs(30));
    assert!(out.status.success(), "{}", stderr(&out));
}

/// The pids of the plant and flight software of run `id` (from /proc).
fn bridge_pids(id: &str) -> Vec<u32> {
    let mut out = Vec::new();
    for e in std::fs::read_dir("/proc").unwrap().flatten() {
        let Ok(pid) = e.file_name().to_string_lossy().parse::<u32>() else {
            continue;
        };
        let cmdline = std::fs::read(format!("/proc/{pid}/cmdline")).unwrap_or_default();
        let cmdline = String::from_utf8_lossy(&cmdline).replace('\0', " ");
        if cmdline.contains(&format!("--run-id {id} "))
            && (cmdline.contains(" plant ") || cmdline.contains(" gnc "))
        {
            out.push(pid);
        }
    }
    out
}

const SECRET: &str = "00112233445566778899aabbccddeeff";

/// A plant on `id` that holds the run's secret, waiting (up to 5 s) for its peers.
fn authenticated_plant(id: &str) -> Child {
    Command::new(exe())
        .args([
            "plant",
            "--scenario",
            scenario().to_str().unwrap(),
            "--run-id",
            id,
        ])
        .args(["--duration", "0.3", "--startup-timeout-ms", "5000"])
        .env("SPACEHIL_RUN_SECRET", SECRET)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

fn wait_child(mut c: Child, bound: Duration) -> (std::process::ExitStatus, String) {
    let start = Instant::now();
    loop {
        if let Some(s) = c.try_wait().unwrap() {
            let mut err = String::new();
            let _ = std::io::Read::read_to_string(c.stderr.as_mut().unwrap(), &mut err);
            return (s, err);
        }
        if start.elapsed() > bound {
            signal(c.id(), "KILL");
            panic!("did not end within {bound:?}");
        }
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// A local process that answers the plant's Hello with a Ready of run `id` not sealed
/// with the run's secret, as soon as the Hello is there; its pid.
fn rogue_ready(id: &str) -> std::thread::JoinHandle<u32> {
    use spacehil_bridge::ipc::{wait_until, Participant, WaitPolicy};
    use spacehil_interface::{layout_hash, Header, Hello, Kind, Ready, Role};
    let id = id.to_string();
    std::thread::spawn(move || {
        let rogue = Participant::new("rogue", &id).unwrap();
        let hello_rx = rogue.receiver::<Hello>("hello", 1, 1).unwrap();
        let ready_tx = rogue.sender::<Ready>("ready", 16, 0).unwrap();
        let hello = wait_until(
            &hello_rx,
            &WaitPolicy::default(),
            Instant::now() + Duration::from_secs(20),
            None,
            || hello_rx.try_recv(),
        )
        .unwrap()
        .expect("the plant's Hello");
        assert_ne!(hello.auth, 0, "an authenticated plant seals its Hello");
        ready_tx
            .send(&Ready {
                header: Header::new(Kind::Ready, &id, hello.header.n as usize, 0, 0),
                layout_hash: layout_hash(),
                role: Role::Gnc as u32,
                pid: std::process::id(),
                auth: 0,
            })
            .unwrap();
        // Stays a while, as a rogue would: the run must not wait for it or end with it.
        std::thread::sleep(Duration::from_secs(3));
        std::process::id()
    })
}

#[test]
fn a_ready_without_the_run_secret_is_ignored_and_the_intruder_named() {
    use spacehil_interface::EventKind;
    let _one = serial();
    let id = unique("rogue");
    let log = std::env::temp_dir().join(format!("{id}.mcap"));
    let rogue = rogue_ready(&id);
    // The real flight software boots 2 s after the plant: the rogue answers first.
    let gnc = format!(
        "sleep 2; exec {} gnc --scenario {{scenario}} --run-id {{run_id}}",
        exe()
    );
    let out = bounded(
        &[
            "run",
            scenario().to_str().unwrap(),
            "--duration",
            "0.5",
            "--run-id",
            &id,
            "--gnc-cmd",
            &gnc,
            "--log",
            log.to_str().unwrap(),
        ],
        &[],
        Duration::from_secs(60),
    );
    let pid = rogue.join().unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{text}\n{}", stderr(&out));
    assert!(text.contains(": completed"), "{text}");
    let named =
        format!("intruder   process {pid} answered as gnc without this run's secret: ignored");
    assert!(text.contains(&named), "{text}");
    // And in the log: an Intruder event, its pid in `index`.
    let l = spacehil_recorder::reader::Log::read(&log).unwrap();
    let events: Vec<spacehil_interface::Event> = l.decoded("/event").unwrap();
    let intruders: Vec<_> = events
        .iter()
        .filter(|e| e.kind == EventKind::Intruder as u32)
        .collect();
    assert_eq!(intruders.len(), 1, "{intruders:?}");
    assert_eq!(intruders[0].index, pid);
    let _ = std::fs::remove_file(&log);
}

#[test]
fn a_flight_software_without_the_secret_refuses_an_authenticated_plant() {
    let _one = serial();
    let id = unique("nosecret");
    let plant = authenticated_plant(&id);
    let out = bounded(
        &[
            "gnc",
            "--scenario",
            scenario().to_str().unwrap(),
            "--run-id",
            &id,
        ],
        &[],
        Duration::from_secs(30),
    );
    signal(plant.id(), "KILL");
    let _ = wait_child(plant, Duration::from_secs(10));
    assert!(!out.status.success());
    assert!(
        stderr(&out).contains("needs the run's secret in SPACEHIL_RUN_SECRET"),
        "{}",
        stderr(&out)
    );
}

#[test]
fn nobody_else_can_publish_commands_or_end_a_running_run() {
    use spacehil_bridge::ipc::Participant;
    use spacehil_bridge::BridgeError;
    use spacehil_interface::{Command as Cmd, End};
    let _one = serial();
    let id = unique("hijack");
    // Long enough that the run still holds its ports while a slow, loaded machine gets
    // the gnc going and the rogue tries to take them.
    let child = realtime_run(&id, "8");
    // Once the gnc publishes its commands (slow to start on a busy machine): a
    // subscriber, which anyone may add, lists the publishers.
    let found_by = Instant::now() + Duration::from_secs(20);
    let gnc_pid = loop {
        let gnc = bridge_pids(&id).into_iter().find(|p| {
            std::fs::read(format!("/proc/{p}/cmdline"))
                .is_ok_and(|c| String::from_utf8_lossy(&c).contains("gnc"))
        });
        if let Some(pid) = gnc {
            break pid;
        }
        assert!(Instant::now() < found_by, "the run's gnc did not start");
        std::thread::sleep(Duration::from_millis(50));
    };
    let rogue = Participant::new("rogue", &id).unwrap();
    let listener = rogue.receiver::<Cmd>("command", 16, 0).unwrap();
    // The plant may make its End publisher after the gnc started (a slow start on a
    // loaded machine): wait for both holders before trying to take their places.
    let end_listener = rogue.receiver::<End>("end", 1, 1).unwrap();
    while !listener.publishers().iter().any(|(_, p)| *p == gnc_pid)
        || end_listener.publishers().is_empty()
    {
        assert!(
            Instant::now() < found_by,
            "the gnc never published commands, or the plant never published End"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    let plant_pid = end_listener.publishers()[0].1;
    match rogue.sender::<Cmd>("command", 16, 0) {
        Err(BridgeError::Intruder(m)) => assert!(
            m.contains(&format!(
                "process {gnc_pid} already publishes on spacehil/{id}/command"
            )),
            "{m}"
        ),
        Err(e) => panic!("refused for another reason: {e}"),
        Ok(_) => panic!("a second command publisher was admitted"),
    }
    match rogue.sender::<End>("end", 1, 1) {
        Err(BridgeError::Intruder(m)) => assert!(
            m.contains(&format!(
                "process {plant_pid} already publishes on spacehil/{id}/end"
            )),
            "{m}"
        ),
        Err(e) => panic!("a forged End publisher refused for another reason: {e}"),
        Ok(_) => panic!(
            "a forged End publisher was admitted (the plant {} still running: {})",
            plant_pid,
            spacehil_bridge::ipc::pid_alive(plant_pid)
        ),
    }
    let out = child.wait_bounded(Duration::from_secs(30));
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "the run did not complete: {text}");
    assert!(text.contains("completed"), "{text}");
}

#[test]
fn a_squatter_on_the_run_id_is_named() {
    use spacehil_bridge::ipc::Participant;
    use spacehil_interface::Command as Cmd;
    let _one = serial();
    let id = unique("squat");
    let squatter = Participant::new("squatter", &id).unwrap();
    let _held = squatter.sender::<Cmd>("command", 16, 0).unwrap();
    let out = short_run(&id);
    assert!(!out.status.success());
    let err = stderr(&out);
    assert!(
        err.contains(&format!(
            "intruder: process {} already publishes on spacehil/{id}/command",
            std::process::id()
        )),
        "{err}"
    );
}
