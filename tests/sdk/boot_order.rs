//! Any boot order: the flight software started 0, 3, 10 and 30 s after the plant, and the
//! plant as long after the flight software, for `spacehil gnc`, the C SDK, the Python SDK
//! and through the gateway (bench and flight side on this host, the flight side with an
//! iceoryx2 root of its own); every cell must join and complete. The cells run at once, so
//! the matrix takes about as long as its longest delay.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use spacehil_testkit::cli::{repo, unique};

use super::{exe, install, python_example, serial};

/// What flies.
#[derive(Clone, Debug)]
enum Flight {
    /// `spacehil gnc`.
    Ours,
    /// A program taking the run id as its argument (the SDK examples).
    Sdk(&'static str, PathBuf),
    /// The C example on a flight side of the gateway, the bench's `spacehil run
    /// --remote-gnc` on this host's default iceoryx2 root.
    Gateway(PathBuf),
}

impl Flight {
    fn name(&self) -> &'static str {
        match self {
            Flight::Ours => "spacehil gnc",
            Flight::Sdk(name, _) => name,
            Flight::Gateway(_) => "gateway + C SDK",
        }
    }
}

/// Who starts late.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Late {
    /// The flight software (with the gateway: the flight host, gateway and controller).
    Flight,
    /// The plant (with the gateway: the bench).
    Plant,
    /// With the gateway only: the controller, after its gateway and the bench.
    Controller,
}

const DURATION: &str = "0.5";

fn scenario() -> String {
    repo()
        .join("config/scenarios/motion_sync.toml")
        .display()
        .to_string()
}

/// A secret of 32 hex digits, one per cell.
fn secret(cell: usize) -> String {
    let t = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .as_nanos();
    format!("{:032x}", t ^ ((cell as u128 + 1) << 96))
}

/// A folder whose `config/iceoryx2.toml` gives iceoryx2 a root and prefix of its own: the
/// working folder of a flight side on the bench's host.
fn flight_home(tag: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(unique(&format!("flighthome-{tag}")));
    spacehil_testkit::cli::iceoryx2_home(&dir, &format!("{tag}_"));
    dir
}

fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

fn quiet(mut c: Command, secret: &str) -> Command {
    c.env("SPACEHIL_RUN_SECRET", secret)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    c
}

/// The flight software's command line for run `id` (a `--gnc-cmd` or a direct start).
fn flight_line(f: &Flight, id: &str) -> Vec<String> {
    match f {
        Flight::Ours => vec![
            exe().into(),
            "gnc".into(),
            "--scenario".into(),
            scenario(),
            "--run-id".into(),
            id.into(),
        ],
        Flight::Sdk(_, p) | Flight::Gateway(p) => vec![p.display().to_string(), id.into()],
    }
}

fn command(line: &[String]) -> Command {
    let mut c = Command::new(&line[0]);
    c.args(&line[1..]);
    c
}

/// Starts `c` after `delay` on a thread; its output once it exited, or None (killed) past
/// the bound.
fn later(
    mut c: Command,
    delay: Duration,
    bound: Duration,
) -> std::thread::JoinHandle<Result<std::process::Output, String>> {
    std::thread::spawn(move || {
        std::thread::sleep(delay);
        let child = c.spawn().map_err(|e| format!("cannot start: {e}"))?;
        finish(child, bound)
    })
}

fn finish(mut child: Child, bound: Duration) -> Result<std::process::Output, String> {
    let until = Instant::now() + bound;
    while child.try_wait().map_err(|e| e.to_string())?.is_none() {
        if Instant::now() > until {
            let _ = child.kill();
            let out = child.wait_with_output().map_err(|e| e.to_string())?;
            return Err(format!(
                "still running after {bound:?} (killed): {}",
                String::from_utf8_lossy(&out.stderr)
            ));
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    child.wait_with_output().map_err(|e| e.to_string())
}

fn succeeded(
    what: &str,
    r: std::thread::JoinHandle<Result<std::process::Output, String>>,
) -> Result<String, String> {
    let out = r
        .join()
        .map_err(|_| format!("{what}: the thread panicked"))??;
    let stdout = String::from_utf8_lossy(&out.stdout).to_string();
    if out.status.success() {
        Ok(stdout)
    } else {
        Err(format!(
            "{what} failed ({}): {}{}",
            out.status,
            stdout,
            String::from_utf8_lossy(&out.stderr)
        ))
    }
}

/// One cell: `Ok` when every process of it completed.
fn cell(n: usize, flight: &Flight, late: Late, delay: Duration) -> Result<(), String> {
    let id = unique(&format!("boot{n}"));
    let secret = secret(n);
    let bound = delay + Duration::from_secs(90);
    let (early, late_by) = (Duration::ZERO, delay);
    let sc = scenario();
    match flight {
        Flight::Gateway(c_example) => {
            let port = free_port();
            let endpoint = format!("tcp/127.0.0.1:{port}");
            let home = flight_home(&format!("bo{}x{n}", std::process::id()));
            let at = |who: Late| if late == who { late_by } else { early };
            let mut bench = Command::new(exe());
            bench.args(["run", &sc, "--duration", DURATION, "--run-id", &id]);
            bench.args(["--remote-gnc", &endpoint]);
            let bench = later(quiet(bench, &secret), at(Late::Plant), bound);
            let mut gateway = Command::new(exe());
            gateway.args(["gateway", "--connect", &endpoint, "--run-id", &id]);
            gateway.current_dir(&home);
            let gateway = later(quiet(gateway, &secret), at(Late::Flight), bound);
            let mut controller = Command::new(c_example);
            controller.arg(&id).current_dir(&home);
            let controller_at = if late == Late::Plant { early } else { late_by };
            let controller = later(quiet(controller, &secret), controller_at, bound);
            let result = succeeded("the bench", bench).and_then(|text| {
                succeeded("the flight-side gateway", gateway)?;
                succeeded("the controller", controller)?;
                Ok(text)
            });
            remove_shared_memory(&format!("bo{}x{n}_", std::process::id()));
            let _ = std::fs::remove_dir_all(&home);
            completed(result)
        }
        _ if late == Late::Flight => {
            let line = flight_line(flight, "{run_id}").join(" ");
            let gnc_cmd = format!("sleep {}; exec {line}", delay.as_secs());
            let mut run = Command::new(exe());
            run.args(["run", &sc, "--duration", DURATION, "--run-id", &id]);
            run.args(["--gnc-cmd", &gnc_cmd]);
            completed(succeeded(
                "spacehil run",
                later(quiet(run, &secret), early, bound),
            ))
        }
        _ => {
            let gnc = later(
                quiet(command(&flight_line(flight, &id)), &secret),
                early,
                bound,
            );
            let mut plant = Command::new(exe());
            plant.args(["plant", "--scenario", &sc, "--run-id", &id]);
            plant.args(["--duration", DURATION]);
            let plant = later(quiet(plant, &secret), late_by, bound);
            succeeded("the plant", plant)?;
            succeeded("the flight software", gnc).map(|_| ())
        }
    }
}

fn completed(r: Result<String, String>) -> Result<(), String> {
    let text = r?;
    if text.contains(": completed") {
        Ok(())
    } else {
        Err(format!("the run did not say it completed: {text}"))
    }
}

/// The shared memory of an iceoryx2 `prefix`, which the sweeps of the default prefix do
/// not touch.
fn remove_shared_memory(prefix: &str) {
    for e in std::fs::read_dir("/dev/shm")
        .into_iter()
        .flatten()
        .flatten()
    {
        if e.file_name().to_string_lossy().starts_with(prefix) {
            let _ = std::fs::remove_file(e.path());
        }
    }
}

#[test]
fn every_boot_order_joins_at_every_delay_for_every_kind_of_flight_software() {
    let _one = serial();
    let prefix = install("boot-order");
    let dir = prefix.parent().unwrap().to_path_buf();
    let c = dir.join("pd_hold");
    super::build(&prefix, "cc", "-std=c11", "examples/c/pd_hold.c", &c);
    let mut flights = vec![Flight::Ours, Flight::Sdk("C SDK", c.clone())];
    flights.extend(python_example(&prefix, &dir).map(|p| Flight::Sdk("Python SDK", p)));
    let gateway_built = Path::new(exe())
        .with_file_name("spacehil-gateway")
        .is_file();
    assert!(
        gateway_built || std::env::var("CI").is_err(),
        "CI builds the gateway (scripts/test.sh: --workspace)"
    );
    if gateway_built {
        flights.push(Flight::Gateway(c));
    }
    let mut cells = Vec::new();
    for f in &flights {
        let orders: &[Late] = match f {
            Flight::Gateway(_) => &[Late::Flight, Late::Plant, Late::Controller],
            _ => &[Late::Flight, Late::Plant],
        };
        for &late in orders {
            for delay_s in [0, 3, 10, 30] {
                cells.push((f.clone(), late, Duration::from_secs(delay_s)));
            }
        }
    }
    let started = Instant::now();
    let results: Vec<Result<(), String>> = std::thread::scope(|s| {
        let handles: Vec<_> = cells
            .iter()
            .enumerate()
            .map(|(n, (f, late, d))| s.spawn(move || cell(n, f, *late, *d)))
            .collect();
        handles
            .into_iter()
            .map(|h| h.join().unwrap_or_else(|_| Err("panicked".into())))
            .collect()
    });
    let mut failed = Vec::new();
    eprintln!(
        "boot order matrix ({:.0} s):",
        started.elapsed().as_secs_f64()
    );
    for ((f, late, d), r) in cells.iter().zip(&results) {
        eprintln!(
            "  {:<16} {:<10} late {:>2} s: {}",
            f.name(),
            format!("{late:?}"),
            d.as_secs(),
            if r.is_ok() { "joined" } else { "FAILED" }
        );
        if let Err(e) = r {
            failed.push(format!(
                "{} ({late:?} {} s late): {e}",
                f.name(),
                d.as_secs()
            ));
        }
    }
    assert!(failed.is_empty(), "{}", failed.join("\n"));
}
