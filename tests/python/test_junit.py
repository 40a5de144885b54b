"""The JUnit verdicts of `spacehil run --junit` and `spacehil montecarlo --junit`, read as a
CI system reads them: with `junitparser` (what the result counts and failure elements say)
and with `xml.etree` (the properties of each test case)."""

import os
import subprocess
import tempfile
import xml.etree.ElementTree as ET

from junitparser import Failure, JUnitXml

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
BIN = os.environ.get("SPACEHIL_BIN", os.path.join(ROOT, "target", "release", "spacehil"))
SCENARIO = os.path.join(ROOT, "config", "scenarios", "motion_sync.toml")


def spacehil(*args):
    out = subprocess.run([BIN, *args], capture_output=True, text=True, timeout=600)
    return out


def cases(path):
    xml = JUnitXml.fromfile(path)
    return [case for suite in xml for case in suite]


def properties(path):
    root = ET.parse(path).getroot()
    return [
        {p.get("name"): p.get("value") for p in case.iter("property")}
        for case in root.iter("testcase")
    ]


def test_a_passing_run_is_one_passed_case_with_its_criteria():
    d = tempfile.mkdtemp(prefix="spacehil-junit-")
    path = os.path.join(d, "pass.xml")
    out = spacehil("run", SCENARIO, "--junit", path)
    assert out.returncode == 0, out.stdout + out.stderr
    [case] = cases(path)
    assert case.is_passed, case.result
    assert case.classname == "spacehil.run"
    [props] = properties(path)
    assert set(props) == {"completed", "settled_by_s", "position_m", "attitude_deg"}
    assert all(v.startswith("PASS: ") for v in props.values()), props


def test_a_run_that_misses_its_criteria_is_a_failed_case_naming_them():
    d = tempfile.mkdtemp(prefix="spacehil-junit-")
    path = os.path.join(d, "fail.xml")
    # 2 s of a 60 s approach: it completes, but cannot have settled.
    out = spacehil("run", SCENARIO, "--duration", "2", "--junit", path)
    assert out.returncode == 0, out.stdout + out.stderr
    [case] = cases(path)
    assert not case.is_passed
    [failure] = [r for r in case.result if isinstance(r, Failure)]
    assert "settled_by_s: not settled" in failure.message, failure.message
    [props] = properties(path)
    assert props["completed"].startswith("PASS: ")
    assert props["settled_by_s"].startswith("FAIL: ")


def test_a_run_that_fails_to_start_still_leaves_a_failed_case():
    d = tempfile.mkdtemp(prefix="spacehil-junit-")
    path = os.path.join(d, "dead.xml")
    out = spacehil(
        "run", SCENARIO, "--duration", "1", "--gnc-cmd", "exit 3", "--junit", path
    )
    assert out.returncode != 0
    [case] = cases(path)
    [failure] = [r for r in case.result if isinstance(r, Failure)]
    assert failure.message.startswith("the run failed: "), failure.message


def test_a_campaign_is_a_case_per_run():
    d = tempfile.mkdtemp(prefix="spacehil-junit-mc-")
    path = os.path.join(d, "campaign.xml")
    out = spacehil(
        "montecarlo", SCENARIO, "--runs", "3", "--duration", "2", "--no-logs",
        "--out", os.path.join(d, "c"), "--junit", path,
    )
    assert out.returncode == 0, out.stdout + out.stderr
    got = cases(path)
    assert [c.name for c in got] == ["run 00000", "run 00001", "run 00002"]
    # 2 s runs complete but miss Eq. 7: every case a failure, each with its seed.
    assert all(not c.is_passed for c in got)
    props = properties(path)
    assert len({p["seed"] for p in props}) == 3, props
    xml = JUnitXml.fromfile(path)
    [suite] = list(xml)
    assert (suite.tests, suite.failures) == (3, 3)
