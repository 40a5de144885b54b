//! A campaign as JUnit XML for CI: one test case per run, each with its scenario's
//! `[success]` criteria as properties and a failure when it failed or missed one.

use std::path::Path;

use spacehil_config::Scenario;
use spacehil_mission::junit::{junit, TestCase, TestSuite};
use spacehil_mission::verdict::test_case;

use crate::error::{CampaignError, Result};
use crate::record::RunRecord;
use crate::{read_json, run_stem};

/// The campaign in folder `dir` (of scenario `base`) as a JUnit document: a case per run
/// of this folder (its shard's), a run not done yet a failure that says so.
pub fn campaign_junit(dir: &Path, base: &Scenario) -> Result<String> {
    let ident = read_json(&dir.join("campaign.json"))?;
    let runs = ident["runs"]
        .as_u64()
        .ok_or_else(|| CampaignError::Folder("campaign.json names no runs".to_string()))?;
    let shard = ident["shard"].as_str().and_then(|s| {
        let (i, n) = s.split_once('/')?;
        Some((i.parse::<u64>().ok()?, n.parse::<u64>().ok()?))
    });
    let scenario = ident["scenario"].as_str().unwrap_or("scenario");
    let mut cases = Vec::new();
    for k in (0..runs).filter(|k| shard.is_none_or(|(i, n)| k % n == i)) {
        let stem = run_stem(k);
        let path = dir.join("runs").join(format!("{stem}.result.json"));
        let name = format!("run {stem}");
        let case = if !path.exists() {
            TestCase {
                classname: "spacehil.montecarlo".into(),
                name,
                failure: Some((
                    "not run (the campaign was stopped before it)".into(),
                    String::new(),
                )),
                ..Default::default()
            }
        } else {
            let r = RunRecord::read(&path)?;
            let mut c = match &r.summary {
                Some(s) => test_case("spacehil.montecarlo", &name, &base.spec.success, s),
                None => TestCase {
                    classname: "spacehil.montecarlo".into(),
                    name,
                    ..Default::default()
                },
            };
            if let Some(why) = &r.reason {
                c.failure = Some((format!("the run failed: {why}"), String::new()));
            }
            c.seconds = r.wall_s;
            c.properties.insert(0, ("seed".into(), r.seed.to_string()));
            c
        };
        cases.push(case);
    }
    Ok(junit(&[TestSuite {
        name: format!("spacehil montecarlo: {scenario}, {runs} runs"),
        cases,
    }]))
}
