//! The verdicts as JUnit XML, the report CI systems read: one test suite, a test case
//! per check, a failure with the reason for each failed one.

use std::fmt::Write as _;

use crate::Check;

/// Characters XML text and attributes cannot hold as they are.
fn xml_escape(s: &str) -> String {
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

/// The verdicts as a JUnit XML document: one test suite, a test case per check.
pub fn junit(checks: &[Check], gnc_cmd: &str) -> String {
    let failures = checks.iter().filter(|c| !c.passed).count();
    let total: f64 = checks.iter().map(|c| c.seconds).sum();
    let mut out = String::from("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
    let _ = writeln!(
        out,
        "<testsuites tests=\"{}\" failures=\"{failures}\" time=\"{total:.3}\">",
        checks.len()
    );
    let _ = writeln!(
        out,
        "  <testsuite name=\"spacehil conformance: {}\" tests=\"{}\" failures=\"{failures}\" \
         errors=\"0\" time=\"{total:.3}\">",
        xml_escape(gnc_cmd),
        checks.len()
    );
    for c in checks {
        let _ = write!(
            out,
            "    <testcase classname=\"spacehil.conformance\" name=\"{}\" time=\"{:.3}\"",
            c.name, c.seconds
        );
        if c.passed {
            let _ = writeln!(
                out,
                ">\n      <system-out>{}</system-out>\n    </testcase>",
                xml_escape(&c.reason)
            );
        } else {
            let _ = writeln!(
                out,
                ">\n      <failure message=\"{}\"/>\n    </testcase>",
                xml_escape(&c.reason)
            );
        }
    }
    out.push_str("  </testsuite>\n</testsuites>\n");
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn junit_escapes_what_xml_cannot_hold() {
        let checks = [
            Check {
                name: "handshake",
                passed: true,
                reason: "joined <fast> & \"well\"".into(),
                seconds: 0.5,
            },
            Check {
                name: "determinism",
                passed: false,
                reason: "digests a\u{1}b differ".into(),
                seconds: 1.0,
            },
        ];
        let x = junit(&checks, "./gnc --x '1'");
        assert!(x.contains("tests=\"2\" failures=\"1\""), "{x}");
        assert!(
            x.contains("joined &lt;fast&gt; &amp; &quot;well&quot;"),
            "{x}"
        );
        assert!(
            x.contains("<failure message=\"digests a b differ\"/>"),
            "{x}"
        );
        assert!(x.contains("./gnc --x &apos;1&apos;"), "{x}");
    }
}
