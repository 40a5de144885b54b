//! The verdicts as JUnit XML, the report CI systems read: one test suite, a test case
//! per check, a failure with the reason for each failed one.

use spacehil_mission::junit::{junit as write, TestCase, TestSuite};

use crate::Check;

/// The verdicts as a JUnit XML document: one test suite, a test case per check.
pub fn junit(checks: &[Check], gnc_cmd: &str) -> String {
    let cases = checks
        .iter()
        .map(|c| TestCase {
            classname: "spacehil.conformance".into(),
            name: c.name.into(),
            seconds: c.seconds,
            failure: (!c.passed).then(|| (c.reason.clone(), String::new())),
            output: if c.passed {
                c.reason.clone()
            } else {
                String::new()
            },
            ..Default::default()
        })
        .collect();
    write(&[TestSuite {
        name: format!("spacehil conformance: {gnc_cmd}"),
        cases,
    }])
}
