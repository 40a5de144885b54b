//! A campaign's outputs from its run records: `summary.json`, `runs.csv`, the plots and
//! `report.md`. Everything here depends only on the records, so a campaign run whole and
//! the same campaign merged from shards give the same files.

use std::fmt::Write as _;
use std::path::Path;

use crate::error::{CampaignError, Result};
use serde_json::{json, Value};
use spacehil_config::Scenario;

use spacehil_plot::{plot_errors, plot_settle_times, Criterion, RunSeries};

use crate::record::{RunRecord, RunStatus};
use crate::{read_json, run_stem, write_json};

mod junit;
mod report;

pub use junit::campaign_junit;

use report::{write_csv, write_report};

/// One run's row.
#[derive(Clone, Debug)]
pub struct Row {
    pub index: u64,
    pub seed: u64,
    pub status: String,
    pub reason: Option<String>,
    pub success: bool,
    pub axial_m: f64,
    pub normal_m: f64,
    pub pos_m: f64,
    pub att_deg: f64,
    pub settle_s: Option<f64>,
    pub peak_joint: Vec<f64>,
    pub peak_force_n: f64,
    pub peak_torque_nm: f64,
    pub limit_events: u64,
    /// Contact (None without `[contact]`): peak normal force [N], impulse on the servicer
    /// [N s], first touch [s] (None: never touched).
    pub peak_contact_force_n: Option<f64>,
    pub contact_impulse_n_s: Option<f64>,
    pub first_contact_s: Option<f64>,
    /// The capture phase (None without `[gnc.grasp]`).
    pub grasp: Option<GraspRow>,
    pub series: Vec<[f64; 4]>,
    /// What the run drew: each dispersion as one number (vectors by their norm).
    pub drawn: Vec<(String, f64)>,
}

/// A run's capture phase: whether the grasp held, when it was made [s], its slip [m], the
/// peak finger force [N] and the stack's rate at the end [deg/s].
#[derive(Clone, Debug)]
pub struct GraspRow {
    pub held: bool,
    pub grasp_s: Option<f64>,
    pub slip_m: f64,
    pub peak_finger_force_n: f64,
    pub stack_rate_deg_s: f64,
}

fn f(v: &Value) -> f64 {
    v.as_f64().unwrap_or(f64::NAN)
}

impl Row {
    fn from_record(r: &RunRecord) -> Row {
        let completed = r.status == RunStatus::Completed;
        let s = r.summary.as_ref();
        let fe = s.map(|s| s.final_error);
        let (axial, normal) = fe.map_or((f64::NAN, f64::NAN), |e| (e.axial_m, e.normal_m));
        let contact = s.and_then(|s| s.contact.as_ref());
        Row {
            index: r.index,
            seed: r.seed,
            status: if completed { "completed" } else { "failed" }.to_string(),
            reason: r.reason.clone(),
            success: s.is_some_and(|s| s.success) && completed,
            axial_m: axial,
            normal_m: normal,
            pos_m: axial.hypot(normal),
            att_deg: fe.map_or(f64::NAN, |e| e.attitude_deg),
            settle_s: s.and_then(|s| s.settle_time_s),
            peak_joint: s.map(|s| s.peak_joint_effort.clone()).unwrap_or_default(),
            peak_force_n: s.map_or(f64::NAN, |s| s.peak_base_force_n),
            peak_torque_nm: s.map_or(f64::NAN, |s| s.peak_base_torque_nm),
            limit_events: s.map_or(0, |s| s.limit_events),
            peak_contact_force_n: contact.map(|c| c.peak_normal_force_n),
            contact_impulse_n_s: contact.map(|c| c.impulse_n_s),
            first_contact_s: contact.and_then(|c| c.first_contact_s),
            grasp: s.and_then(|s| s.grasp.as_ref()).map(|g| GraspRow {
                held: g.held,
                grasp_s: g.grasp_s,
                slip_m: g.slip_m,
                peak_finger_force_n: g.peak_finger_force_n,
                stack_rate_deg_s: g.stack_rate_deg_s,
            }),
            drawn: Vec::new(),
            series: s.map(|s| s.error_series.clone()).unwrap_or_default(),
        }
    }

    fn json(&self) -> Value {
        let mut v = json!({
            "index": self.index, "seed": self.seed, "status": self.status, "reason": self.reason,
            "success": self.success,
            "final_e_axial_m": self.axial_m, "final_e_normal_m": self.normal_m,
            "final_e_pos_m": self.pos_m, "final_e_att_deg": self.att_deg,
            "settle_time_s": self.settle_s,
            "peak_joint_effort": self.peak_joint,
            "peak_joint_effort_max": self.peak_joint.iter().cloned().fold(0.0, f64::max),
            "peak_base_force_n": self.peak_force_n, "peak_base_torque_nm": self.peak_torque_nm,
            "limit_events": self.limit_events,
            "peak_contact_force_n": self.peak_contact_force_n,
            "contact_impulse_n_s": self.contact_impulse_n_s,
            "first_contact_s": self.first_contact_s,
        });
        if let Some(g) = &self.grasp {
            v["grasp_held"] = json!(g.held);
            v["grasp_s"] = json!(g.grasp_s);
            v["grasp_slip_m"] = json!(g.slip_m);
            v["peak_finger_force_n"] = json!(g.peak_finger_force_n);
            v["stack_rate_deg_s"] = json!(g.stack_rate_deg_s);
        }
        v
    }
}

/// Each drawn dispersion as one number: scalars as drawn, vectors by their norm.
fn scalar_draws(drawn: &Value) -> Vec<(String, f64)> {
    let Some(m) = drawn.as_object() else {
        return Vec::new();
    };
    m.iter()
        .filter(|(k, _)| !k.ends_with("azimuth_rad"))
        .filter_map(|(k, v)| match v {
            Value::Array(a) => {
                let n = a.iter().map(|x| f(x).powi(2)).sum::<f64>().sqrt();
                Some((format!("{k} (norm)"), n))
            }
            v => v.as_f64().map(|x| (k.clone(), x)),
        })
        .collect()
}

/// Pearson's correlation of two equally long samples (None if either is constant).
fn correlation(x: &[f64], y: &[f64]) -> Option<f64> {
    let n = x.len() as f64;
    if x.len() < 3 || x.len() != y.len() {
        return None;
    }
    let (mx, my) = (x.iter().sum::<f64>() / n, y.iter().sum::<f64>() / n);
    let sxy: f64 = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
    let sxx: f64 = x.iter().map(|a| (a - mx).powi(2)).sum();
    let syy: f64 = y.iter().map(|b| (b - my).powi(2)).sum();
    (sxx > 0.0 && syy > 0.0).then(|| sxy / (sxx * syy).sqrt())
}

/// For every dispersion, its correlation with the settle time and the final errors over
/// the completed runs: which draw drives the outcome.
fn sensitivity(done: &[&Row]) -> Value {
    let Some(first) = done.first() else {
        return json!([]);
    };
    let names: Vec<String> = first.drawn.iter().map(|(k, _)| k.clone()).collect();
    let mut out = Vec::new();
    for name in names {
        let pick = |r: &Row| r.drawn.iter().find(|(k, _)| *k == name).map(|(_, v)| *v);
        let corr = |g: &dyn Fn(&Row) -> Option<f64>| {
            let pairs: Vec<(f64, f64)> = done
                .iter()
                .filter_map(|r| Some((pick(r)?, g(r)?)))
                .filter(|(a, b)| a.is_finite() && b.is_finite())
                .collect();
            let (x, y): (Vec<f64>, Vec<f64>) = pairs.into_iter().unzip();
            correlation(&x, &y)
        };
        out.push(json!({
            "dispersion": name,
            "r_settle_time": corr(&|r| r.settle_s),
            "r_final_e_pos": corr(&|r| Some(r.pos_m)),
            "r_final_e_att": corr(&|r| Some(r.att_deg)),
        }));
    }
    json!(out)
}

/// Mean, standard deviation, 95th percentile and maximum.
fn stats(xs: &[f64]) -> Value {
    let xs: Vec<f64> = xs.iter().copied().filter(|x| x.is_finite()).collect();
    if xs.is_empty() {
        return json!(null);
    }
    let n = xs.len() as f64;
    let mean = xs.iter().sum::<f64>() / n;
    let std = (xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n).sqrt();
    let mut s = xs.clone();
    s.sort_by(f64::total_cmp);
    let p95 = s[((0.95 * (s.len() - 1) as f64).round()) as usize];
    json!({"mean": mean, "std": std, "p95": p95, "max": s[s.len() - 1], "min": s[0], "n": s.len()})
}

/// What a campaign came to.
pub struct Aggregate {
    pub summary: Value,
    pub plots: Vec<String>,
    pub plot_error: Option<String>,
}

impl Aggregate {
    /// The campaign's summary for the user: success rate, error and settle-time
    /// statistics, failed and missing runs, where the outputs are.
    pub fn text(&self, dir: &Path) -> String {
        let mut out = String::new();
        let s = &self.summary;
        let _ = writeln!(
            out,
            "campaign: {} of {} runs succeeded (success rate {:.3}), {} failed{}",
            s["successes"],
            s["runs"],
            s["success_rate"].as_f64().unwrap_or(0.0),
            s["failed"],
            match s["missing"].as_array().map(|a| a.len()).unwrap_or(0) {
                0 => String::new(),
                m => format!(", {m} missing"),
            }
        );
        let st = &s["statistics"];
        let mut show = |name: &str, unit: &str, v: &Value| {
            if !v.is_null() {
                let _ = writeln!(
                    out,
                    "  {name:<24} mean {:.4} {unit}, p95 {:.4} {unit}, max {:.4} {unit}",
                    f(&v["mean"]),
                    f(&v["p95"]),
                    f(&v["max"])
                );
            }
        };
        show("final e_pos", "m", &st["final_e_pos_m"]);
        show("final e_att", "deg", &st["final_e_att_deg"]);
        show("settle time", "s", &st["settle_time_s"]);
        show("stack rate at the end", "deg/s", &st["stack_rate_deg_s"]);
        show("grasp slip", "m", &st["grasp_slip_m"]);
        if let Some(held) = st["grasp_held"].as_u64() {
            let _ = writeln!(
                out,
                "  grasp held               {held} of {} completed runs",
                s["completed"]
            );
        }
        if let Some(failed) = s["failed_runs"].as_array() {
            for r in failed {
                let _ = writeln!(
                    out,
                    "  run {} failed: {}",
                    r["index"],
                    r["reason"].as_str().unwrap_or("?")
                );
            }
        }
        for m in s["missing"].as_array().into_iter().flatten() {
            let _ = writeln!(
                out,
                "  run {m} not run (the campaign was interrupted, or its shard is not merged)"
            );
        }
        let _ = writeln!(
            out,
            "  outputs in {}: summary.json, runs.csv, report.md{}",
            dir.display(),
            if self.plots.is_empty() {
                String::new()
            } else {
                format!(", {}", self.plots.join(", "))
            }
        );
        if let Some(e) = &self.plot_error {
            let _ = writeln!(out, "  no plots: {e}");
        }
        out
    }
}

/// Reads `dir/runs/*.result.json` and writes the outputs.
/// With `shard = (i, n)`, only the runs k with k mod n = i belong here.
pub fn write_outputs(
    dir: &Path,
    ident: &Value,
    base: &Scenario,
    shard: Option<(u64, u64)>,
) -> Result<Aggregate> {
    let runs = ident["runs"]
        .as_u64()
        .ok_or_else(|| CampaignError::Folder("campaign without runs".to_string()))?;
    let mut rows = Vec::new();
    let mut missing = Vec::new();
    for k in 0..runs {
        let p = dir
            .join("runs")
            .join(format!("{}.result.json", run_stem(k)));
        let ours = shard.is_none_or(|(i, n)| k % n == i);
        if !p.exists() {
            if ours {
                missing.push(k);
            }
            continue;
        }
        let mut row = Row::from_record(&RunRecord::read(&p)?);
        let draw = dir.join("runs").join(format!("{}.json", run_stem(k)));
        if let Ok(d) = read_json(&draw) {
            row.drawn = scalar_draws(&d["drawn"]);
        }
        rows.push(row);
    }
    let sp = &base.spec.success;
    let successes = rows.iter().filter(|r| r.success).count();
    let failed: Vec<&Row> = rows.iter().filter(|r| r.status != "completed").collect();
    let done: Vec<&Row> = rows.iter().filter(|r| r.status == "completed").collect();
    let col = |g: &dyn Fn(&Row) -> Option<f64>| -> Vec<f64> {
        done.iter().filter_map(|r| g(r)).collect()
    };
    let mut statistics = json!({
        "final_e_pos_m": stats(&col(&|r| Some(r.pos_m))),
        "final_e_axial_m": stats(&col(&|r| Some(r.axial_m))),
        "final_e_normal_m": stats(&col(&|r| Some(r.normal_m))),
        "final_e_att_deg": stats(&col(&|r| Some(r.att_deg))),
        "settle_time_s": stats(&col(&|r| r.settle_s)),
        "peak_joint_effort_max": stats(&col(&|r| Some(r.peak_joint.iter().cloned().fold(0.0, f64::max)))),
        "peak_base_force_n": stats(&col(&|r| Some(r.peak_force_n))),
        "peak_base_torque_nm": stats(&col(&|r| Some(r.peak_torque_nm))),
        "peak_contact_force_n": stats(&col(&|r| r.peak_contact_force_n)),
        "contact_impulse_n_s": stats(&col(&|r| r.contact_impulse_n_s)),
        "first_contact_s": stats(&col(&|r| r.first_contact_s)),
    });
    let grasps: Vec<&GraspRow> = done.iter().filter_map(|r| r.grasp.as_ref()).collect();
    if !grasps.is_empty() {
        let g = |v: &dyn Fn(&GraspRow) -> Option<f64>| {
            stats(&grasps.iter().filter_map(|r| v(r)).collect::<Vec<_>>())
        };
        statistics["grasp_held"] = json!(grasps.iter().filter(|r| r.held).count());
        statistics["grasp_s"] = g(&|r| r.grasp_s);
        statistics["grasp_slip_m"] = g(&|r| Some(r.slip_m));
        statistics["peak_finger_force_n"] = g(&|r| Some(r.peak_finger_force_n));
        statistics["stack_rate_deg_s"] = g(&|r| Some(r.stack_rate_deg_s));
    }
    let mut summary = json!({
        "campaign": ident,
        "runs": runs,
        "present": rows.len(),
        "missing": missing,
        "completed": done.len(),
        "failed": failed.len(),
        "successes": successes,
        "success_rate": successes as f64 / shard.map_or(runs, |(i, n)| (0..runs).filter(|k| k % n == i).count() as u64) as f64,
        "criterion": {"position_m": sp.position_m, "attitude_deg": sp.attitude_deg, "settle_by_s": sp.settle_by_s},
        "statistics": statistics,
        "sensitivity": sensitivity(&done),
        "failed_runs": failed.iter().map(|r| json!({"index": r.index, "reason": r.reason})).collect::<Vec<_>>(),
        "per_run": rows.iter().map(Row::json).collect::<Vec<_>>(),
    });
    if let Some((i, n)) = shard {
        summary["shard"] = json!(format!("{i}/{n}"));
        summary["runs_in_shard"] = json!((0..runs).filter(|k| k % n == i).count());
    }
    write_json(&dir.join("summary.json"), &summary)?;
    write_csv(&dir.join("runs.csv"), &rows)?;
    let series: Vec<RunSeries> = done
        .iter()
        .map(|r| RunSeries {
            points: r.series.clone(),
            success: r.success,
            settle_time_s: r.settle_s,
            faults: Vec::new(),
        })
        .collect();
    let mut plots = Vec::new();
    let mut plot_error = None;
    let title = format!(
        "{} — {} runs, campaign seed {}",
        ident["scenario_name"].as_str().unwrap_or("campaign"),
        runs,
        ident["seed"]
    );
    let settles: Vec<f64> = done.iter().filter_map(|r| r.settle_s).collect();
    let criterion = Criterion {
        position_m: sp.position_m,
        attitude_deg: sp.attitude_deg,
        settle_by_s: sp.settle_by_s,
    };
    let drawn = plot_errors(dir, &series, criterion, &title).and_then(|mut p| {
        p.extend(plot_settle_times(dir, &settles, sp.settle_by_s, &title)?);
        Ok(p)
    });
    match drawn {
        Ok(p) => plots = p,
        Err(e) => plot_error = Some(e.to_string()),
    }
    write_report(dir, &summary, &rows, &plots, &plot_error)?;
    Ok(Aggregate {
        summary,
        plots,
        plot_error,
    })
}
