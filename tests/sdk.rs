//! The flight-software SDK as a flight team uses it: installed to a prefix by
//! scripts/install_sdk.sh, the C and C++ examples built against it with cc/c++ and
//! pkg-config (and CMake where installed), statically too, the Python package
//! pip-installed, then all run through `spacehil run` and `spacehil replay gnc` over real
//! iceoryx2 shared memory.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use spacehil_fsw as fsw;
use spacehil_interface::{Command as Cmd, End, Hello, Measurement};
use spacehil_testkit::cli::{repo, scratch};

#[global_allocator]
static GLOBAL: spacehil_testkit::Counting = spacehil_testkit::Counting;

/// The tests that build and fly run one at a time: the conformance battery's realtime
/// check measures deadlines, which a compiler on the other core must not decide.
static SERIAL: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn serial() -> std::sync::MutexGuard<'static, ()> {
    SERIAL.lock().unwrap_or_else(|e| e.into_inner())
}

spacehil_testkit::cli_harness!();

#[path = "sdk/boot_order.rs"]
mod boot_order;

fn ok(what: &str, out: Output) -> Output {
    assert!(
        out.status.success(),
        "{what} failed ({}):\n{}\n{}",
        out.status,
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// Installs the SDK (built with these tests, in their profile: scripts/test.sh builds
/// every target) under a fresh prefix.
fn install(tag: &str) -> PathBuf {
    let prefix = scratch(&format!("sdk-{tag}")).join("prefix");
    let debug = spacehil_testkit::profile_dir().ends_with("debug");
    ok(
        "scripts/install_sdk.sh",
        Command::new("bash")
            .arg(repo().join("scripts/install_sdk.sh"))
            .arg(&prefix)
            .args(if debug {
                &["--debug", "--no-build"][..]
            } else {
                &["--no-build"][..]
            })
            .output()
            .unwrap(),
    );
    prefix
}

fn pkg_config(prefix: &Path, args: &[&str]) -> Vec<String> {
    let out = ok(
        "pkg-config",
        Command::new("pkg-config")
            .args(args)
            .arg("spacehil_fsw")
            .env("PKG_CONFIG_PATH", prefix.join("lib/pkgconfig"))
            .output()
            .unwrap(),
    );
    String::from_utf8(out.stdout)
        .unwrap()
        .split_whitespace()
        .map(String::from)
        .collect()
}

/// `compiler std source -o out` with the SDK's flags from pkg-config.
fn build(prefix: &Path, compiler: &str, std: &str, source: &str, out: &Path) {
    ok(
        &format!("{compiler} {source}"),
        Command::new(compiler)
            .args([std, "-Wall", "-Wextra", "-Werror"])
            .arg(repo().join(source))
            .args(pkg_config(prefix, &["--cflags", "--libs"]))
            .arg("-o")
            .arg(out)
            .output()
            .unwrap(),
    );
}

/// A run of the shipped scenario with `gnc` as its flight software: its summary JSON.
fn run_with(gnc: &Path, log: &Path) -> serde_json::Value {
    let summary = log.with_extension("json");
    ok(
        &format!("spacehil run --gnc-cmd {}", gnc.display()),
        Command::new(exe())
            .arg("run")
            .arg(repo().join("config/scenarios/motion_sync.toml"))
            .args(["--duration", "1", "--force"])
            .arg("--gnc-cmd")
            .arg(gnc)
            .arg("--log")
            .arg(log)
            .arg("--summary-json")
            .arg(&summary)
            .output()
            .unwrap(),
    );
    serde_json::from_str(&std::fs::read_to_string(&summary).unwrap()).unwrap()
}

/// The Python package pip-installed from fsw/python into `dir/site`, and a script there
/// that runs the Python example with it, finding the library through pkg-config. None
/// without the test .venv (which scripts/test.sh makes; CI always has it).
fn python_example(prefix: &Path, dir: &Path) -> Option<PathBuf> {
    let python = repo().join(".venv/bin/python");
    if !python.is_file() {
        assert!(std::env::var("CI").is_err(), "CI has .venv");
        eprintln!("the Python example skipped: no .venv (run scripts/test.sh once)");
        return None;
    }
    // pip builds in the source folder: build a copy, so the checkout stays clean.
    let source = dir.join("fsw-python");
    std::fs::create_dir_all(source.join("spacehil_fsw")).unwrap();
    for f in [
        "pyproject.toml",
        "spacehil_fsw/__init__.py",
        "spacehil_fsw/messages.py",
    ] {
        std::fs::copy(repo().join("fsw/python").join(f), source.join(f)).unwrap();
    }
    let site = dir.join("site");
    ok(
        "pip install ./fsw/python",
        Command::new(&python)
            .args(["-m", "pip", "install", "-q", "--disable-pip-version-check"])
            .args(["--no-build-isolation", "--no-deps", "--target"])
            .arg(&site)
            .arg(&source)
            .output()
            .unwrap(),
    );
    assert!(site.join("spacehil_fsw/messages.py").is_file());
    let script = dir.join("pd_hold_py");
    std::fs::write(
        &script,
        format!(
            "#!/bin/sh\nPYTHONPATH='{}' PKG_CONFIG_PATH='{}' exec '{}' '{}' \"$@\"\n",
            site.display(),
            prefix.join("lib/pkgconfig").display(),
            python.display(),
            repo().join("examples/python/pd_hold.py").display()
        ),
    )
    .unwrap();
    use std::os::unix::fs::PermissionsExt;
    std::fs::set_permissions(&script, std::fs::Permissions::from_mode(0o755)).unwrap();
    Some(script)
}

#[test]
fn c_and_cpp_examples_build_against_the_installed_sdk_and_fly_a_run() {
    let _one = serial();
    let prefix = install("examples");
    for f in [
        "include/spacehil.h",
        "include/spacehil_fsw.h",
        "include/spacehil_fsw.hpp",
        "lib/libspacehil_fsw.so",
        "lib/libspacehil_fsw.a",
        "lib/pkgconfig/spacehil_fsw.pc",
        "lib/cmake/spacehil_fsw/spacehil_fswConfig.cmake",
        "lib/cmake/spacehil_fsw/spacehil_fswConfigVersion.cmake",
    ] {
        assert!(prefix.join(f).is_file(), "{f} is installed");
    }
    // The .pc file finds its prefix from where it is (`${pcfiledir}`): it survives a move.
    let include_of = |prefix: &Path| {
        let cflags = pkg_config(prefix, &["--cflags"]);
        assert_eq!(cflags.len(), 1, "{cflags:?}");
        let dir = cflags[0].strip_prefix("-I").expect("-I");
        std::fs::canonicalize(dir).unwrap()
    };
    assert_eq!(
        include_of(&prefix),
        prefix.join("include").canonicalize().unwrap()
    );
    let moved = prefix.with_file_name("moved-prefix");
    let _ = std::fs::remove_dir_all(&moved);
    ok(
        "cp -r",
        Command::new("cp")
            .arg("-r")
            .arg(&prefix)
            .arg(&moved)
            .output()
            .unwrap(),
    );
    assert_eq!(
        include_of(&moved),
        moved.join("include").canonicalize().unwrap()
    );
    let dir = prefix.parent().unwrap().to_path_buf();
    let c = dir.join("pd_hold");
    let cpp = dir.join("pd_hold_cpp");
    build(&prefix, "cc", "-std=c11", "examples/c/pd_hold.c", &c);
    build(
        &prefix,
        "c++",
        "-std=c++17",
        "examples/cpp/pd_hold.cpp",
        &cpp,
    );
    // Static: the archive and what it needs from the system.
    let c_static = dir.join("pd_hold_static");
    let libs: Vec<String> = pkg_config(&prefix, &["--static", "--libs"])
        .into_iter()
        .filter(|f| f != "-lspacehil_fsw" && !f.starts_with("-Wl,-rpath"))
        .collect();
    ok(
        "cc (static)",
        Command::new("cc")
            .arg("-std=c11")
            .arg(repo().join("examples/c/pd_hold.c"))
            .arg(format!("-I{}", prefix.join("include").display()))
            .arg(prefix.join("lib/libspacehil_fsw.a"))
            .args(&libs)
            .arg("-o")
            .arg(&c_static)
            .output()
            .unwrap(),
    );
    let ldd = String::from_utf8(Command::new("ldd").arg(&c_static).output().unwrap().stdout)
        .unwrap_or_default();
    assert!(!ldd.contains("spacehil_fsw"), "linked statically: {ldd}");

    let python = python_example(&prefix, &dir);
    let mut gncs = vec![("c", &c), ("cpp", &cpp), ("static", &c_static)];
    gncs.extend(python.as_ref().map(|p| ("python", p)));
    let mut digests = Vec::new();
    for (name, gnc) in gncs {
        let s = run_with(gnc, &dir.join(format!("{name}.mcap")));
        assert_eq!(s["completed"], true, "{name}: {s}");
        assert_eq!(s["ticks_done"], 100, "{name}");
        assert!(s["rejected_commands"].as_u64() == Some(0), "{name}: {s}");
        // Gains too high for the light wrist spin it past its rate limit within a tick.
        assert_eq!(s["limit_events"], 0, "{name}: a stable hold: {s}");
        digests.push(s["stream_digest"].as_str().unwrap().to_string());
    }
    // The same control law in C, C++ and Python, shared or static: the same stream.
    assert!(digests.iter().all(|d| *d == digests[0]), "{digests:?}");
    // The C binary replays its own log, and the C++ one's, bit for bit; Python the C log.
    let mut replays = vec![("c.mcap", &c), ("cpp.mcap", &c)];
    replays.extend(python.as_ref().map(|p| ("c.mcap", p)));
    for (log, gnc) in replays {
        let out = ok(
            "replay gnc",
            Command::new(exe())
                .args(["replay", "gnc"])
                .arg(dir.join(log))
                .arg("--gnc-cmd")
                .arg(gnc)
                .output()
                .unwrap(),
        );
        let text = String::from_utf8_lossy(&out.stdout);
        assert!(text.contains("identical: 100 messages"), "{log}: {text}");
    }
}

#[test]
fn a_c_controllers_console_is_kept_beside_the_log_and_on_gnc_console() {
    let _one = serial();
    let prefix = install("console");
    let dir = prefix.parent().unwrap().to_path_buf();
    let c = dir.join("pd_hold");
    build(&prefix, "cc", "-std=c11", "examples/c/pd_hold.c", &c);
    let log = dir.join("console.mcap");
    let out = ok(
        "spacehil run",
        Command::new(exe())
            .arg("run")
            .arg(repo().join("config/scenarios/motion_sync.toml"))
            .args(["--duration", "25", "--force", "--gnc-cmd"])
            .arg(&c)
            .arg("--log")
            .arg(&log)
            .output()
            .unwrap(),
    );
    let console = dir.join("console.gnc.txt");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.contains(&format!("console    {}", console.display())),
        "{stdout}"
    );
    let text = std::fs::read_to_string(&console).unwrap();
    for want in [
        "err| pd_hold: SDK ",
        "out| pd_hold: holding 7 joints at their first measurement",
        "out| pd_hold: tick 0, t = 0.0 s",
        "out| pd_hold: tick 2000, t = 20.0 s",
        "err| pd_hold: 2500 commands; the plant ended the run: completed",
    ] {
        assert!(text.contains(want), "{want:?} not in:\n{text}");
    }
    // The log, read by the Python `mcap` package: the printf lines on /gnc/console, as
    // foxglove.Log, in order, stdout at INFO and stderr at WARNING.
    let python = repo().join(".venv/bin/python");
    if !python.is_file() {
        assert!(std::env::var("CI").is_err(), "CI has .venv");
        return;
    }
    let script = r#"
import json, sys
from mcap.reader import make_reader
with open(sys.argv[1], "rb") as f:
    r = make_reader(f)
    rows = []
    for schema, channel, message in r.iter_messages(topics=["/gnc/console"]):
        assert schema.name == "foxglove.Log", schema.name
        j = json.loads(message.data)
        rows.append((message.log_time, j["level"], j["name"], j["message"]))
times = [t for t, *_ in rows]
assert times == sorted(times), "log times in order"
by_text = {m: (level, name) for _, level, name, m in rows}
assert by_text["pd_hold: tick 1000, t = 10.0 s"] == (2, "gnc.stdout"), by_text
assert any(m.startswith("pd_hold: SDK ") and v == (3, "gnc.stderr") for m, v in by_text.items())
print(len(rows))
"#;
    let read = ok(
        "python mcap",
        Command::new(&python)
            .arg("-c")
            .arg(script)
            .arg(&log)
            .output()
            .unwrap(),
    );
    let rows: usize = String::from_utf8_lossy(&read.stdout)
        .trim()
        .parse()
        .unwrap();
    // The first lines are read before the first tick is logged, the last one (after End)
    // may come after the log closed: all of the run's own lines are there.
    assert!(rows >= 5, "{rows} console lines in the log");
}

#[test]
fn a_flight_software_that_crashes_is_named_with_its_signal_everywhere() {
    let _one = serial();
    let prefix = install("crash");
    let dir = prefix.parent().unwrap().to_path_buf();
    let bad = dir.join("misbehaving");
    build(
        &prefix,
        "cc",
        "-std=c11",
        "tests/fixtures/misbehaving.c",
        &bad,
    );
    let mut failures = Vec::new();
    for (sig, name) in [("segv", "SIGSEGV"), ("abrt", "SIGABRT"), ("bus", "SIGBUS")] {
        for phase in ["handshake", "tick"] {
            for exec in [true, false] {
                for logged in [true, false] {
                    let mode = format!("{sig}_{phase}");
                    // Without exec the shell waits for it and exits 128 + the signal.
                    let line = if exec {
                        format!("exec {} {mode}", bad.display())
                    } else {
                        format!("{} {mode}; s=$?; exit $s", bad.display())
                    };
                    let cell = format!("{mode}, exec {exec}, log {logged}");
                    let log = dir.join(format!("{mode}-{exec}.mcap"));
                    let error = dir.join("error.json");
                    let mut cmd = Command::new(exe());
                    cmd.arg("run")
                        .arg(repo().join("config/scenarios/motion_sync.toml"))
                        .args(["--duration", "1", "--force", "--gnc-cmd", &line])
                        .arg("--error-json")
                        .arg(&error);
                    if logged {
                        cmd.arg("--log").arg(&log);
                    }
                    let out = cmd.output().unwrap();
                    let said = String::from_utf8_lossy(&out.stderr).to_string();
                    let line = said
                        .lines()
                        .find(|l| l.starts_with("error: "))
                        .unwrap_or("")
                        .to_string();
                    let typed: serde_json::Value =
                        serde_json::from_str(&std::fs::read_to_string(&error).unwrap_or_default())
                            .unwrap_or_default();
                    let named = line.contains("error: gnc (")
                        && line.contains(&format!("was killed by {name}"));
                    if out.status.success() || !named {
                        failures.push(format!("{cell}: the launcher said {line:?}"));
                    }
                    if (typed["kind"].as_str(), typed["role"].as_str())
                        != (Some("killed"), Some("gnc"))
                    {
                        failures.push(format!("{cell}: --error-json {typed}"));
                    }
                    if !logged || !log.exists() {
                        continue;
                    }
                    // The log names the flight software and its signal, never the plant
                    // the launcher stopped.
                    let l = spacehil_recorder::Log::read(&log).unwrap();
                    let s = l.summary().cloned().unwrap_or_default();
                    let end = s.get("end_text").cloned().unwrap_or_default();
                    let verdict = s.get("launcher_verdict").cloned().unwrap_or_default();
                    if end.contains("the plant (pid") || !verdict.contains(name) {
                        failures.push(format!(
                            "{cell}: the log's end {end:?}, verdict {verdict:?}"
                        ));
                    }
                    let story = l
                        .on("/log")
                        .map(|m| String::from_utf8_lossy(&m.data).to_string())
                        .any(|j| j.contains(name) && j.contains("gnc ("));
                    if !story {
                        failures.push(format!("{cell}: /log does not name it"));
                    }
                }
            }
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn the_sdk_loop_runs_on_a_flight_tasks_small_stack() {
    let _one = serial();
    let prefix = install("stack");
    let dir = prefix.parent().unwrap().to_path_buf();
    let small = dir.join("small_stack");
    let mut flags = pkg_config(&prefix, &["--cflags", "--libs"]);
    flags.push("-lpthread".into());
    ok(
        "cc small_stack.c",
        Command::new("cc")
            .args(["-std=c11", "-Wall", "-Wextra", "-Werror"])
            .arg(repo().join("tests/fixtures/small_stack.c"))
            .args(&flags)
            .arg("-o")
            .arg(&small)
            .output()
            .unwrap(),
    );
    // F' gives its tasks 64 KiB; the header promises 32.
    for kib in [64, 32] {
        let out = Command::new(exe())
            .arg("run")
            .arg(repo().join("config/scenarios/motion_sync.toml"))
            .args(["--duration", "2", "--gnc-cmd"])
            .arg(format!("{} {kib}", small.display()))
            .output()
            .unwrap();
        assert!(
            out.status.success() && String::from_utf8_lossy(&out.stdout).contains(": completed"),
            "{kib} KiB: {}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
}

#[test]
fn a_cmake_project_finds_the_installed_sdk() {
    let _one = serial();
    if Command::new("cmake").arg("--version").output().is_err() {
        assert!(std::env::var("CI").is_err(), "CI installs cmake (.ci/run)");
        eprintln!("cmake is not installed: skipped (.ci/run installs it)");
        return;
    }
    let prefix = install("cmake");
    let dir = prefix.parent().unwrap().join("project");
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(
        dir.join("CMakeLists.txt"),
        format!(
            "cmake_minimum_required(VERSION 3.10)\nproject(pd_hold C)\n\
             find_package(spacehil_fsw 1 REQUIRED)\n\
             add_executable(pd_hold {})\n\
             target_link_libraries(pd_hold spacehil_fsw::spacehil_fsw)\n",
            repo().join("examples/c/pd_hold.c").display()
        ),
    )
    .unwrap();
    let build = dir.join("build");
    ok(
        "cmake configure",
        Command::new("cmake")
            .arg("-S")
            .arg(&dir)
            .arg("-B")
            .arg(&build)
            .arg(format!("-DCMAKE_PREFIX_PATH={}", prefix.display()))
            .output()
            .unwrap(),
    );
    ok(
        "cmake build",
        Command::new("cmake")
            .arg("--build")
            .arg(&build)
            .output()
            .unwrap(),
    );
    let s = run_with(&build.join("pd_hold"), &dir.join("run.mcap"));
    assert_eq!(s["completed"], true, "{s}");
}

#[test]
fn the_header_declares_exactly_what_the_library_exports() {
    let prefix = install("symbols");
    let nm = ok(
        "nm -D",
        Command::new("nm")
            .args(["-D", "--defined-only"])
            .arg(prefix.join("lib/libspacehil_fsw.so"))
            .output()
            .unwrap(),
    );
    let mut exported: Vec<String> = String::from_utf8(nm.stdout)
        .unwrap()
        .lines()
        .filter_map(|l| l.split_whitespace().last())
        .filter(|s| s.starts_with("spacehil_fsw_"))
        .map(String::from)
        .collect();
    let header = std::fs::read_to_string(prefix.join("include/spacehil_fsw.h")).unwrap();
    let mut declared: Vec<String> = header
        .lines()
        .filter(|l| !l.starts_with('#') && !l.trim_start().starts_with('*'))
        .filter_map(|l| {
            let at = l.find("spacehil_fsw_")?;
            let name: String = l[at..]
                .chars()
                .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
                .collect();
            l[at + name.len()..].starts_with('(').then_some(name)
        })
        .collect();
    exported.sort();
    declared.sort();
    assert!(exported.len() >= 11, "{exported:?}");
    assert_eq!(exported, declared);
}

#[test]
fn a_bad_run_id_is_refused_with_the_reason() {
    let prefix = install("badid");
    let c = prefix.parent().unwrap().join("pd_hold");
    build(&prefix, "cc", "-std=c11", "examples/c/pd_hold.c", &c);
    let out = Command::new(&c).arg("no/such run").output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    let text = String::from_utf8_lossy(&out.stderr);
    assert!(
        text.contains("error: pd_hold: open:") && text.contains("run id"),
        "{text}"
    );
    // Nobody there: the handshake gives up after its bound (here 2 s), naming the plant.
    let out = Command::new(&c)
        .env("SPACEHIL_RUN_ID", format!("nobody{}", std::process::id()))
        .env("SPACEHIL_STARTUP_TIMEOUT_S", "2")
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let text = String::from_utf8_lossy(&out.stderr);
    assert!(
        text.contains("handshake") && text.contains("plant"),
        "{text}"
    );
}

#[test]
fn a_tick_through_the_sdk_allocates_only_iceoryx2s_sample_loan() {
    // A plant by hand (no secret: an open run), and this thread its flight software.
    let run_id = format!("sdkalloc{}", std::process::id());
    let mut plant = Command::new(exe())
        .arg("plant")
        .arg("--scenario")
        .arg(repo().join("config/scenarios/motion_sync.toml"))
        .args(["--run-id", &run_id, "--duration", "2"])
        .env_remove("SPACEHIL_RUN_SECRET")
        .spawn()
        .unwrap();
    let id = std::ffi::CString::new(run_id).unwrap();
    let mut h = std::ptr::null_mut();
    let mut hello: Hello = zeroed();
    let (mut m, mut e): (Measurement, End) = (zeroed(), zeroed());
    let mut cmd: Cmd = zeroed();
    let last_error = |h| unsafe {
        std::ffi::CStr::from_ptr(fsw::spacehil_fsw_last_error(h))
            .to_string_lossy()
            .to_string()
    };
    // SAFETY: the handle and the pointers are valid for every call below.
    unsafe {
        assert_eq!(
            fsw::spacehil_fsw_open(&mut h, id.as_ptr()),
            fsw::OK,
            "{}",
            last_error(h)
        );
        let rc = fsw::spacehil_fsw_handshake(h, &mut hello, fsw::DEFAULT_TIMEOUT);
        assert_eq!(rc, fsw::OK, "{}", last_error(h));
        let mut ticks = 0u64;
        let mut before = None;
        loop {
            let got = fsw::spacehil_fsw_next(h, &mut m, &mut e, fsw::DEFAULT_TIMEOUT);
            if got == fsw::END {
                break;
            }
            assert_eq!(got, fsw::MEASUREMENT, "{}", last_error(h));
            if m.header.tick < hello.ticks {
                for i in 0..m.header.n as usize {
                    cmd.joint_effort[i] = -0.5 * m.joint_rate[i];
                }
                assert_eq!(fsw::spacehil_fsw_send_command(h, &cmd), fsw::OK);
            }
            ticks += 1;
            if ticks == 5 {
                before = Some(spacehil_testkit::allocations());
            }
        }
        let after = spacehil_testkit::allocations();
        assert_eq!(e.reason, 0, "the run completed");
        assert!(ticks > 150, "{ticks} ticks");
        // The SDK allocates nothing; iceoryx2 0.10's publisher makes one small shared
        // state (48 bytes) for every sample it loans, here the command of each tick, and
        // once in a while inside a blocking wait (seen once on CI: 195 for 194 commands).
        // Anything per tick in spacehil's code would add `commands` more.
        let commands = (ticks - 5 - 1) as usize;
        let allocations = after - before.unwrap();
        assert!(
            (commands..=commands + 3).contains(&allocations),
            "{allocations} heap allocations in {commands} SDK ticks (one per command is \
             iceoryx2's loan)"
        );
        fsw::spacehil_fsw_close(h);
    }
    assert!(plant.wait().unwrap().success());
}

/// A message filled with zeros (every message is plain old data).
fn zeroed<T: Copy>() -> T {
    // SAFETY: only called for the interface's messages: repr(C), Pod, valid when zeroed.
    unsafe { std::mem::zeroed() }
}

/// `spacehil conformance` of `gnc` (1 s flights): whether it passed, and its JSON verdicts.
fn conformance(gnc: &str, junit: &Path) -> (bool, serde_json::Value) {
    let out = Command::new(exe())
        .current_dir(repo())
        .args([
            "conformance",
            "--duration",
            "1",
            "--json",
            "--force",
            "--gnc-cmd",
            gnc,
        ])
        .arg("--junit")
        .arg(junit)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    let v: serde_json::Value = serde_json::from_str(text.trim()).unwrap_or_else(|e| {
        panic!(
            "conformance of {gnc}: {e}\n{text}\n{}",
            String::from_utf8_lossy(&out.stderr)
        )
    });
    assert_eq!(
        v["passed"],
        out.status.success(),
        "the exit status says it: {v}"
    );
    (out.status.success(), v)
}

fn failed_checks(v: &serde_json::Value) -> Vec<String> {
    v["checks"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|c| c["passed"] == false)
        .map(|c| c["name"].as_str().unwrap().to_string())
        .collect()
}

#[test]
fn conformance_passes_good_flight_software_and_fails_each_bad_one_on_its_check() {
    let _one = serial();
    let prefix = install("conformance");
    let dir = prefix.parent().unwrap().to_path_buf();
    let pd_hold = dir.join("pd_hold");
    build(&prefix, "cc", "-std=c11", "examples/c/pd_hold.c", &pd_hold);
    let pd_hold_cpp = dir.join("pd_hold_cpp");
    build(
        &prefix,
        "c++",
        "-std=c++17",
        "examples/cpp/pd_hold.cpp",
        &pd_hold_cpp,
    );
    let bad = dir.join("misbehaving");
    build(
        &prefix,
        "cc",
        "-std=c11",
        "tests/fixtures/misbehaving.c",
        &bad,
    );
    let junit = dir.join("conformance.xml");
    let ours = format!("{} gnc --scenario {{scenario}} --run-id {{run_id}}", exe());
    for gnc in [
        ours.as_str(),
        pd_hold.to_str().unwrap(),
        pd_hold_cpp.to_str().unwrap(),
    ] {
        let (passed, v) = conformance(gnc, &junit);
        assert!(passed, "{gnc}: {:?}\n{v:#}", failed_checks(&v));
        assert_eq!(v["checks"].as_array().unwrap().len(), 15, "{v}");
        assert!(v["response_time"]["p99_us"].as_f64().unwrap() > 0.0, "{v}");
        // The JUnit file, read by Python's XML parser: a test case per check, none failed.
        let counts = Command::new("python3")
            .arg("-c")
            .arg(
                "import sys, xml.etree.ElementTree as E; r = E.parse(sys.argv[1]).getroot(); \
                 c = r.findall('./testsuite/testcase'); \
                 print(len(c), sum(1 for t in c if t.find('failure') is not None), r.get('failures'))",
            )
            .arg(&junit)
            .output()
            .unwrap();
        assert_eq!(
            String::from_utf8_lossy(&counts.stdout).trim(),
            "15 0 0",
            "{gnc}"
        );
    }
    for (mode, checks) in [
        (
            "ignore_end",
            &["end_completed", "end_fault", "end_peer_lost"][..],
        ),
        ("nondeterministic", &["determinism", "replay"][..]),
        ("late", &["realtime_deadlines", "response_time"][..]),
        ("trusts_stale", &["sensor_faults"][..]),
    ] {
        let (passed, v) = conformance(&format!("{} {mode}", bad.display()), &junit);
        assert!(!passed, "{mode} fails");
        let failed = failed_checks(&v);
        for c in checks {
            assert!(failed.iter().any(|f| f == c), "{mode} fails {c}: {v:#}");
        }
        assert!(
            !failed.iter().any(|f| f == "handshake"),
            "{mode}: {failed:?}"
        );
        let xml = std::fs::read_to_string(&junit).unwrap();
        assert!(xml.contains(&format!("name=\"{}\"", checks[0])) && xml.contains("<failure"));
    }
}
