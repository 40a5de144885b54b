"""The Python API (`pip install ./python`) against the command line it shares its code with:
the same stream digest, summary and log bytes as `spacehil run`, the same campaign summary
as `spacehil montecarlo`, `read_log` against the independent `mcap` reader, validation
errors with file, line and key, and `dynamics` against Pinocchio on random robots.
"""

import json
import os
import subprocess
import tempfile
import threading

import numpy as np
import pinocchio as pin
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

import spacehil
from test_dynamics_oracle import Mapping, check_dynamics, random_robot, random_state

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
BIN = os.environ.get("SPACEHIL_BIN", os.path.join(ROOT, "target", "release", "spacehil"))
SCENARIO = os.path.join(ROOT, "config", "scenarios", "motion_sync.toml")
CONTACT = os.path.join(ROOT, "config", "scenarios", "capture_contact.toml")
GRASP = os.path.join(ROOT, "config", "scenarios", "capture_grasp.toml")


def cli(*args):
    out = subprocess.run([BIN, *args], capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stdout + out.stderr
    return out


def cli_summary(*args):
    with tempfile.TemporaryDirectory() as d:
        path = os.path.join(d, "s.json")
        cli("run", *args, "--summary-json", path)
        with open(path) as f:
            return json.load(f)


def same_summary(py, cli_json):
    """Every field but the wall-clock ones (the wall time, the timing)."""
    a = {k: v for k, v in cli_json.items() if k not in ("wall_s", "timing")}
    b = spacehil.RunSummary.from_dict(cli_json)
    for k in a:
        got, want = getattr(py, k), getattr(b, k)
        if isinstance(want, np.ndarray):
            assert np.array_equal(got, want), k
        else:
            assert got == want, k


def test_the_issue_one_liner_and_the_cli_agree():
    r = spacehil.run(SCENARIO, duration_s=20)
    assert r.summary.success and r.summary.completed
    assert abs(r.truth["ee_error_axial_m"][-1]) < 0.01
    ref = cli_summary(SCENARIO, "--duration", "20", "--in-process")
    same_summary(r.summary, ref)
    assert r.summary.stream_digest == ref["stream_digest"]
    n = r.summary.ticks_done
    assert r.truth["tick"].tolist() == list(range(n + 1))
    assert r.truth["joint_position"].shape == (n + 1, 7) and len(r.joint_names) == 7
    assert r.command["tick"].tolist() == list(range(n))
    assert np.allclose(r.truth["t_s"], r.truth["tick"] * 0.01, rtol=0, atol=1e-12)
    # The summary's final errors are the last truth sample's.
    assert r.summary.final_error.axial_m == r.truth["ee_error_axial_m"][-1]


def test_seed_and_overrides_change_the_run_as_on_the_command_line():
    overrides = {"target.angular_velocity_body_deg_s": [0.5, -1.0, 2.0]}
    with tempfile.TemporaryDirectory() as d:
        path = os.path.join(d, "o.json")
        with open(path, "w") as f:
            json.dump(overrides, f)
        ref = cli_summary(SCENARIO, "--duration", "3", "--seed", "9", "--overrides", path)
    s = spacehil.Scenario(SCENARIO, overrides=overrides)
    r = spacehil.run(s, duration_s=3, seed=9)
    assert r.summary.stream_digest == ref["stream_digest"]
    plain = spacehil.run(SCENARIO, duration_s=3, seed=9)
    assert plain.summary.stream_digest != ref["stream_digest"]


def test_a_log_written_from_python_is_the_cli_log_byte_for_byte_and_reads_back():
    with tempfile.TemporaryDirectory() as d:
        ours, theirs = os.path.join(d, "py.mcap"), os.path.join(d, "cli.mcap")
        r = spacehil.run(SCENARIO, duration_s=2.5, seed=7, log=ours)
        cli("run", SCENARIO, "--duration", "2.5", "--seed", "7", "--log", theirs)
        with open(ours, "rb") as a, open(theirs, "rb") as b:
            assert a.read() == b.read()
        assert r.log_messages > 0
        with pytest.raises(FileExistsError, match="pass force=True"):
            spacehil.run(SCENARIO, duration_s=1, log=ours)
        with pytest.raises(FileExistsError, match="an input of the run"):
            spacehil.run(SCENARIO, duration_s=1, log=SCENARIO, force=True)
        log = spacehil.read_log(ours)
        assert log.truncated is None and log.joint_names == r.joint_names
        assert log.metadata["seed"] == "7" and log.summary["success"] in ("PASS", "FAIL")
        for name in ["truth", "measurement", "command", "telemetry"]:
            a, b = getattr(r, name), getattr(log, name)
            assert a.keys() == b.keys(), name
            for k in a:
                assert np.array_equal(a[k], b[k]), f"{name}.{k}"
        # The independent reader decodes the same numbers from the file.
        with open(ours, "rb") as f:
            axial = [m.decoded_message.ee_error_axial_m for m in
                     make_reader(f, decoder_factories=[DecoderFactory()])
                     .iter_decoded_messages(topics=["/truth"])]
        assert np.array_equal(np.array(axial), log.truth["ee_error_axial_m"])


def test_to_dataframe_names_joint_columns():
    pd = pytest.importorskip("pandas")
    r = spacehil.run(SCENARIO, duration_s=1)
    df = spacehil.to_dataframe(r.truth, r.joint_names)
    assert isinstance(df, pd.DataFrame) and df.index.name == "t_s"
    assert len(df) == 101
    assert np.array_equal(df["joint_position[joint3]"].to_numpy(), r.truth["joint_position"][:, 2])
    assert np.array_equal(df["ee_error_axial_m"].to_numpy(), r.truth["ee_error_axial_m"])


def test_contact_and_flex_summaries_are_typed():
    r = spacehil.run(CONTACT)
    ref = cli_summary(CONTACT, "--in-process")
    same_summary(r.summary, ref)
    c = r.summary.contact
    assert isinstance(c, spacehil.ContactSummary) and c.begins >= 1
    assert all(isinstance(p, spacehil.ContactPairSummary) for p in c.pairs)
    assert c.peak_normal_force_n == max(p.peak_normal_force_n for p in c.pairs)
    assert r.summary.flex == [] and isinstance(r.summary.ee_flex_offset, spacehil.FlexOffset)


def test_the_capture_phase_summary_is_typed_and_equals_the_clis():
    # 60 s: the fingers touch the post at 46 s, the grasp stands from 46.5 s.
    r = spacehil.run(GRASP, duration_s=60)
    # The grasp the flight software detected comes from its telemetry, which a run
    # records (the CLI with --log; the Python API keeps every message).
    with tempfile.TemporaryDirectory() as d:
        log = os.path.join(d, "grasp.mcap")
        ref = cli_summary(GRASP, "--in-process", "--duration", "60", "--log", log)
    same_summary(r.summary, ref)
    g = r.summary.grasp
    assert isinstance(g, spacehil.GraspSummary)
    assert g.held and 45.0 < g.grasp_s < 50.0
    assert g.grasp_s < g.detected_s < 60.0
    assert g.peak_finger_force_n > 50.0
    assert spacehil.run(SCENARIO, duration_s=1).summary.grasp is None


def test_runs_in_two_threads_at_once_release_the_gil_and_agree():
    got = {}

    def go(key):
        got[key] = spacehil.run(SCENARIO, duration_s=5, seed=3).summary.stream_digest

    threads = [threading.Thread(target=go, args=(k,)) for k in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=600)
    assert got[0] == got[1] == cli_summary(SCENARIO, "--duration", "5", "--seed", "3")["stream_digest"]


def test_scenario_errors_say_file_line_and_key():
    with tempfile.TemporaryDirectory() as d:
        with open(SCENARIO) as f:
            text = f.read()
        bad = os.path.join(d, "bad.toml")
        robot = os.path.join(ROOT, "config", "robots", "servicer.urdf")
        text = text.replace('"../robots/servicer.urdf"', json.dumps(robot))
        lines = text.splitlines()
        i = next(k for k, l in enumerate(lines) if l.strip().startswith("dt_ns"))
        lines[i] = "dt_ns = -5"
        with open(bad, "w") as f:
            f.write("\n".join(lines) + "\n")
        with pytest.raises(spacehil.ScenarioError) as e:
            spacehil.Scenario(bad)
        assert e.value.file == bad and e.value.line == i + 1 and e.value.key == "run.dt_ns"
        assert str(e.value).startswith(f"{bad}:{i + 1}:")
    with pytest.raises(spacehil.ScenarioError) as e:
        spacehil.Scenario(SCENARIO, overrides={"run.no_such_key": 1.0})
    assert e.value.key == "run.no_such_key"
    with pytest.raises(spacehil.ScenarioError, match="expected a number"):
        spacehil.Scenario(SCENARIO, overrides={"run.seed": "x"})
    with pytest.raises(spacehil.ScenarioError):
        spacehil.run(SCENARIO, duration_s=-1)
    with pytest.raises(spacehil.ScenarioError) as e:
        spacehil.Scenario("/nonexistent/x.toml")
    assert e.value.file == "/nonexistent/x.toml"


def test_check_builds_plant_and_gnc():
    s = spacehil.Scenario(SCENARIO)
    facts = s.check()
    assert facts["joints"] == [f"joint{i}" for i in range(1, 8)]
    assert facts["total_mass_kg"] > 100 and facts["ticks"] == s.ticks == 6000
    assert repr(s).startswith("Scenario(")


def test_read_log_refuses_what_is_not_a_log():
    with tempfile.NamedTemporaryFile(suffix=".mcap") as f:
        f.write(b"not an mcap file")
        f.flush()
        with pytest.raises(spacehil.LogError, match="not an MCAP file"):
            spacehil.read_log(f.name)


def test_montecarlo_gives_the_cli_campaign_summary():
    with tempfile.TemporaryDirectory() as d:
        py, ref = os.path.join(d, "py"), os.path.join(d, "cli")
        summary = spacehil.montecarlo(SCENARIO, runs=4, jobs=2, seed=11, out=py, duration_s=2)
        cli("montecarlo", SCENARIO, "--runs", "4", "--jobs", "2", "--seed", "11",
            "--out", ref, "--duration", "2", "--in-process", "--no-logs")
        with open(os.path.join(py, "summary.json"), "rb") as a, \
                open(os.path.join(ref, "summary.json"), "rb") as b:
            assert a.read() == b.read()
        assert summary["runs"] == 4 and summary == json.load(open(os.path.join(ref, "summary.json")))
        with pytest.raises(ValueError, match="out="):
            spacehil.montecarlo(SCENARIO, runs=1)


def test_a_campaign_after_an_interrupted_one_in_the_same_process_runs_whole():
    """Ctrl-C stops a campaign (KeyboardInterrupt, the runs done kept); the next campaign in
    the same Python process starts afresh, and Python's own handler is back."""
    script = r"""
import os, signal, sys, tempfile, threading, time
import spacehil
scenario, d = sys.argv[1], tempfile.mkdtemp()
threading.Thread(target=lambda: (time.sleep(1.0), os.kill(os.getpid(), signal.SIGINT)),
                 daemon=True).start()
try:
    spacehil.montecarlo(scenario, runs=200, jobs=1, seed=3, out=d + "/a", duration_s=5)
    print("first: whole")
except KeyboardInterrupt as e:
    print("first: interrupted:", e)
s = spacehil.montecarlo(scenario, runs=3, jobs=1, seed=3, out=d + "/b", duration_s=1)
print("second:", s["runs"], "runs")
print("handler:", signal.getsignal(signal.SIGINT) is signal.default_int_handler)
"""
    out = subprocess.run([os.sys.executable, "-c", script, SCENARIO], capture_output=True,
                         text=True, timeout=600)
    assert out.returncode == 0, out.stdout + out.stderr
    assert "first: interrupted: campaign interrupted" in out.stdout, out.stdout
    assert "second: 3 runs" in out.stdout, out.stdout
    assert "handler: True" in out.stdout, out.stdout


@pytest.mark.parametrize("seed", range(8))
def test_dynamics_matches_pinocchio(seed):
    rng = np.random.default_rng(2000 + seed)
    text = random_robot(seed, 3 + seed % 7)
    with tempfile.TemporaryDirectory() as tmp:
        urdf = os.path.join(tmp, "robot.urdf")
        with open(urdf, "w") as f:
            f.write(text)
        order = json.loads(cli("model", urdf, "--json").stdout)["joint_order"]
        n = len(order)
        R0, r0, qm, u, tau, udot = random_state(rng, n)
        xyzw = pin.Quaternion(R0).coeffs()
        q = np.concatenate([r0, [xyzw[3], xyzw[0], xyzw[1], xyzw[2]], qm])
        d = spacehil.dynamics(urdf, q, u, tau=tau, udot=udot)
        model = pin.buildModelFromUrdf(urdf, pin.JointModelFreeFlyer())
    assert d.joint_order == order
    model.gravity = pin.Motion.Zero()
    mp = Mapping(model, text, order, R0, r0, qm)
    check_dynamics(vars(d), model, model.createData(), mp, u, tau, udot)

def test_dynamics_checks_its_inputs():
    urdf = os.path.join(ROOT, "config", "robots", "servicer.urdf")
    with pytest.raises(ValueError, match=r"q: expected 14 numbers"):
        spacehil.dynamics(urdf, np.zeros(3), np.zeros(13))
    q = np.zeros(14)
    q[3] = 2.0
    with pytest.raises(ValueError, match="unit quaternion"):
        spacehil.dynamics(urdf, q, np.zeros(13))
    q[3] = 1.0
    q[9] = np.nan
    with pytest.raises(ValueError, match=r"q\[9\]: expected a finite number"):
        spacehil.dynamics(urdf, q, np.zeros(13))
    with pytest.raises(spacehil.ScenarioError):
        spacehil.dynamics("/nonexistent.urdf", np.zeros(14), np.zeros(13))


def test_the_fig4_example_runs_a_campaign_and_draws_the_figure():
    with tempfile.TemporaryDirectory() as d:
        fig = os.path.join(d, "fig4.png")
        out = subprocess.run(
            [os.sys.executable, os.path.join(ROOT, "examples", "notebooks", "fig4_campaign.py"),
             "--runs", "3", "--duration", "20", "--out", os.path.join(d, "mc"), "--figure", fig],
            capture_output=True, text=True, timeout=600,
        )
        assert out.returncode == 0, out.stdout + out.stderr
        assert "3 of 3 runs met Eq. 7" in out.stdout
        with open(fig, "rb") as f:
            assert f.read(8) == b"\x89PNG\r\n\x1a\n"


def test_the_integration_summary_is_typed_and_equals_the_clis():
    with tempfile.TemporaryDirectory() as d:
        with open(SCENARIO) as f:
            text = f.read()
        robot = os.path.join(ROOT, "config", "robots", "servicer.urdf")
        text = text.replace('"../robots/servicer.urdf"', '"%s"' % robot)
        path = os.path.join(d, "with_reference.toml")
        with open(path, "w") as f:
            f.write(text.replace("[run]\n", "[run]\nerror_reference = true\n", 1))
        r = spacehil.run(path, duration_s=5)
        ref = cli_summary(path, "--in-process", "--duration", "5")
    same_summary(r.summary, ref)
    i = r.summary.integration
    assert isinstance(i, spacehil.IntegrationSummary)
    assert i.method == "Dormand-Prince 5(4)" and i.steps >= 500 and i.forced == 0
    assert isinstance(i.reference, spacehil.ReferenceError)
    assert i.reference.largest_m >= i.reference.end_m >= 0.0
    assert spacehil.run(SCENARIO, duration_s=1).summary.integration.reference is None


def test_a_failed_run_raises_its_typed_failure():
    # /dev/full takes the file but refuses every write: the recorder fails, not the plant.
    with pytest.raises(spacehil.RunError) as e:
        spacehil.run(SCENARIO, duration_s=1, log="/dev/full", force=True)
    err = e.value
    assert (err.kind, err.role, err.retryable) == ("failed", "recorder", False)
    assert str(err).startswith("recorder: ")
    # The ticks may all have run (the writes fail at the last flush): the run failed still.
    assert err.result.summary.error == spacehil.Failure("failed", "recorder", str(err))
    assert spacehil.run(SCENARIO, duration_s=0.5).summary.error is None


def test_the_faults_of_a_scenario_are_typed_in_the_summary_and_equal_the_clis():
    with open(SCENARIO) as f:
        text = f.read().replace('robot = "../robots/', 'robot = "%s/config/robots/' % ROOT)
    text += '\n[[faults]]\ntarget = "star_tracker"\nkind = "bias"\nat_s = 1.0\nduration_s = 2.0\nvalue = 0.01\n'
    with tempfile.TemporaryDirectory() as d:
        path = os.path.join(d, "faulted.toml")
        with open(path, "w") as f:
            f.write(text)
        r = spacehil.run(path, duration_s=5)
        ref = cli_summary(path, "--in-process", "--duration", "5")
    same_summary(r.summary, ref)
    assert r.summary.faults == [spacehil.FaultReport("star_tracker bias 0.01", 1.0, 3.0)]
    assert spacehil.run(SCENARIO, duration_s=1).summary.faults == []
