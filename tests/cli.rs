//! The `spacehil` command line as a user runs it: `model`, `dynamics`, `bench dynamics`,
//! and the errors for bad state files.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use spacehil_testkit::cli::scratch;
use spacehil_testkit::Edit;

spacehil_testkit::cli_harness!();

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("multibody/tests/data")
        .join(name)
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).to_string()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).to_string()
}

fn reference_inputs() -> serde_json::Value {
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(data("servicer_7dof.json")).unwrap())
            .unwrap();
    r["cases"][0]["inputs"].clone()
}

fn write_state(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn every_command_has_help() {
    let commands: &[&[&str]] = &[
        &[],
        &["model"],
        &["dynamics"],
        &["run"],
        &["montecarlo"],
        &["montecarlo", "merge"],
        &["recorder"],
        &["log"],
        &["log", "info"],
        &["log", "plot"],
        &["log", "export"],
        &["replay"],
        &["replay", "gnc"],
        &["replay", "plant"],
        &["plant"],
        &["gnc"],
        &["gateway"],
        &["conformance"],
        &["check"],
        &["bench"],
        &["bench", "dynamics"],
        &["bench", "bridge"],
        &["bench", "recorder"],
        &["bench", "contact"],
        &["bench", "plant"],
    ];
    for command in commands {
        let args = [*command, &["--help"]].concat();
        let o = run(&args);
        assert!(o.status.success(), "{args:?}");
        let text = stdout(&o);
        assert!(text.contains("Usage"), "{args:?}");
        // Every option says what it is.
        for line in text.lines().filter(|l| l.trim_start().starts_with("--")) {
            let described = line.trim().split_once("  ").is_some();
            let next_described = text
                .lines()
                .skip_while(|l| *l != line)
                .nth(1)
                .is_some_and(|l| l.starts_with("          ") && !l.trim().is_empty());
            assert!(described || next_described, "{args:?}: undocumented {line}");
        }
    }
    // What a campaign cannot do without is marked as required.
    let o = run(&["montecarlo", "--help"]);
    assert!(
        stdout(&o).contains("--out <OUT> <SCENARIO>"),
        "{}",
        stdout(&o)
    );
}

#[test]
fn a_count_of_zero_jobs_is_an_error_not_one() {
    let sc = repo("config/scenarios/motion_sync.toml");
    let out = scratch("cli-a_count_of_zero_jobs_is_an_error_not_one").join("mc");
    let o = run(&[
        "montecarlo",
        sc.to_str().unwrap(),
        "--runs",
        "1",
        "--jobs",
        "0",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("invalid value '0' for '--jobs <JOBS>': must be at least 1"),
        "{}",
        stderr(&o)
    );
    assert!(!out.exists(), "nothing written");
}

/// Numbers a person reads: no float noise (`16.020000000000003`), units that suit the
/// size (`1 ms`, not `1000000 ns`), names rather than code identifiers.
fn assert_readable(what: &str, text: &str) {
    let bytes = text.as_bytes();
    for (i, _) in text.match_indices('.') {
        let decimals = bytes[i + 1..]
            .iter()
            .take_while(|b| b.is_ascii_digit())
            .count();
        let after_digit = i > 0 && bytes[i - 1].is_ascii_digit();
        assert!(
            !(after_digit && decimals > 6),
            "{what}: a number with {decimals} decimals in\n{text}"
        );
    }
    for noise in [
        "GeneralizedAlpha",
        "000000 ns",
        "(completed)",
        "stretch 0.0 Hz",
    ] {
        assert!(!text.contains(noise), "{what}: {noise:?} in\n{text}");
    }
}

#[test]
fn check_and_log_info_print_numbers_for_people() {
    for sc in ["motion_sync", "motion_sync_flexible", "capture_contact"] {
        let path = repo(&format!("config/scenarios/{sc}.toml"));
        let o = run(&["check", path.to_str().unwrap()]);
        assert!(o.status.success(), "{sc}: {}", stderr(&o));
        let text = stdout(&o);
        assert!(
            text.contains("plant step 1 ms, control period 10 ms (10 steps)"),
            "{text}"
        );
        assert_readable(sc, &text);
    }
    let dir = scratch("cli-check_and_log_info_print_numbers_for_peo");
    let log = dir.join("run.mcap");
    let sc = repo("config/scenarios/capture_contact.toml");
    let o = run(&[
        "run",
        sc.to_str().unwrap(),
        "--in-process",
        "--duration",
        "3",
        "--log",
        log.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_readable("run", &stdout(&o));
    let o = run(&["log", "info", log.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = stdout(&o);
    assert!(
        text.contains("dt_ns                  1000000 (1 ms)"),
        "{text}"
    );
    assert!(text.contains("    end            completed\n"), "{text}");
    assert_readable("log info", &text);
    let _ = std::fs::remove_dir_all(&dir);
}

/// The README's paths are in the repository, and its commands name what they need.
#[test]
fn the_readme_shows_the_slurm_job_array_that_ci_submits() {
    // scripts/slurm_local.sh submits this file on a Slurm of its own (in CI): the README's
    // cluster recipe is the tested text, word for word.
    let readme = std::fs::read_to_string(repo("README.md")).unwrap();
    let job = std::fs::read_to_string(repo("scripts/slurm/montecarlo.sbatch")).unwrap();
    assert!(
        readme.contains(&format!("```sh\n{job}```")),
        "README.md does not show scripts/slurm/montecarlo.sbatch as it is"
    );
    assert!(job.contains("#SBATCH --job-name=spacehil-mc --array=0-7"));
}

#[test]
fn the_readme_points_only_inside_the_repository() {
    for doc in [
        "README.md",
        "bridge/README.md",
        "ARCHITECTURE.md",
        "adapters/fprime/README.md",
        "adapters/cfs/README.md",
    ] {
        let text = std::fs::read_to_string(repo(doc)).unwrap();
        let beside = repo(doc).parent().unwrap().to_path_buf();
        assert!(!text.contains("../"), "{doc} points outside the repository");
        // Every `path/with/a/file.ext` in backticks exists.
        for quoted in text.split('`').skip(1).step_by(2) {
            let looks_like_path = !quoted.contains(' ')
                && quoted.contains('/')
                && !quoted.starts_with('/')
                && !quoted.contains('<')
                && !quoted.contains('*')
                && !quoted.contains('{')
                && [
                    ".toml", ".rs", ".json", ".md", ".h", ".hpp", ".c", ".cpp", ".py", ".sh",
                    ".urdf", ".txt", ".fpp", ".ini", ".scr", ".cmake",
                ]
                .iter()
                .any(|e| quoted.ends_with(e));
            // What runs write (target/, a campaign's mc/ and runs/) is not in a clone.
            let output = ["target/", "mc/", "runs/"]
                .iter()
                .any(|o| quoted.starts_with(o));
            if looks_like_path && !output {
                // From the root, the doc's folder, or the crate a table row is about.
                let in_a_crate = std::fs::read_dir(repo(".")).unwrap().flatten().any(|d| {
                    d.path().join(quoted).exists() || d.path().join("src").join(quoted).exists()
                });
                assert!(
                    repo(quoted).exists() || beside.join(quoted).exists() || in_a_crate,
                    "{doc} names {quoted}, which is not there"
                );
            }
        }
        // Examples live in packages: cargo needs `-p` to find them.
        for line in text.lines().filter(|l| l.contains("--example")) {
            assert!(line.contains(" -p "), "{doc}: {line}");
        }
    }
}

#[test]
fn model_prints_tree_and_json() {
    let urdf = data("servicer_7dof.urdf");
    let o = run(&["model", urdf.to_str().unwrap()]);
    assert!(o.status.success());
    let text = stdout(&o);
    assert!(text.contains("6 + 7 = 13 DOF"), "{text}");
    assert!(
        text.contains("ee_link") && text.contains("(fixed)"),
        "{text}"
    );
    let o = run(&["model", urdf.to_str().unwrap(), "--json"]);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["n_dof"], 13);
    assert_eq!(v["joint_order"][0], "joint1");
    assert_eq!(v["links"].as_array().unwrap().len(), 9);
    assert_eq!(v["total_mass"], 585.0);
}

#[test]
fn dynamics_prints_every_quantity() {
    let dir = scratch("cli-dynamics_prints_every_quantity");
    let state = write_state(&dir, "s.json", &reference_inputs().to_string());
    let urdf = data("servicer_7dof.urdf");
    let o = run(&[
        "dynamics",
        urdf.to_str().unwrap(),
        "--state",
        state.to_str().unwrap(),
        "--link",
        "ee_link",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    for k in [
        "H",
        "C",
        "C_u",
        "udot_fd",
        "tau_id",
        "kinetic_energy",
        "momentum",
        "system_com",
        "links",
    ] {
        assert!(!v[k].is_null(), "missing {k}");
    }
    assert_eq!(v["H"].as_array().unwrap().len(), 13);
    assert_eq!(v["links"]["ee_link"]["J"].as_array().unwrap().len(), 6);
    assert_eq!(v["links"]["ee_link"]["J"][0].as_array().unwrap().len(), 13);
    assert!(v["links"]["link3"]["J"].is_null(), "J only for --link");
    assert_eq!(v["links"].as_object().unwrap().len(), 9);
}

#[test]
fn bad_state_files_get_clear_errors() {
    let dir = scratch("cli-bad_state_files_get_clear_errors");
    let urdf = data("servicer_7dof.urdf");
    let base = reference_inputs();
    let mut short = base.clone();
    short["qm"].as_array_mut().unwrap().pop();
    let mut skewed = base.clone();
    skewed["R0"][0][0] = serde_json::json!(0.9);
    let mut typo = base.clone();
    typo["qdot"] = serde_json::json!([0.0]);
    let mut missing = base.clone();
    missing.as_object_mut().unwrap().remove("u0");
    let mut string = base.clone();
    string["r0"][1] = serde_json::json!("x");
    let nan_text = base.to_string().replacen("\"r0\":[", "\"r0\":[NaN,", 1);
    let cases: Vec<(&str, String, &str)> = vec![
        (
            "short.json",
            short.to_string(),
            "key \"qm\": expected 7 numbers (joint order: joint1, joint2",
        ),
        (
            "skewed.json",
            skewed.to_string(),
            "key \"R0\": not a rotation matrix",
        ),
        ("typo.json", typo.to_string(), "unknown key \"qdot\""),
        ("missing.json", missing.to_string(), "missing key \"u0\""),
        (
            "string.json",
            string.to_string(),
            "key \"r0\"[1]: expected a finite number",
        ),
        ("nan.json", nan_text, "nan.json:1: not valid JSON"),
    ];
    for (name, text, want) in cases {
        let p = write_state(&dir, name, &text);
        let o = run(&[
            "dynamics",
            urdf.to_str().unwrap(),
            "--state",
            p.to_str().unwrap(),
        ]);
        assert!(!o.status.success(), "{name} accepted");
        let err = stderr(&o);
        assert!(err.contains(want), "{name}: {err}");
        assert!(
            err.contains(name),
            "{name}: error does not name the file: {err}"
        );
        assert_eq!(err.lines().count(), 1, "{name}: one-line error: {err}");
    }
    let p = write_state(&dir, "ok.json", &base.to_string());
    let o = run(&[
        "dynamics",
        urdf.to_str().unwrap(),
        "--state",
        p.to_str().unwrap(),
        "--link",
        "hand",
    ]);
    assert!(
        stderr(&o).contains("--link hand: no such link"),
        "{}",
        stderr(&o)
    );
    let o = run(&[
        "dynamics",
        "/nonexistent.urdf",
        "--state",
        p.to_str().unwrap(),
    ]);
    assert!(
        stderr(&o).contains("/nonexistent.urdf: cannot read the URDF file"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn bench_reports_ns_per_call() {
    let urdf = data("servicer_7dof.urdf");
    let o = run(&[
        "bench",
        "dynamics",
        urdf.to_str().unwrap(),
        "--json",
        "--repeats",
        "1",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    for k in ["fd_ns", "id_ns", "h_ns", "cu_ns"] {
        assert!(v[k].as_f64().unwrap() > 0.0, "{k}");
    }
}

fn repo(p: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(p)
}

#[test]
fn check_accepts_shipped_scenarios_and_names_bad_lines() {
    for sc in [
        "config/scenarios/motion_sync.toml",
        "config/scenarios/gripper_sync.toml",
    ] {
        let o = run(&["check", repo(sc).to_str().unwrap()]);
        assert!(o.status.success(), "{sc}: {}", stderr(&o));
        assert!(stdout(&o).contains(": ok"), "{}", stdout(&o));
    }
    let bad = repo("config/tests/bad_scenarios/unknown_key.toml");
    let o = run(&["check", bad.to_str().unwrap()]);
    assert!(!o.status.success());
    let err = stderr(&o);
    assert!(
        err.contains("unknown_key.toml:4: key `run.dt`: unknown field `dt`"),
        "{err}"
    );
}

/// `check` builds the flight software too: a mistake in `[gnc]` is found before a run,
/// with the file, the line and the key.
#[test]
fn check_names_a_bad_gnc_table_by_file_line_and_key() {
    let text = std::fs::read_to_string(repo("config/scenarios/motion_sync.toml")).unwrap();
    let table = text.find("\n[gnc]").expect("a [gnc] table") + 1;
    let at = table + text[table..].find('\n').unwrap() + 1;
    let line = text[..at].lines().count() + 1;
    let bad = format!(
        "{}joint_target = {{ jointX = 1.0 }}\n{}",
        &text[..at],
        &text[at..]
    );
    let dir = scratch("cli-check_names_a_bad_gnc_table_by_file_line");
    let p = dir.join("bad_gnc.toml");
    let robots = repo("config/robots");
    std::fs::write(
        &p,
        bad.edit("../robots/", &format!("{}/", robots.display())),
    )
    .unwrap();
    let o = run(&["check", p.to_str().unwrap()]);
    assert!(!o.status.success());
    let err = stderr(&o);
    let expected =
        format!("bad_gnc.toml:{line}: key `gnc.joint_target.jointX`: no joint of that name");
    assert!(err.contains(&expected), "{err}");
    let good = run(&[
        "check",
        repo("config/scenarios/motion_sync.toml").to_str().unwrap(),
    ]);
    assert!(
        stdout(&good).contains("  gnc        MotionSync task"),
        "{}",
        stdout(&good)
    );
}

#[test]
fn bench_plant_reports_ns_per_step() {
    let sc = repo("config/scenarios/gripper_sync.toml");
    let o = run(&[
        "bench",
        "plant",
        sc.to_str().unwrap(),
        "--json",
        "--repeats",
        "1",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(v["step_ns"].as_f64().unwrap() > 0.0);
    assert_eq!(v["n_dof"], 15, "the gripper robot: 6 + 7 + 2 fingers");
}

#[test]
fn a_log_never_overwrites_an_input_or_an_existing_file_unasked() {
    let scenario = Path::new(env!("CARGO_MANIFEST_DIR")).join("config/scenarios/motion_sync.toml");
    let s = scenario.to_str().unwrap();
    let before = std::fs::read(&scenario).unwrap();
    let o = run(&[
        "run",
        s,
        "--in-process",
        "--duration",
        "0.1",
        "--log",
        s,
        "--force",
    ]);
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("that is an input of the run"),
        "{}",
        stderr(&o)
    );
    let robot = Path::new(env!("CARGO_MANIFEST_DIR")).join("config/robots/servicer.urdf");
    let o = run(&[
        "run",
        s,
        "--in-process",
        "--duration",
        "0.1",
        "--log",
        robot.to_str().unwrap(),
    ]);
    assert!(
        stderr(&o).contains("that is an input of the run"),
        "{}",
        stderr(&o)
    );
    assert_eq!(
        std::fs::read(&scenario).unwrap(),
        before,
        "the scenario was overwritten"
    );
    let dir = std::env::temp_dir().join(format!("spacehil-cli-force-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let log = dir.join("run.mcap");
    std::fs::write(&log, b"precious").unwrap();
    let l = log.to_str().unwrap();
    let o = run(&["run", s, "--in-process", "--duration", "0.1", "--log", l]);
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("the file exists; add --force"),
        "{}",
        stderr(&o)
    );
    assert_eq!(std::fs::read(&log).unwrap(), b"precious");
    let o = run(&[
        "run",
        s,
        "--in-process",
        "--duration",
        "0.1",
        "--log",
        l,
        "--force",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_ne!(std::fs::read(&log).unwrap(), b"precious");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn output_into_a_closed_pipe_ends_quietly() {
    use std::os::unix::process::ExitStatusExt;
    let scenario = Path::new(env!("CARGO_MANIFEST_DIR")).join("config/scenarios/motion_sync.toml");
    let dir = std::env::temp_dir().join(format!("spacehil-cli-pipe-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let log = dir.join("run.mcap");
    let o = run(&[
        "run",
        scenario.to_str().unwrap(),
        "--in-process",
        "--duration",
        "5",
        "--log",
        log.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    // `spacehil log export F --topic /truth --csv | head -c 1`: megabytes of CSV, and the
    // reader goes away after one byte.
    let mut child = Command::new(exe())
        .args([
            "log",
            "export",
            log.to_str().unwrap(),
            "--topic",
            "/truth",
            "--csv",
        ])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut first = [0u8; 1];
    std::io::Read::read_exact(child.stdout.as_mut().unwrap(), &mut first).unwrap();
    drop(child.stdout.take());
    let out = child.wait_with_output().unwrap();
    let err = stderr(&out);
    assert!(!err.contains("panicked"), "{err}");
    assert!(
        out.status.success() || out.status.signal() == Some(13),
        "{:?}: {err}",
        out.status
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// RK4 is refused for flexible links it cannot carry at the scenario's step, with the
/// stiffest mode and the step that would do.
#[test]
fn check_refuses_rk4_for_stiff_flexible_links() {
    let text = std::fs::read_to_string(repo("config/scenarios/motion_sync_flexible.toml")).unwrap();
    let robots = repo("config/robots");
    let rk4 = text
        .replacen("[run]\n", "[run]\nintegrator = \"rk4\"\n", 1)
        .edit("../robots/", &format!("{}/", robots.display()));
    let line = rk4
        .lines()
        .position(|l| l.starts_with("integrator"))
        .unwrap()
        + 1;
    let dir = scratch("cli-check_refuses_rk4_for_stiff_flexible_lin");
    let p = dir.join("flex_rk4.toml");
    std::fs::write(&p, rk4).unwrap();
    let o = run(&["check", p.to_str().unwrap()]);
    assert!(!o.status.success());
    let err = stderr(&o);
    assert!(
        err.contains(&format!(
            "flex_rk4.toml:{line}: key `run.integrator`: rk4 cannot carry the flexible links"
        )) && err.contains("expected integrator = \"generalized_alpha\" or run.dt_ns <="),
        "{err}"
    );
}
