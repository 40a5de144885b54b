//! JUnit XML, the report CI systems read (Jenkins, GitLab, GitHub actions, pytest's
//! readers): test suites of test cases, each with its properties, its output, and a
//! failure element when it failed.

use std::fmt::Write as _;

/// One test case.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TestCase {
    pub classname: String,
    pub name: String,
    pub seconds: f64,
    /// Name and value pairs (written as the case's `<properties>`).
    pub properties: Vec<(String, String)>,
    /// Why it failed (the failure element's message, and its text when there is more).
    pub failure: Option<(String, String)>,
    /// What it said (its `<system-out>`).
    pub output: String,
}

/// A suite of test cases.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TestSuite {
    pub name: String,
    pub cases: Vec<TestCase>,
}

/// Characters XML text and attributes cannot hold as they are.
pub fn xml_escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            c if (c as u32) < 0x20 && !matches!(c, '\t' | '\n' | '\r') => out.push(' '),
            c => out.push(c),
        }
    }
    out
}

fn failures(s: &TestSuite) -> usize {
    s.cases.iter().filter(|c| c.failure.is_some()).count()
}

fn seconds(s: &TestSuite) -> f64 {
    s.cases.iter().map(|c| c.seconds).sum()
}

/// The suites as one JUnit XML document.
pub fn junit(suites: &[TestSuite]) -> String {
    let tests: usize = suites.iter().map(|s| s.cases.len()).sum();
    let failed: usize = suites.iter().map(failures).sum();
    let time: f64 = suites.iter().map(seconds).sum();
    let mut out = String::from("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
    let _ = writeln!(
        out,
        "<testsuites tests=\"{tests}\" failures=\"{failed}\" time=\"{time:.3}\">"
    );
    for s in suites {
        let _ = writeln!(
            out,
            "  <testsuite name=\"{}\" tests=\"{}\" failures=\"{}\" errors=\"0\" time=\"{:.3}\">",
            xml_escape(&s.name),
            s.cases.len(),
            failures(s),
            seconds(s)
        );
        for c in &s.cases {
            write_case(&mut out, c);
        }
        out.push_str("  </testsuite>\n");
    }
    out.push_str("</testsuites>\n");
    out
}

fn write_case(out: &mut String, c: &TestCase) {
    let _ = writeln!(
        out,
        "    <testcase classname=\"{}\" name=\"{}\" time=\"{:.3}\">",
        xml_escape(&c.classname),
        xml_escape(&c.name),
        c.seconds
    );
    if !c.properties.is_empty() {
        out.push_str("      <properties>\n");
        for (k, v) in &c.properties {
            let _ = writeln!(
                out,
                "        <property name=\"{}\" value=\"{}\"/>",
                xml_escape(k),
                xml_escape(v)
            );
        }
        out.push_str("      </properties>\n");
    }
    match &c.failure {
        Some((message, text)) if text.is_empty() => {
            let _ = writeln!(out, "      <failure message=\"{}\"/>", xml_escape(message));
        }
        Some((message, text)) => {
            let _ = writeln!(
                out,
                "      <failure message=\"{}\">{}</failure>",
                xml_escape(message),
                xml_escape(text)
            );
        }
        None => {}
    }
    if !c.output.is_empty() {
        let _ = writeln!(
            out,
            "      <system-out>{}</system-out>",
            xml_escape(&c.output)
        );
    }
    out.push_str("    </testcase>\n");
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn junit_escapes_what_xml_cannot_hold_and_counts_failures() {
        let suite = TestSuite {
            name: "s <1>".into(),
            cases: vec![
                TestCase {
                    classname: "c".into(),
                    name: "handshake".into(),
                    seconds: 0.5,
                    properties: vec![("a&b".into(), "\"x\"".into())],
                    output: "joined <fast> & \"well\"".into(),
                    ..Default::default()
                },
                TestCase {
                    classname: "c".into(),
                    name: "determinism".into(),
                    seconds: 1.0,
                    failure: Some(("digests a\u{1}b differ".into(), String::new())),
                    ..Default::default()
                },
            ],
        };
        let x = junit(&[suite]);
        assert!(x.contains("<testsuites tests=\"2\" failures=\"1\""), "{x}");
        assert!(
            x.contains("name=\"s &lt;1&gt;\" tests=\"2\" failures=\"1\""),
            "{x}"
        );
        assert!(
            x.contains("joined &lt;fast&gt; &amp; &quot;well&quot;"),
            "{x}"
        );
        assert!(
            x.contains("<property name=\"a&amp;b\" value=\"&quot;x&quot;\"/>"),
            "{x}"
        );
        assert!(
            x.contains("<failure message=\"digests a b differ\"/>"),
            "{x}"
        );
    }
}
