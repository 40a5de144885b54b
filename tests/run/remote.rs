//! The flight software on another host: the bench and the flight side in two Linux network
//! namespaces joined by a veth pair, each with an iceoryx2 root and prefix of its own (so
//! nothing can pass through shared memory), talking over the Zenoh gateway. Needs root and
//! iproute2; skips, saying why, where namespaces cannot be made.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use spacehil_testkit::cli::text;

use super::{digest, exe, scenario, unique};

/// Two namespaces and the veth pair between them; removed on drop.
struct Hosts {
    bench_ns: String,
    flight_ns: String,
    bench_if: String,
    bench_addr: String,
    bench_dir: PathBuf,
    flight_dir: PathBuf,
    /// The two sides' iceoryx2 prefixes.
    prefixes: [String; 2],
}

fn ip(args: &[&str]) -> Result<(), String> {
    let out = Command::new("ip")
        .args(args)
        .output()
        .map_err(|e| format!("ip {}: {e}", args.join(" ")))?;
    if out.status.success() {
        Ok(())
    } else {
        Err(format!(
            "ip {}: {}",
            args.join(" "),
            String::from_utf8_lossy(&out.stderr).trim()
        ))
    }
}

/// A folder whose `config/iceoryx2.toml` gives iceoryx2 a root and prefix of its own.
fn iceoryx2_home(tag: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("spacehil-host-{tag}"));
    spacehil_testkit::cli::iceoryx2_home(&dir, &format!("{tag}_"));
    dir
}

impl Hosts {
    fn new() -> Result<Self, String> {
        let n = std::process::id() % 200 + 20;
        let tag = format!("{}", std::process::id());
        let h = Hosts {
            bench_ns: format!("shb{tag}"),
            flight_ns: format!("shf{tag}"),
            bench_if: format!("shb{tag}"),
            bench_addr: format!("10.77.{n}.1"),
            bench_dir: iceoryx2_home(&format!("b{tag}")),
            flight_dir: iceoryx2_home(&format!("f{tag}")),
            prefixes: [format!("b{tag}_"), format!("f{tag}_")],
        };
        let flight_if = format!("shf{tag}");
        ip(&["netns", "add", &h.bench_ns])?;
        ip(&["netns", "add", &h.flight_ns])?;
        ip(&[
            "link",
            "add",
            &h.bench_if,
            "netns",
            &h.bench_ns,
            "type",
            "veth",
            "peer",
            "name",
            &flight_if,
            "netns",
            &h.flight_ns,
        ])?;
        for (ns, dev, addr) in [
            (&h.bench_ns, &h.bench_if, format!("{}/24", h.bench_addr)),
            (&h.flight_ns, &flight_if, format!("10.77.{n}.2/24")),
        ] {
            ip(&["-n", ns, "addr", "add", &addr, "dev", dev])?;
            ip(&["-n", ns, "link", "set", dev, "up"])?;
            ip(&["-n", ns, "link", "set", "lo", "up"])?;
        }
        Ok(h)
    }

    fn endpoint(&self, port: u16) -> String {
        format!("tcp/{}:{port}", self.bench_addr)
    }

    /// `spacehil ARGS` on the bench or the flight host, with the run's secret.
    fn spacehil(&self, bench: bool, secret: &str, args: &[&str]) -> Command {
        self.program(bench, secret, exe(), args)
    }

    /// `program ARGS` on the bench or the flight host, with the run's secret.
    fn program(&self, bench: bool, secret: &str, program: &str, args: &[&str]) -> Command {
        let (ns, dir) = if bench {
            (&self.bench_ns, &self.bench_dir)
        } else {
            (&self.flight_ns, &self.flight_dir)
        };
        let mut c = Command::new("ip");
        c.args(["netns", "exec", ns, program])
            .args(args)
            .current_dir(dir)
            .env("SPACEHIL_RUN_SECRET", secret)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped());
        c
    }
}

impl Hosts {
    fn start(&self, bench: bool, secret: &str, args: &[&str]) -> Child {
        self.spacehil(bench, secret, args).spawn().unwrap()
    }
}

impl Drop for Hosts {
    fn drop(&mut self) {
        let _ = ip(&["netns", "del", &self.bench_ns]);
        let _ = ip(&["netns", "del", &self.flight_ns]);
        let _ = std::fs::remove_dir_all(&self.bench_dir);
        let _ = std::fs::remove_dir_all(&self.flight_dir);
        // Their shared memory, which the sweeps of the default prefix do not touch.
        for e in std::fs::read_dir("/dev/shm")
            .into_iter()
            .flatten()
            .flatten()
        {
            let name = e.file_name().to_string_lossy().to_string();
            if self.prefixes.iter().any(|p| name.starts_with(p.as_str())) {
                let _ = std::fs::remove_file(e.path());
            }
        }
    }
}

fn secret() -> String {
    let t = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .as_nanos();
    format!("{:032x}", t ^ ((std::process::id() as u128) << 64))
}

fn gateway_built() -> PathBuf {
    let gw = Path::new(exe()).with_file_name("spacehil-gateway");
    assert!(
        gw.is_file(),
        "{} is missing: build it first (`cargo build --release -p spacehil-gateway`; \
         scripts/test.sh does)",
        gw.display()
    );
    gw
}

/// The pid of the process on this machine whose command line is `needle`'s.
fn pid_of(needle: &[&str], deadline: Duration) -> u32 {
    let until = Instant::now() + deadline;
    while Instant::now() < until {
        for e in std::fs::read_dir("/proc").unwrap().flatten() {
            let Ok(pid) = e.file_name().to_string_lossy().parse::<u32>() else {
                continue;
            };
            let Ok(cmd) = std::fs::read(format!("/proc/{pid}/cmdline")) else {
                continue;
            };
            let args: Vec<String> = cmd
                .split(|b| *b == 0)
                .map(|a| String::from_utf8_lossy(a).to_string())
                .collect();
            if needle.iter().all(|n| args.iter().any(|a| a == n)) && args[0] != "ip" {
                return pid;
            }
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    panic!("no process {needle:?} within {deadline:?}");
}

/// Waits for `child` (a hang guard, not a timing check) and returns its output.
fn output_within(mut child: Child, bound: Duration) -> std::process::Output {
    let until = Instant::now() + bound;
    while child.try_wait().unwrap().is_none() {
        if Instant::now() > until {
            let _ = child.kill();
            let out = child.wait_with_output().unwrap();
            panic!(
                "still running after {bound:?}: {}{}",
                String::from_utf8_lossy(&out.stdout),
                String::from_utf8_lossy(&out.stderr)
            );
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    child.wait_with_output().unwrap()
}

/// The milliseconds in "nothing heard for N ms" of `text`.
fn silence_ms(text: &str) -> u64 {
    let at = text
        .find("nothing heard for ")
        .unwrap_or_else(|| panic!("no link silence in: {text}"));
    text[at + 18..]
        .split(' ')
        .next()
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("no number in: {text}"))
}

#[test]
fn a_flight_host_in_another_network_namespace_flies_the_run_and_its_faults_are_named() {
    gateway_built();
    let hosts = match Hosts::new() {
        Ok(h) => h,
        Err(why) => {
            // CI has both: a skip there would pass a test that never ran.
            assert!(
                std::env::var("CI").is_err(),
                "CI: network namespaces are needed here ({why})"
            );
            eprintln!(
                "SKIPPED: network namespaces are not permitted here ({why}); this test needs \
                 root and iproute2"
            );
            return;
        }
    };
    let sc = scenario();
    let sc = sc.to_str().unwrap();
    let key = secret();

    // The same stream as a local run with the same seed.
    let id = unique("rm");
    let ep = hosts.endpoint(7447);
    let bench = hosts.start(
        true,
        &key,
        &[
            "run",
            sc,
            "--duration",
            "3",
            "--seed",
            "5",
            "--run-id",
            &id,
            "--remote-gnc",
            &ep,
        ],
    );
    let flight = hosts.start(
        false,
        &key,
        &["gnc", "--scenario", sc, "--run-id", &id, "--connect", &ep],
    );
    let remote = output_within(bench, Duration::from_secs(120));
    let flown = output_within(flight, Duration::from_secs(30));
    assert!(remote.status.success(), "{}", text(&remote));
    assert!(flown.status.success(), "{}", text(&flown));
    let local = super::run(&["run", sc, "--duration", "3", "--seed", "5", "--in-process"]);
    assert_eq!(
        digest(&remote),
        digest(&local),
        "remote and local streams differ"
    );
    assert!(
        text(&remote).contains("round trip p50"),
        "{}",
        text(&remote)
    );
    println!("{}", text(&remote));

    // Any flight software joins through the gateway: the SDK's Python PD-hold example.
    let repo = Path::new(env!("CARGO_MANIFEST_DIR"));
    let sdk = Path::new(exe()).with_file_name("libspacehil_fsw.so");
    assert!(
        sdk.is_file(),
        "{} is missing: build the workspace first (scripts/test.sh does)",
        sdk.display()
    );
    let id = unique("rp");
    let ep = hosts.endpoint(7448);
    let bench = hosts.start(
        true,
        &key,
        &[
            "run",
            sc,
            "--duration",
            "2",
            "--run-id",
            &id,
            "--remote-gnc",
            &ep,
        ],
    );
    let gateway = hosts.start(false, &key, &["gateway", "--connect", &ep, "--run-id", &id]);
    let example = repo.join("examples/python/pd_hold.py");
    let python = hosts
        .program(false, &key, "python3", &[example.to_str().unwrap(), &id])
        .env("PYTHONPATH", repo.join("fsw/python"))
        .env("SPACEHIL_FSW_LIB", &sdk)
        .spawn()
        .unwrap();
    let remote = output_within(bench, Duration::from_secs(120));
    let flown = output_within(python, Duration::from_secs(30));
    let _ = output_within(gateway, Duration::from_secs(30));
    assert!(remote.status.success(), "{}", text(&remote));
    assert!(
        flown.status.success()
            && text(&flown).contains("200 commands; the plant ended the run: completed"),
        "{}",
        text(&flown)
    );

    // A flight host without this run's secret is not let in, and the bench says why.
    let id = unique("rs");
    let ep = hosts.endpoint(7449);
    let bench = hosts.start(
        true,
        &key,
        &[
            "run",
            sc,
            "--run-id",
            &id,
            "--remote-gnc",
            &ep,
            "--remote-wait-s",
            "3",
        ],
    );
    let intruder = hosts.start(
        false,
        &secret().replace(|c: char| c != '0', "7"),
        &[
            "gateway",
            "--connect",
            &ep,
            "--run-id",
            &id,
            "--startup-timeout-ms",
            "5000",
        ],
    );
    let refused = output_within(bench, Duration::from_secs(30));
    let _ = output_within(intruder, Duration::from_secs(30));
    assert!(!refused.status.success());
    assert!(
        text(&refused).contains("sealed with another secret"),
        "{}",
        text(&refused)
    );

    // A killed flight software, a killed flight-side gateway, a cut link: each named on
    // the bench, within 2 s of the fault.
    for (n, fault) in ["gnc", "gateway", "link"].into_iter().enumerate() {
        let id = unique(&format!("rf{n}"));
        let ep = hosts.endpoint(7450 + n as u16);
        let bench = hosts.start(
            true,
            &key,
            &[
                "run",
                sc,
                "--duration",
                "600",
                "--run-id",
                &id,
                "--remote-gnc",
                &ep,
            ],
        );
        let gateway = hosts.start(false, &key, &["gateway", "--connect", &ep, "--run-id", &id]);
        let gnc = hosts.start(false, &key, &["gnc", "--scenario", sc, "--run-id", &id]);
        // Flying: the flight software has joined and the run is under way.
        let gnc_pid = pid_of(&["gnc", "--run-id", &id], Duration::from_secs(20));
        std::thread::sleep(Duration::from_millis(1500));
        let at = Instant::now();
        match fault {
            "gnc" => super::kill9(gnc_pid),
            "gateway" => super::kill9(pid_of(
                &["--connect", &ep, "--run-id", &id],
                Duration::from_secs(5),
            )),
            _ => ip(&[
                "-n",
                &hosts.bench_ns,
                "link",
                "set",
                &hosts.bench_if,
                "down",
            ])
            .unwrap(),
        }
        let out = output_within(bench, Duration::from_secs(30));
        let named_after = at.elapsed();
        let said = text(&out);
        assert!(!out.status.success(), "{fault}: {said}");
        let last = said.lines().last().unwrap_or_default().to_string();
        match fault {
            "gnc" => assert!(
                last.contains("flight host")
                    && last.contains("died")
                    && last.contains(&gnc_pid.to_string()),
                "a killed flight software is named: {said}"
            ),
            _ => {
                assert!(
                    last.contains("link to the flight host lost"),
                    "{fault}: {said}"
                );
                assert!(silence_ms(&last) <= 2000, "{fault}: {last}");
            }
        }
        println!(
            "{fault}: named {} ms after the fault: {last}",
            named_after.as_millis()
        );
        if fault == "link" {
            ip(&["-n", &hosts.bench_ns, "link", "set", &hosts.bench_if, "up"]).unwrap();
        }
        for c in [gateway, gnc] {
            let _ = output_within(c, Duration::from_secs(30));
        }
    }
}
