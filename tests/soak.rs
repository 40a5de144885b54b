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

fn exe() -> &'static str {
    env!("CARGO_BIN_EXE_spacehil")
}

fn scenario() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("config/scenarios/motion_sync.toml")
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
}

struct Launched {
    child: Child,
    lines: mpsc::Receiver<String>,
    pids: Vec<(String, u32)>,
}

fn launch(run_id: &str, log: &Path, duration: &str) -> Launched {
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
            "--force",
        ])
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let (tx, lines) = mpsc::channel();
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
    Launched { child, lines, pids }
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
            let text: Vec<String> = l.lines.try_iter().collect();
            return Some((s, text.join("\n"), at));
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

#[test]
fn random_faults_never_hang_and_blame_the_right_participant() {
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
        let fault = match rng.random_range(0..7) {
            0 | 1 => Fault::Kill(role),
            2 => Fault::LongStop(role),
            3 => Fault::BriefStop(role),
            4 => Fault::KillLauncher,
            5 => Fault::InterruptLauncher,
            _ => Fault::Kill(role),
        };
        // From the start (before Hello) to well into the ticks.
        let at = Duration::from_millis(rng.random_range(0..1500));
        let run_id = format!("soak{}-{k}", std::process::id());
        let log = dir.join(format!("{k}.mcap"));
        let mut l = launch(&run_id, &log, "600");
        let mut ticking = false;
        let mut seen = |l: &Launched| {
            ticking |= l
                .lines
                .try_iter()
                .any(|line| line.contains("ticking; joined"));
            ticking
        };
        if matches!(fault, Fault::LongStop(_)) {
            // A stop shorter than the startup bound (the others wait for late joiners) is
            // no fault: stop it once it ticks.
            let bound = Instant::now() + Duration::from_secs(20);
            while !seen(&l) && Instant::now() < bound {
                std::thread::sleep(Duration::from_millis(2));
            }
        }
        std::thread::sleep(at);
        let ticking = seen(&l);
        let fault_at = Instant::now();
        let what = format!("run {k}: {fault:?} at {at:?}");
        let mut expect: Option<String> = None;
        let mut latency_from = fault_at;
        let mut early = None;
        match fault {
            Fault::Kill(r) => {
                let pid = pid_of(&l, r);
                signal(pid, "KILL");
                expect = Some(format!("{r} (pid {pid}"));
            }
            Fault::LongStop(r) => {
                let pid = pid_of(&l, r);
                signal(pid, "STOP");
                early = wait(&mut l, Duration::from_secs(3));
                signal(pid, "CONT");
                expect = Some(format!("{r} (pid {pid}"));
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
            Fault::KillLauncher => signal(l.child.id(), "KILL"),
            Fault::InterruptLauncher => signal(l.child.id(), "INT"),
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
            (None, Fault::InterruptLauncher | Fault::BriefStop(_)) => {
                if !err.contains("interrupted by SIGINT") {
                    problems.push(format!("{what}: no word of the interrupt: {err}"));
                }
            }
            _ => {}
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
         (stops counted from the end of the {stall_s} s stall bound)",
        latency_ticking.len(),
        latency_startup.len()
    );
    let _ = std::fs::remove_dir_all(&dir);
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}
