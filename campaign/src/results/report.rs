//! The campaign's table and report: `runs.csv` (one row per run) and `report.md`.

use std::fmt::Write as _;
use std::path::Path;

use crate::error::{CampaignError, Result};
use serde_json::Value;

use super::{f, Row};

fn opt(x: Option<f64>) -> String {
    x.map(|v| format!("{v}")).unwrap_or_default()
}

pub(super) fn write_csv(path: &Path, rows: &[Row]) -> Result<()> {
    let n = rows.iter().map(|r| r.peak_joint.len()).max().unwrap_or(0);
    let mut s = String::from(
        "index,seed,status,success,final_e_axial_m,final_e_normal_m,final_e_pos_m,final_e_att_deg,settle_time_s,peak_base_force_n,peak_base_torque_nm,limit_events,peak_contact_force_n,contact_impulse_n_s,first_contact_s",
    );
    let grasp = rows.iter().any(|r| r.grasp.is_some());
    if grasp {
        s.push_str(",grasp_held,grasp_s,grasp_slip_m,peak_finger_force_n,stack_rate_deg_s");
    }
    for j in 0..n {
        let _ = write!(s, ",peak_joint_effort_{j}");
    }
    s.push_str(",reason\n");
    for r in rows {
        let _ = write!(
            s,
            "{},{},{},{},{:?},{:?},{:?},{:?},{},{:?},{:?},{},{},{},{}",
            r.index,
            r.seed,
            r.status,
            r.success,
            r.axial_m,
            r.normal_m,
            r.pos_m,
            r.att_deg,
            opt(r.settle_s),
            r.peak_force_n,
            r.peak_torque_nm,
            r.limit_events,
            opt(r.peak_contact_force_n),
            opt(r.contact_impulse_n_s),
            opt(r.first_contact_s)
        );
        if grasp {
            match &r.grasp {
                Some(g) => {
                    let _ = write!(
                        s,
                        ",{},{},{:?},{:?},{:?}",
                        g.held,
                        opt(g.grasp_s),
                        g.slip_m,
                        g.peak_finger_force_n,
                        g.stack_rate_deg_s
                    );
                }
                None => s.push_str(",,,,,"),
            }
        }
        for j in 0..n {
            let _ = write!(
                s,
                ",{}",
                r.peak_joint
                    .get(j)
                    .map(|x| format!("{x:?}"))
                    .unwrap_or_default()
            );
        }
        let _ = writeln!(
            s,
            ",\"{}\"",
            r.reason.clone().unwrap_or_default().replace('"', "\"\"")
        );
    }
    std::fs::write(path, s).map_err(|e| CampaignError::file(path, e))
}

pub(super) fn write_report(
    dir: &Path,
    s: &Value,
    rows: &[Row],
    plots: &[String],
    plot_error: &Option<String>,
) -> Result<()> {
    let c = &s["campaign"];
    let cr = &s["criterion"];
    let mut r = String::new();
    let _ = writeln!(
        r,
        "# Monte Carlo campaign: {}\n",
        c["scenario_name"].as_str().unwrap_or("?")
    );
    let _ = writeln!(
        r,
        "Scenario `{}` (digest {}), campaign seed {}, {} runs{}. Success is Eq. 7 of *Design of a versatile space manipulator functional engineering simulator for IOS* on the true errors: e_pos < {} m and e_att < {} deg from a settle time no later than {} s to the end of the run.\n",
        c["scenario"].as_str().unwrap_or("?"),
        c["scenario_digest"].as_str().unwrap_or("?"),
        c["seed"],
        s["runs"],
        c["duration_s"].as_f64().map(|d| format!(", {d} s each")).unwrap_or_default(),
        cr["position_m"],
        cr["attitude_deg"],
        cr["settle_by_s"]
    );
    let _ = writeln!(
        r,
        "**Success rate {:.3}** ({} of {}); {} completed, {} failed{}.\n",
        s["success_rate"].as_f64().unwrap_or(0.0),
        s["successes"],
        s["runs"],
        s["completed"],
        s["failed"],
        match s["missing"].as_array().map(|a| a.len()).unwrap_or(0) {
            0 => String::new(),
            m => format!(", {m} missing"),
        }
    );
    let _ = writeln!(
        r,
        "| quantity (completed runs) | mean | std | p95 | max |\n|---|---|---|---|---|"
    );
    for (k, label) in [
        ("final_e_pos_m", "final e_pos [m]"),
        ("final_e_axial_m", "final e_axial [m]"),
        ("final_e_normal_m", "final e_normal [m]"),
        ("final_e_att_deg", "final e_att [deg]"),
        ("settle_time_s", "settle time [s]"),
        ("peak_joint_effort_max", "peak joint effort [N m]"),
        ("peak_base_force_n", "peak base force [N]"),
        ("peak_base_torque_nm", "peak base torque [N m]"),
        ("peak_contact_force_n", "peak contact force [N]"),
        (
            "contact_impulse_n_s",
            "contact impulse on the servicer [N s]",
        ),
        ("first_contact_s", "first contact [s]"),
        ("grasp_s", "grasp made [s]"),
        ("grasp_slip_m", "grasp slip [m]"),
        ("peak_finger_force_n", "peak finger force [N]"),
        ("stack_rate_deg_s", "stack rate at the end [deg/s]"),
    ] {
        let v = &s["statistics"][k];
        if v.is_null() {
            continue;
        }
        let _ = writeln!(
            r,
            "| {label} | {:.4} | {:.4} | {:.4} | {:.4} |",
            f(&v["mean"]),
            f(&v["std"]),
            f(&v["p95"]),
            f(&v["max"])
        );
    }
    r.push('\n');
    if let Some(sens) = s["sensitivity"].as_array().filter(|a| !a.is_empty()) {
        let _ = writeln!(
            r,
            "Which draw drives the outcome: Pearson's r over the completed runs (|r| near 1: strong; with few runs, read with care).\n\n| dispersion | r with settle time | r with final e_pos | r with final e_att |\n|---|---|---|---|"
        );
        let cell = |v: &Value| {
            v.as_f64()
                .map(|x| format!("{x:+.2}"))
                .unwrap_or_else(|| "-".into())
        };
        for d in sens {
            let _ = writeln!(
                r,
                "| {} | {} | {} | {} |",
                d["dispersion"].as_str().unwrap_or("?"),
                cell(&d["r_settle_time"]),
                cell(&d["r_final_e_pos"]),
                cell(&d["r_final_e_att"])
            );
        }
        r.push('\n');
    }
    for p in plots.iter().filter(|p| p.ends_with(".png")) {
        let _ = writeln!(r, "![{p}]({p})\n");
    }
    if let Some(e) = plot_error {
        let _ = writeln!(r, "No plots: {e}\n");
    }
    if let Some(failed) = s["failed_runs"].as_array().filter(|a| !a.is_empty()) {
        let _ = writeln!(r, "## Failed runs\n");
        for f in failed {
            let _ = writeln!(
                r,
                "- run {}: {}",
                f["index"],
                f["reason"].as_str().unwrap_or("?")
            );
        }
        r.push('\n');
    }
    let _ = writeln!(r, "## Runs\n\n| run | seed | status | Eq. 7 | e_pos [cm] | e_att [deg] | settle [s] | peak joint [N m] |\n|---|---|---|---|---|---|---|---|");
    for row in rows {
        let _ = writeln!(
            r,
            "| {} | {} | {} | {} | {:.2} | {:.3} | {} | {:.2} |",
            row.index,
            row.seed,
            row.status,
            if row.success { "PASS" } else { "FAIL" },
            row.pos_m * 100.0,
            row.att_deg,
            row.settle_s
                .map(|t| format!("{t:.2}"))
                .unwrap_or_else(|| "-".into()),
            row.peak_joint.iter().cloned().fold(0.0, f64::max)
        );
    }
    let _ = writeln!(
        r,
        "\nRe-run any of them exactly: `spacehil run --from-mc {} --index K` (add `--log run.mcap` to view it in Foxglove).",
        dir.display()
    );
    std::fs::write(dir.join("report.md"), r)
        .map_err(|e| CampaignError::file(&dir.join("report.md"), e))
}
