//! The `spacehil` command line as a user runs it: `model`, `dynamics`, `bench dynamics`,
//! and the errors for bad state files.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_spacehil"))
}

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("multibody/tests/data")
        .join(name)
}

fn run(args: &[&str]) -> Output {
    bin().args(args).output().expect("spacehil runs")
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
    for args in [
        vec!["--help"],
        vec!["model", "--help"],
        vec!["dynamics", "--help"],
        vec!["bench", "dynamics", "--help"],
        vec!["bench", "plant", "--help"],
        vec!["check", "--help"],
    ] {
        let o = run(&args);
        assert!(o.status.success(), "{args:?}");
        assert!(stdout(&o).contains("Usage"), "{args:?}");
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
    let dir = tempdir();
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

fn tempdir() -> PathBuf {
    let d = std::env::temp_dir().join(format!(
        "spacehil-cli-{}-{:?}",
        std::process::id(),
        std::thread::current().id()
    ));
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn bad_state_files_get_clear_errors() {
    let dir = tempdir();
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
    let dir = tempdir();
    let p = dir.join("bad_gnc.toml");
    let robots = repo("config/robots");
    std::fs::write(
        &p,
        bad.replace("../robots/", &format!("{}/", robots.display())),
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
    let mut child = bin()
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
        .replace("../robots/", &format!("{}/", robots.display()));
    let line = rk4
        .lines()
        .position(|l| l.starts_with("integrator"))
        .unwrap()
        + 1;
    let dir = tempdir();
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
