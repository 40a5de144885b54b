//! `spacehil log plot`: the run's errors, and its flexible links, contact and capture
//! phase where it has them, as PNG and SVG.

use std::path::Path;

use anyhow::{anyhow, Result};
use spacehil_config::Scenario;
use spacehil_interface::{Truth, CONTACT_BODY_TARGET};
use spacehil_multibody as mb;
use spacehil_plot::{
    plot_errors, plot_panels, plot_timing, Criterion, RunSeries, TimePanels, TimingSeries,
};
use spacehil_recorder::Log;

/// `spacehil log plot`: the run's true end-effector errors against time, with the
/// thresholds, as `errors.png` and `errors.svg` in `out` (default: `<log>_plots/`).
pub fn plot(path: &Path, out: Option<&Path>) -> Result<()> {
    let log = Log::read(path)?;
    let truths: Vec<spacehil_interface::Truth> = log.decoded("/truth")?;
    if truths.is_empty() {
        return Err(anyhow!("{}: no Truth samples to plot", path.display()));
    }
    let scratch = std::env::temp_dir().join(format!("spacehil-plot-{}", std::process::id()));
    let scenario = spacehil_recorder::recorded::extract_inputs(&log, &scratch)
        .map_err(|e| e.to_string())
        .and_then(|p| Scenario::from_file(&p).map_err(|e| e.to_string()));
    // The fingers' links, while the log's robot is extracted.
    let fingers = scenario.as_ref().ok().and_then(finger_links);
    let _ = std::fs::remove_dir_all(&scratch);
    let spec = scenario
        .map_err(|e| anyhow!("the log's scenario: {e}"))?
        .spec;
    let faults = fault_intervals(&truths, &spec.faults);
    let sp = spec.success;
    let points: Vec<[f64; 4]> = truths
        .iter()
        .map(|t| {
            [
                t.header.t_ns as f64 * 1e-9,
                t.ee_error_axial_m,
                t.ee_error_normal_m,
                t.ee_error_attitude_rad.to_degrees(),
            ]
        })
        .collect();
    let success = log
        .summary()
        .and_then(|s| s.get("success"))
        .is_some_and(|s| s == "PASS");
    let settle_time_s = log
        .summary()
        .and_then(|s| s.get("settle_time_s"))
        .and_then(|t| t.parse::<f64>().ok());
    let dir = match out {
        Some(d) => d.to_path_buf(),
        None => {
            let stem = path
                .file_stem()
                .map(|s| s.to_string_lossy().to_string())
                .unwrap_or_default();
            path.with_file_name(format!("{stem}_plots"))
        }
    };
    std::fs::create_dir_all(&dir).map_err(|e| anyhow!("{}: {e}", dir.display()))?;
    let run_id = log
        .run()
        .and_then(|r| r.get("run_id").cloned())
        .unwrap_or_default();
    let criterion = Criterion {
        position_m: sp.position_m,
        attitude_deg: sp.attitude_deg,
        settle_by_s: sp.settle_by_s,
    };
    let series = RunSeries {
        points,
        success,
        settle_time_s,
        faults,
    };
    let files = plot_errors(&dir, &[series], criterion, &run_id)?;
    let mut files = files;
    let n_flex = truths[0].n_flex_links as usize;
    if n_flex > 0 {
        let tips = spec.flex.iter().take(n_flex).enumerate();
        let flex = TimePanels {
            title: format!("Flexible links — {run_id}"),
            panels: vec![
                (
                    "tip deflection [µm]".into(),
                    tips.map(|(i, f)| (f.link.clone(), 2 + i)).collect(),
                ),
                (
                    "end-effector offset from the rigid arm [µm]".into(),
                    vec![("end-effector".into(), 1)],
                ),
            ],
            points: truths
                .iter()
                .map(|t| {
                    let mut p = vec![t.header.t_ns as f64 * 1e-9, t.ee_flex_offset_m * 1e6];
                    for d in t.flex_tip_deflection_m[..3 * n_flex].chunks(3) {
                        p.push((d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt() * 1e6);
                    }
                    p
                })
                .collect(),
        };
        files.extend(plot_panels(&dir, "flex", &flex)?);
    }
    if spec.contact.is_some() {
        let norm = |v: &[f64]| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        let contact = TimePanels {
            title: format!("Contact — {run_id}"),
            panels: vec![
                (
                    "normal force [N]".into(),
                    vec![("largest since the previous tick".into(), 1)],
                ),
                (
                    "penetration [mm]".into(),
                    vec![("deepest contact at the tick".into(), 2)],
                ),
                ("speed [mm/s]".into(), vec![("target CoM in O".into(), 3)]),
            ],
            points: truths
                .iter()
                .map(|t| {
                    let n = (t.n_contacts as usize).min(t.contact_penetration_m.len());
                    let depth = t.contact_penetration_m[..n]
                        .iter()
                        .fold(0.0f64, |a, &b| a.max(b));
                    vec![
                        t.header.t_ns as f64 * 1e-9,
                        t.contact_peak_normal_force_n,
                        depth * 1e3,
                        norm(&t.target_velocity_o) * 1e3,
                    ]
                })
                .collect(),
        };
        files.extend(plot_panels(&dir, "contact", &contact)?);
    }
    if let Some(timing) = timing_series(&log, &run_id)? {
        files.extend(plot_timing(&dir, &timing)?);
    }
    if let Some(fingers) = &fingers {
        files.extend(plot_panels(
            &dir,
            "capture",
            &capture_panels(&truths, fingers, &run_id),
        )?);
    }
    for f in files {
        println!("{}", dir.join(f).display());
    }
    if let Some(why) = &log.truncated {
        eprintln!(
            "warning: {}: {why}; plotted what was readable",
            path.display()
        );
    }
    Ok(())
}

/// The run's timing from `/timing`, when the log keeps it (realtime, or `--log-timing`).
fn timing_series(log: &Log, run_id: &str) -> Result<Option<TimingSeries>> {
    if log.channel("/timing").is_none() {
        return Ok(None);
    }
    let period_ns = log
        .run()
        .and_then(|r| r.get("control_period_ns"))
        .and_then(|p| p.parse::<f64>().ok())
        .unwrap_or(0.0);
    let mut points = Vec::new();
    let mut realtime = false;
    for m in log.on("/timing") {
        let v: serde_json::Value = serde_json::from_slice(&m.data)
            .map_err(|e| anyhow!("a /timing message is not JSON: {e}"))?;
        let tick = v["tick"].as_f64().unwrap_or(0.0);
        let wake = v["wake_late_us"].as_f64().unwrap_or(0.0);
        realtime |= wake > 0.0;
        points.push([
            tick * period_ns * 1e-9,
            v["response_us"].as_f64().unwrap_or(f64::NAN),
            wake,
        ]);
    }
    Ok(Some(TimingSeries {
        title: format!("Timing on the wall clock — {run_id}"),
        points,
        realtime,
    }))
}

/// With `[gnc.grasp]`: each finger's name and link index in the log's robot.
fn finger_links(s: &Scenario) -> Option<Vec<(String, u32)>> {
    let grasp = s.spec.gnc.grasp.as_ref()?;
    let model = mb::Model::from_urdf_file(&s.robot_path).ok()?;
    grasp
        .fingers
        .iter()
        .map(|name| {
            let link = model.joint(model.joint_id(name)?).child_link;
            Some((model.link(link).name.clone(), link.0 as u32))
        })
        .collect()
}

/// The capture phase against time: each finger's normal force on the target (its contact
/// points summed) and the target's and the base's angular rates.
fn capture_panels(truths: &[Truth], fingers: &[(String, u32)], run_id: &str) -> TimePanels {
    let norm = |v: &[f64]| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    let n_f = fingers.len();
    let points = truths
        .iter()
        .map(|t| {
            let mut p = vec![t.header.t_ns as f64 * 1e-9];
            let n = (t.n_contacts as usize).min(t.contact_penetration_m.len());
            for (_, link) in fingers {
                let force: f64 = (0..n)
                    .filter(|&i| {
                        t.contact_body_a[i] == *link && t.contact_body_b[i] == CONTACT_BODY_TARGET
                    })
                    .map(|i| {
                        let (f, nrm) = (
                            &t.contact_force_o[3 * i..3 * i + 3],
                            &t.contact_normal_o[3 * i..3 * i + 3],
                        );
                        (f[0] * nrm[0] + f[1] * nrm[1] + f[2] * nrm[2]).abs()
                    })
                    .sum();
                p.push(force);
            }
            p.push(norm(&t.target_rate_t).to_degrees());
            p.push(norm(&t.base_rate_b).to_degrees());
            p
        })
        .collect();
    TimePanels {
        title: format!("Capture — {run_id}"),
        panels: vec![
            (
                "finger normal force [N]".into(),
                fingers
                    .iter()
                    .enumerate()
                    .map(|(i, (name, _))| (name.clone(), 1 + i))
                    .collect(),
            ),
            (
                "angular rate [deg/s]".into(),
                vec![
                    ("target".into(), 1 + n_f),
                    ("servicer base".into(), 2 + n_f),
                ],
            ),
        ],
        points,
    }
}

/// Each interval a scenario's fault was active, from the Truth's `faults_active` bits:
/// `(begin_s, end_s, what)`, an interval still open at the log's end closing there.
fn fault_intervals(
    truths: &[Truth],
    faults: &[spacehil_config::FaultSpec],
) -> Vec<(f64, f64, String)> {
    let mut out = Vec::new();
    for (i, f) in faults.iter().enumerate().take(64) {
        let mut begin = None;
        for t in truths {
            let t_s = t.header.t_ns as f64 * 1e-9;
            match (t.faults_active & (1 << i) != 0, begin) {
                (true, None) => begin = Some(t_s),
                (false, Some(b)) => {
                    out.push((b, t_s, f.describe()));
                    begin = None;
                }
                _ => {}
            }
        }
        if let (Some(b), Some(last)) = (begin, truths.last()) {
            out.push((b, last.header.t_ns as f64 * 1e-9, f.describe()));
        }
    }
    out
}
