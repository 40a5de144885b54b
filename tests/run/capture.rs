//! The capture phase end to end, as processes: the shipped `capture_grasp.toml` grasps the
//! tumbling target's post, holds it and detumbles the stack; a post too thin for the
//! fingers is missed, and the verdict says so.

use std::path::Path;
use std::process::Command;

use super::{exe, unique};

/// A run of `capture_grasp.toml` as processes: its summary JSON, what it printed, and what
/// `log info` says of its log.
fn capture_run(
    tag: &str,
    overrides: &str,
    duration_s: &str,
) -> (serde_json::Value, String, String) {
    let sc = Path::new(env!("CARGO_MANIFEST_DIR")).join("config/scenarios/capture_grasp.toml");
    let dir = std::env::temp_dir().join(unique(tag));
    std::fs::create_dir_all(&dir).unwrap();
    let ov = dir.join("overrides.json");
    std::fs::write(&ov, overrides).unwrap();
    let json = dir.join("summary.json");
    let log = dir.join("capture.mcap");
    let out = Command::new(exe())
        .args([
            "run",
            sc.to_str().unwrap(),
            "--duration",
            duration_s,
            "--overrides",
            ov.to_str().unwrap(),
            "--summary-json",
            json.to_str().unwrap(),
            "--log",
            log.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout).to_string();
    assert!(
        out.status.success(),
        "{text}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    let info = Command::new(exe())
        .args(["log", "info", log.to_str().unwrap()])
        .output()
        .unwrap();
    let info = String::from_utf8_lossy(&info.stdout).to_string();
    let _ = std::fs::remove_dir_all(&dir);
    (v, text, info)
}

#[test]
fn the_capture_grasp_scenario_grasps_holds_and_detumbles_the_stack() {
    let (v, text, info) = capture_run("grasp", "{}", "120");
    let g = &v["grasp"];
    eprintln!("{text}");
    let grasp_s = g["grasp_s"].as_f64().expect("grasped");
    // The approach ends at 41.5 s; the fingers close from 42.5 s at 1 cm/s over 3.5 cm.
    assert!(grasp_s > 42.5 && grasp_s < 50.0, "grasped at {grasp_s} s");
    assert_eq!(g["held"], true, "held to the end");
    assert_eq!(g["finger_off_ticks"], 0);
    let slip = g["slip_m"].as_f64().unwrap();
    assert!(slip < 0.01, "the post stays in the hand: {slip} m");
    // Force-limited fingers: 60 N each, the contact's transients a few percent over.
    let peak = g["peak_finger_force_n"].as_f64().unwrap();
    assert!(
        peak > 50.0 && peak < 66.0,
        "squeezed at the limit: {peak} N"
    );
    let rate = g["stack_rate_deg_s"].as_f64().unwrap();
    assert!(
        rate < 0.1,
        "detumbled from 2.5 deg/s: {rate} deg/s at the end"
    );
    assert!(g["peak_effort_fraction"].as_f64().unwrap() <= 1.0);
    assert_eq!(v["success"], true, "{text}");
    assert_eq!(v["limit_events"], 0);
    assert!(
        text.contains("capture    every finger on the target at"),
        "{text}"
    );
    // The flight software detects the grasp from its encoders and torque sensors after
    // the fingers stopped on the post (its telemetry's phase, which the recorder reads).
    let detected = g["detected_s"].as_f64().expect("detected");
    assert!(
        detected > grasp_s && detected < grasp_s + 10.0,
        "detected at {detected} s"
    );
    let said = format!("grasp detected by the flight software at {detected:.2} s");
    assert!(text.contains(&said), "{text}");
    assert!(text.contains("held to the end"), "{text}");
    // The log's own summary, from the recorder's observation of the same stream.
    assert!(info.contains("success        PASS"), "{info}");
    assert!(info.contains("held to the end: yes"), "{info}");
}

#[test]
fn a_post_too_thin_for_the_fingers_is_missed_and_the_run_fails() {
    // 3 cm across: the fingers (6 cm apart when closed) close on nothing, the flight
    // software sees them pass its minimum and opens them again.
    let (v, text, info) = capture_run(
        "miss",
        r#"{"target.features[0].size_m": [0.04, 0.03, 0.10]}"#,
        "60",
    );
    let g = &v["grasp"];
    assert!(g["grasp_s"].is_null(), "no grasp: {g}");
    assert_eq!(g["held"], false);
    assert_eq!(v["success"], false, "the capture criteria fail: {text}");
    assert!(text.contains("no grasp"), "{text}");
    assert!(g["detected_s"].is_null(), "never detected: {g}");
    assert!(
        info.contains("every finger on the target at none, grasp detected by the flight software at none, held to the end: no"),
        "{info}"
    );
}
