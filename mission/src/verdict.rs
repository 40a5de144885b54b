//! A run's verdict against its scenario's `[success]` criteria, one criterion at a time:
//! what `--junit` reports (each criterion a property, the failed ones in the failure).

use spacehil_config::SuccessSpec;

use crate::junit::TestCase;
use crate::RunSummary;

/// One criterion of `[success]`: its name, whether the run met it, and what was measured
/// against what.
#[derive(Clone, Debug, PartialEq)]
pub struct Criterion {
    pub name: &'static str,
    pub met: bool,
    pub measured: String,
}

/// The criteria of `spec` on the run `s`, in the order the scenario states them; the run
/// passes when it meets every one (this is `RunSummary::success`).
pub fn criteria(spec: &SuccessSpec, s: &RunSummary) -> Vec<Criterion> {
    let fe = &s.final_error;
    let position = fe.axial_m.hypot(fe.normal_m);
    let mut out = vec![
        Criterion {
            name: "completed",
            met: s.completed,
            measured: format!("{} of {} ticks", s.ticks_done, s.ticks_total),
        },
        Criterion {
            name: "settled_by_s",
            met: s.completed && s.settle_time_s.is_some_and(|t| t <= spec.settle_by_s),
            measured: match s.settle_time_s {
                Some(t) => format!("settled at {t:.2} s (by {:.2} s)", spec.settle_by_s),
                None => format!("not settled at the end (by {:.2} s)", spec.settle_by_s),
            },
        },
        Criterion {
            name: "position_m",
            met: position < spec.position_m,
            measured: format!(
                "final position error {position:.4} m (tolerance {:.4} m)",
                spec.position_m
            ),
        },
        Criterion {
            name: "attitude_deg",
            met: fe.attitude_deg < spec.attitude_deg,
            measured: format!(
                "final attitude error {:.3} deg (tolerance {:.3} deg)",
                fe.attitude_deg, spec.attitude_deg
            ),
        },
    ];
    let grasp = s.grasp.as_ref();
    if spec.grasp_held {
        out.push(Criterion {
            name: "grasp_held",
            met: grasp.is_some_and(|g| g.held),
            measured: match grasp {
                Some(g) if g.held => "the grasp held to the end".into(),
                Some(_) => "the grasp did not hold to the end".into(),
                None => "no grasp in this run".into(),
            },
        });
    }
    if let Some(max) = spec.stack_rate_deg_s {
        out.push(Criterion {
            name: "stack_rate_deg_s",
            met: grasp.is_some_and(|g| g.stack_rate_deg_s < max),
            measured: match grasp {
                Some(g) => format!(
                    "stack rate at the end {:.3} deg/s (below {max:.3} deg/s)",
                    g.stack_rate_deg_s
                ),
                None => "no grasp in this run".into(),
            },
        });
    }
    out
}

/// The run as one JUnit test case `name` of class `classname`: each criterion a property
/// (`PASS: ...` or `FAIL: ...`), a failure naming what was not met (or why the run failed),
/// and the summary's end in its output.
pub fn test_case(classname: &str, name: &str, spec: &SuccessSpec, s: &RunSummary) -> TestCase {
    let all = criteria(spec, s);
    let properties = all
        .iter()
        .map(|c| {
            let verdict = if c.met { "PASS" } else { "FAIL" };
            (c.name.to_string(), format!("{verdict}: {}", c.measured))
        })
        .collect();
    let unmet: Vec<String> = all
        .iter()
        .filter(|c| !c.met)
        .map(|c| format!("{}: {}", c.name, c.measured))
        .collect();
    let failure = match &s.error {
        Some(e) => Some((format!("the run failed: {}", e.message), unmet.join("\n"))),
        None if !s.success => Some((
            format!("[success] not met: {}", unmet.join("; ")),
            String::new(),
        )),
        None => None,
    };
    TestCase {
        classname: classname.into(),
        name: name.into(),
        seconds: s.wall_s,
        properties,
        failure,
        output: format!(
            "{}; {} of {} ticks, {:.2} s simulated; stream digest {:016x}",
            s.end, s.ticks_done, s.ticks_total, s.sim_s, s.stream_digest
        ),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(settle: Option<f64>, position: f64) -> RunSummary {
        RunSummary {
            completed: true,
            end: "completed".into(),
            ticks_done: 100,
            ticks_total: 100,
            settle_time_s: settle,
            final_error: crate::FinalError {
                axial_m: position,
                normal_m: 0.0,
                attitude_deg: 1.0,
            },
            success: settle.is_some(),
            ..Default::default()
        }
    }

    #[test]
    fn a_run_that_meets_every_criterion_has_no_failure() {
        let c = test_case("k", "n", &SuccessSpec::default(), &run(Some(20.0), 0.01));
        assert_eq!(c.failure, None);
        assert_eq!(c.properties.len(), 4);
        assert!(c.properties.iter().all(|(_, v)| v.starts_with("PASS: ")));
    }

    #[test]
    fn an_unmet_criterion_is_named_in_the_failure() {
        let c = test_case("k", "n", &SuccessSpec::default(), &run(None, 0.2));
        let (message, _) = c.failure.expect("a failure");
        assert!(message.contains("settled_by_s: not settled"), "{message}");
        assert!(
            message.contains("position_m: final position error 0.2000 m"),
            "{message}"
        );
        assert!(!message.contains("attitude_deg"), "{message}");
    }
}
