//! Monte Carlo campaigns end to end: every output written, a run re-run exactly from the
//! campaign folder, shards merged equal to the whole campaign, process groups equal to
//! threads, and bad input refused.

use std::path::{Path, PathBuf};
use std::process::Command;

use spacehil_testkit::cli::{shipped, text};
use spacehil_testkit::Edit;

spacehil_testkit::cli_harness!();

fn scenario() -> String {
    shipped("motion_sync").display().to_string()
}

fn scratch(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("spacehil-mc-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn json(p: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

fn campaign(dir: &Path, extra: &[&str]) {
    let sc = scenario();
    let mut args = vec![
        "montecarlo",
        &sc,
        "--runs",
        "4",
        "--seed",
        "11",
        "--duration",
        "20",
        "--out",
        dir.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    let o = run(&args);
    assert!(o.status.success(), "{}", text(&o));
}

#[test]
fn a_small_in_process_campaign_writes_every_output_and_reruns_exactly() {
    let d = scratch("small");
    campaign(&d, &["--jobs", "2", "--in-process"]);
    let s = json(&d.join("summary.json"));
    assert_eq!(s["runs"], 4);
    assert_eq!(s["completed"], 4);
    assert_eq!(s["failed"], 0);
    let rate = s["success_rate"].as_f64().unwrap();
    assert!(
        rate > 0.7,
        "20 s runs of the default scenario settle: {rate}"
    );
    let per_run = s["per_run"].as_array().unwrap();
    assert_eq!(per_run.len(), 4);
    for (k, r) in per_run.iter().enumerate() {
        assert_eq!(r["index"], k);
        for f in [
            "final_e_pos_m",
            "final_e_att_deg",
            "settle_time_s",
            "success",
            "peak_joint_effort_max",
            "peak_base_force_n",
        ] {
            assert!(r.get(f).is_some(), "{f} in {r}");
        }
        assert!(r["peak_joint_effort_max"].as_f64().unwrap() > 0.0);
    }
    // The draws differ from run to run, and each is on file with its seed.
    let d0 = json(&d.join("runs/00000.json"));
    let d1 = json(&d.join("runs/00001.json"));
    assert_ne!(d0["seed"], d1["seed"]);
    assert_ne!(
        d0["drawn"]["target_rate_scale"],
        d1["drawn"]["target_rate_scale"]
    );
    assert_eq!(
        d0["drawn"]["joint_positions_deg"].as_array().unwrap().len(),
        7
    );
    let csv = std::fs::read_to_string(d.join("runs.csv")).unwrap();
    assert_eq!(csv.lines().count(), 5);
    assert!(csv.starts_with("index,seed,status,success,final_e_axial_m"));
    for p in ["errors.png", "settle_times.png"] {
        let b = std::fs::read(d.join(p)).unwrap();
        assert_eq!(&b[..8], b"\x89PNG\r\n\x1a\n", "{p}");
    }
    for p in ["errors.svg", "settle_times.svg"] {
        assert!(
            std::fs::read_to_string(d.join(p)).unwrap().contains("<svg"),
            "{p}"
        );
    }
    let sens = s["sensitivity"].as_array().unwrap();
    assert_eq!(sens.len(), 8, "one row per dispersion: {sens:?}");
    assert!(sens
        .iter()
        .any(|x| x["dispersion"] == "target_rate_scale" && x["r_settle_time"].is_number()));
    let report = std::fs::read_to_string(d.join("report.md")).unwrap();
    assert!(report.contains("Which draw drives the outcome"));
    assert!(
        report.contains("Success rate") && report.contains("errors.png"),
        "{report}"
    );
    for k in 0..4 {
        assert!(d.join(format!("logs/0000{k}.mcap")).exists());
    }

    // Run 2 again from the folder: the same stream, the same log bytes.
    let again = d.join("again.mcap");
    let o = run(&[
        "run",
        "--from-mc",
        d.to_str().unwrap(),
        "--index",
        "2",
        "--log",
        again.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(
        text(&o).contains("identical to run 2 of the campaign"),
        "{}",
        text(&o)
    );
    assert!(
        std::fs::read(&again).unwrap() == std::fs::read(d.join("logs/00002.mcap")).unwrap(),
        "the re-run's log equals the campaign's"
    );
    let o = run(&["run", "--from-mc", d.to_str().unwrap(), "--index", "9"]);
    assert!(!o.status.success());
    assert!(text(&o).contains("no run 9"), "{}", text(&o));
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn shards_merged_equal_the_whole_campaign_and_process_groups_equal_threads() {
    let whole = scratch("whole");
    campaign(&whole, &["--jobs", "2", "--in-process", "--no-logs"]);
    assert!(!whole.join("logs").exists());
    let (a, b) = (scratch("shard0"), scratch("shard1"));
    campaign(&a, &["--shard", "0/2", "--no-logs", "--jobs", "2"]);
    campaign(&b, &["--shard", "1/2", "--no-logs"]);
    let sa = json(&a.join("summary.json"));
    assert_eq!(sa["shard"], "0/2");
    assert_eq!(sa["per_run"].as_array().unwrap().len(), 2);
    assert_eq!(sa["per_run"][1]["index"], 2);
    let merged = scratch("merged");
    let o = run(&[
        "montecarlo",
        "merge",
        a.to_str().unwrap(),
        b.to_str().unwrap(),
        "--out",
        merged.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let (m, w) = (
        std::fs::read_to_string(merged.join("summary.json")).unwrap(),
        std::fs::read_to_string(whole.join("summary.json")).unwrap(),
    );
    assert!(
        m == w,
        "merged shards (process groups) equal the whole campaign (threads):\n{m}\n---\n{w}"
    );
    // A shard of another campaign is refused.
    let other = scratch("other");
    let sc = scenario();
    let o = run(&[
        "montecarlo",
        &sc,
        "--runs",
        "2",
        "--seed",
        "12",
        "--duration",
        "1",
        "--no-logs",
        "--in-process",
        "--out",
        other.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let o = run(&[
        "montecarlo",
        "merge",
        a.to_str().unwrap(),
        other.to_str().unwrap(),
        "--out",
        scratch("bad").to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    assert!(text(&o).contains("another campaign"), "{}", text(&o));
    for p in [whole, a, b, merged, other] {
        let _ = std::fs::remove_dir_all(p);
    }
}

#[test]
fn bad_campaign_input_is_refused_clearly() {
    let sc = scenario();
    let d = scratch("bad-input");
    let ds = d.to_str().unwrap();
    let o = run(&[
        "montecarlo",
        &sc,
        "--runs",
        "2",
        "--shard",
        "2/2",
        "--out",
        ds,
    ]);
    assert!(!o.status.success());
    assert!(
        text(&o).contains("--shard 2/2: expected I/N with 0 <= I < N"),
        "{}",
        text(&o)
    );
    let o = run(&["montecarlo", &sc, "--runs", "0", "--out", ds]);
    assert!(!o.status.success());
    assert!(text(&o).contains("at least one run"), "{}", text(&o));
    let o = run(&["montecarlo", &sc, "--runs", "2"]);
    assert!(!o.status.success());
    assert!(
        text(&o).contains("the following required arguments were not provided:\n  --out <OUT>"),
        "{}",
        text(&o)
    );
    std::fs::create_dir_all(&d).unwrap();
    std::fs::write(d.join("something"), "x").unwrap();
    let o = run(&["montecarlo", &sc, "--runs", "2", "--out", ds]);
    assert!(!o.status.success());
    assert!(text(&o).contains("not empty"), "{}", text(&o));
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_run_whose_draw_breaks_the_scenario_is_listed_as_failed_with_why() {
    let d = scratch("breaks");
    std::fs::create_dir_all(&d).unwrap();
    let robot = Path::new(env!("CARGO_MANIFEST_DIR")).join("config/robots/servicer.urdf");
    let wide: String = std::fs::read_to_string(scenario())
        .unwrap()
        .lines()
        .map(|l| {
            if l.starts_with("robot = ") {
                format!("robot = \"{}\"", robot.display())
            } else if l.starts_with("gnc_mass_scale") {
                "gnc_mass_scale = { normal = [0.0, 1.0] }  # half the draws are negative".into()
            } else {
                l.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join("\n");
    let sc = d.join("wide.toml");
    std::fs::write(&sc, wide).unwrap();
    let out = d.join("out");
    let o = run(&[
        "montecarlo",
        sc.to_str().unwrap(),
        "--runs",
        "6",
        "--seed",
        "11",
        "--duration",
        "1",
        "--in-process",
        "--no-logs",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let s = json(&out.join("summary.json"));
    let failed = s["failed_runs"].as_array().unwrap();
    assert!(!failed.is_empty() && failed.len() < 6, "{s}");
    assert_eq!(
        s["per_run"].as_array().unwrap().len(),
        6,
        "failed runs are kept"
    );
    for f in failed {
        let why = f["reason"].as_str().unwrap();
        assert!(
            why.contains("gnc.mass_scale") && why.contains("expected"),
            "{why}"
        );
    }
    assert!(
        text(&o).contains("failed: its dispersed values break the scenario"),
        "{}",
        text(&o)
    );
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn an_interrupted_campaign_keeps_what_was_done_and_resumes() {
    let d = scratch("interrupt");
    let sc = scenario();
    let args = [
        "montecarlo",
        &sc,
        "--runs",
        "6",
        "--seed",
        "5",
        "--duration",
        "20",
        "--no-logs",
        "--out",
        d.to_str().unwrap(),
    ];
    let child = Command::new(exe())
        .args(args)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let first = d.join("runs/00000.result.json");
    let t = std::time::Instant::now();
    while !first.exists() {
        assert!(
            t.elapsed() < std::time::Duration::from_secs(60),
            "no run finished"
        );
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    assert!(Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap()
        .success());
    let out = child.wait_with_output().unwrap();
    assert!(!out.status.success());
    let t = text(&out);
    assert!(t.contains("interrupted") && t.contains("resumes"), "{t}");
    let s = json(&d.join("summary.json"));
    assert!(s["successes"].as_u64().unwrap() >= 1, "{s}");
    // The same command again finishes the campaign; it equals one run straight through.
    let o = run(&args);
    assert!(o.status.success(), "{}", text(&o));
    let whole = scratch("straight");
    let o = run(&[
        "montecarlo",
        &sc,
        "--runs",
        "6",
        "--seed",
        "5",
        "--duration",
        "20",
        "--no-logs",
        "--in-process",
        "--jobs",
        "2",
        "--out",
        whole.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(
        std::fs::read(d.join("summary.json")).unwrap()
            == std::fs::read(whole.join("summary.json")).unwrap(),
        "resumed = straight through"
    );
    let _ = std::fs::remove_dir_all(&d);
    let _ = std::fs::remove_dir_all(&whole);
}

#[test]
fn a_flexible_campaign_disperses_the_beam_and_a_run_reruns_from_it() {
    let sc = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("config/scenarios/motion_sync_flexible.toml")
        .display()
        .to_string();
    let dir = scratch("mcflex");
    let o = run(&[
        "montecarlo",
        &sc,
        "--runs",
        "2",
        "--jobs",
        "2",
        "--duration",
        "1",
        "--in-process",
        "--no-logs",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let r = json(&dir.join("runs/00001.json"));
    let k_damp = r["drawn"]["flex_damping_scale"].as_f64().unwrap();
    let k_stiff = r["drawn"]["flex_stiffness_scale"].as_f64().unwrap();
    let ov = &r["overrides"];
    // (serde_json's default parser may be 1 ulp off; the overrides themselves are exact.)
    let close = |key: &str, b: f64| (ov[key].as_f64().unwrap() / b - 1.0).abs() < 1e-15;
    assert!(close("flex[0].damping_ratio", 0.05 * k_damp));
    assert!(close("flex[0].youngs_modulus_pa", 100e9 * k_stiff));
    assert!(close("flex[0].shear_modulus_pa", 20e9 * k_stiff));
    let s = json(&dir.join("summary.json"));
    assert_eq!(s["runs"], 2);
    assert!(
        s["sensitivity"].to_string().contains("flex_damping_scale"),
        "{s}"
    );
    // The run again from the campaign, through the overrides of the beam's entries.
    let again = run(&[
        "run",
        "--from-mc",
        dir.to_str().unwrap(),
        "--index",
        "1",
        "--in-process",
    ]);
    assert!(again.status.success(), "{}", text(&again));
    assert!(
        text(&again).contains("identical to run 1 of the campaign"),
        "{}",
        text(&again)
    );
}

#[test]
fn a_contact_campaign_disperses_the_contact_law_and_reports_contact() {
    let sc = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("config/scenarios/capture_contact.toml")
        .display()
        .to_string();
    let dir = scratch("mccontact");
    let o = run(&[
        "montecarlo",
        &sc,
        "--runs",
        "2",
        "--jobs",
        "2",
        "--duration",
        "1",
        "--in-process",
        "--no-logs",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let r = json(&dir.join("runs/00001.json"));
    let ov = &r["overrides"];
    let drawn = &r["drawn"];
    let close = |key: &str, b: f64| (ov[key].as_f64().unwrap() / b - 1.0).abs() < 1e-15;
    assert!(close(
        "contact.law.stiffness",
        1e6 * drawn["contact_stiffness_scale"].as_f64().unwrap()
    ));
    let mu = drawn["contact_friction_scale"].as_f64().unwrap();
    assert!(close("contact.law.friction_static", 0.3 * mu));
    assert!(close("contact.law.friction_dynamic", 0.2 * mu));
    let e = drawn["contact_restitution"].as_f64().unwrap();
    assert!((0.2..=0.8).contains(&e) && close("contact.law.restitution", e));
    let s = json(&dir.join("summary.json"));
    let run1 = &s["per_run"][1];
    assert_eq!(
        run1["peak_contact_force_n"], 0.0,
        "1 s in: nothing touches yet"
    );
    assert!(run1["first_contact_s"].is_null());
    assert!(
        s["sensitivity"].to_string().contains("contact_restitution"),
        "{s}"
    );
    let csv = std::fs::read_to_string(dir.join("runs.csv")).unwrap();
    assert!(csv
        .lines()
        .next()
        .unwrap()
        .contains(",peak_contact_force_n,contact_impulse_n_s,first_contact_s,"));
}

/// The motion-sync scenario with `extra` lines added to `[montecarlo.dispersions]`, its
/// robot named by absolute path, written into `dir`.
fn with_dispersions(dir: &Path, extra: &str) -> PathBuf {
    let robot = Path::new(env!("CARGO_MANIFEST_DIR")).join("config/robots/servicer.urdf");
    let text = std::fs::read_to_string(scenario())
        .unwrap()
        .edit(
            "\"../robots/servicer.urdf\"",
            &format!("\"{}\"", robot.display()),
        )
        .edit(
            "[montecarlo.dispersions]\n",
            &format!("[montecarlo.dispersions]\n{extra}\n"),
        );
    let p = dir.join("dispersed.toml");
    std::fs::write(&p, text).unwrap();
    p
}

/// The target's inertia and the orbit's eccentricity are dispersions too: each draw lands
/// in the run's overrides (the inertia scaled exactly, the eccentricity drawn in range)
/// and the runs complete; a name spacehil does not know is refused with its line.
#[test]
fn target_inertia_and_orbit_eccentricity_are_dispersed() {
    let d = scratch("inertia-ecc");
    std::fs::create_dir_all(&d).unwrap();
    let sc = with_dispersions(
        &d,
        "target_inertia_scale = { uniform = [2.0, 2.0] }\norbit_eccentricity = { uniform = [0.01, 0.05] }",
    );
    let out = d.join("out");
    let o = run(&[
        "montecarlo",
        sc.to_str().unwrap(),
        "--runs",
        "3",
        "--seed",
        "5",
        "--duration",
        "1",
        "--in-process",
        "--no-logs",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    // The shipped target gives no inertia_kg_m2: a 1000 kg cylinder, r 1 m, L 3 m.
    let (m, r, l): (f64, f64, f64) = (1000.0, 1.0, 3.0);
    let transverse = m * (3.0 * r * r + l * l) / 12.0;
    let axial = m * r * r / 2.0;
    let mut eccentricities = Vec::new();
    for k in 0..3 {
        let draw = json(&out.join("runs").join(format!("{k:05}.json")));
        let ov = &draw["overrides"];
        let inertia: Vec<f64> = ov["target.inertia_kg_m2"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect();
        assert_eq!(
            inertia,
            vec![2.0 * transverse, 2.0 * transverse, 2.0 * axial]
        );
        let e = ov["orbit.eccentricity"].as_f64().unwrap();
        assert!((0.01..=0.05).contains(&e), "{e}");
        assert_eq!(draw["drawn"]["orbit_eccentricity"].as_f64(), Some(e));
        eccentricities.push(e);
        let result = json(&out.join("runs").join(format!("{k:05}.result.json")));
        assert_eq!(result["status"], "completed", "{result}");
    }
    assert!(
        eccentricities[0] != eccentricities[1],
        "each run draws its own"
    );
    // An unknown name: refused by check and by montecarlo, with file, line and key.
    let bad = with_dispersions(&d, "target_colour_scale = { uniform = [1.0, 2.0] }");
    let line = std::fs::read_to_string(&bad)
        .unwrap()
        .lines()
        .position(|l| l.starts_with("target_colour_scale"))
        .unwrap()
        + 1;
    for args in [
        vec!["check", bad.to_str().unwrap()],
        vec![
            "montecarlo",
            bad.to_str().unwrap(),
            "--runs",
            "1",
            "--out",
            out.to_str().unwrap(),
        ],
    ] {
        let o = run(&args);
        assert!(!o.status.success());
        let expected = format!(
            "dispersed.toml:{line}: key `montecarlo.dispersions.target_colour_scale`: unknown field `target_colour_scale`, expected one of"
        );
        assert!(text(&o).contains(&expected), "{}", text(&o));
    }
    let _ = std::fs::remove_dir_all(&d);
}

/// The default campaign (its 20 runs, the full 60 s) with the adaptive integrator (the
/// default) and with the fixed 1 ms RK4 step: every run's verdict is the same and its settle
/// time within 0.01 s (one tick).
#[test]
fn the_adaptive_integrator_keeps_every_verdict_of_the_fixed_step() {
    let d = scratch("verdicts");
    std::fs::create_dir_all(&d).unwrap();
    let shipped = scenario();
    let robot = Path::new(&shipped).with_file_name("../robots/servicer.urdf");
    let fixed = d.join("fixed.toml");
    let with_rk4 = std::fs::read_to_string(&shipped)
        .unwrap()
        .edit("[run]\n", "[run]\nintegrator = \"rk4\"\n")
        .edit(
            "\"../robots/servicer.urdf\"",
            &format!("\"{}\"", robot.display()),
        );
    std::fs::write(&fixed, with_rk4).unwrap();
    let per_run = |sc: &str, out: &Path| {
        let o = run(&[
            "montecarlo",
            sc,
            "--seed",
            "11",
            "--jobs",
            "2",
            "--in-process",
            "--no-logs",
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", text(&o));
        json(&out.join("summary.json"))["per_run"]
            .as_array()
            .unwrap()
            .clone()
    };
    let adaptive = per_run(&shipped, &d.join("adaptive"));
    let rk4 = per_run(fixed.to_str().unwrap(), &d.join("fixed"));
    assert_eq!(adaptive.len(), 20);
    let mut worst: f64 = 0.0;
    for (a, f) in adaptive.iter().zip(&rk4) {
        assert_eq!(a["success"], f["success"], "run {}: {a} vs {f}", a["index"]);
        match (a["settle_time_s"].as_f64(), f["settle_time_s"].as_f64()) {
            (Some(x), Some(y)) => worst = worst.max((x - y).abs()),
            (x, y) => assert_eq!(x, y, "run {}: settled in one only", a["index"]),
        }
    }
    eprintln!("20 runs: the same verdicts, settle times at most {worst:.3} s apart");
    assert!(worst <= 0.01 + 1e-9, "settle times {worst} s apart");
}
