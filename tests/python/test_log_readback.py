"""Logs of `spacehil run --log` read by an independent reader: the Python `mcap` package,
with `mcap-ros2-support` decoding the CDR interface messages from the schemas stored in
the file, and plain `json` for the Foxglove channels. Checks the Foxglove schemas, the
attachments, the metadata, and a truncated file read by the streaming reader.
"""

import datetime
import json
import os
import shutil
import subprocess
import tempfile

import pytest
from mcap.reader import make_reader
from mcap.stream_reader import StreamReader
from mcap.records import Message, Channel
from mcap_ros2.decoder import DecoderFactory
from google.protobuf.json_format import Parse
from foxglove_schemas_protobuf.FrameTransforms_pb2 import FrameTransforms
from foxglove_schemas_protobuf.Log_pb2 import Log
from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
BIN = os.environ.get("SPACEHIL_BIN", os.path.join(ROOT, "target", "release", "spacehil"))
SCENARIO = os.path.join(ROOT, "config", "scenarios", "motion_sync.toml")
# The shipped scenarios start at [orbit] epoch_utc = "2030-01-01T00:00:00Z": log times
# count from it (computed here by Python's own calendar).
EPOCH_NS = int(datetime.datetime(2030, 1, 1, tzinfo=datetime.timezone.utc).timestamp()) * 10**9


@pytest.fixture(scope="module")
def log_path():
    d = tempfile.mkdtemp(prefix="spacehil-py-log-")
    path = os.path.join(d, "run.mcap")
    out = subprocess.run(
        [BIN, "run", SCENARIO, "--duration", "2.5", "--seed", "7", "--log", path],
        capture_output=True,
        text=True,
    )
    assert out.returncode == 0, out.stdout + out.stderr
    return path


def test_summary_schemas_and_counts(log_path):
    with open(log_path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        schemas = {s.name: s.encoding for s in summary.schemas.values()}
        assert schemas["foxglove.FrameTransforms"] == "jsonschema"
        assert schemas["foxglove.SceneUpdate"] == "jsonschema"
        assert schemas["foxglove.Log"] == "jsonschema"
        for t in ["Hello", "Measurement", "Truth", "Command", "Telemetry", "Event", "End"]:
            assert schemas[f"spacehil/msg/{t}"] == "ros2msg"
        counts = {
            c.topic: summary.statistics.channel_message_counts.get(c.id, 0)
            for c in summary.channels.values()
        }
        assert counts["/truth"] == 251 and counts["/measurement"] == 251
        assert counts["/command"] == 250 and counts["/tf"] == 251
        assert counts["/end"] == 1 and counts["/hello"] == 1
        assert summary.statistics.message_start_time == EPOCH_NS
        assert summary.statistics.message_end_time == EPOCH_NS + 2_500_000_000
        assert len(summary.chunk_indexes) >= 3, "a chunk per simulated second"
        for ci in summary.chunk_indexes:
            assert ci.compression == "zstd"


def test_interface_messages_decode_from_their_own_schemas(log_path):
    with open(log_path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        truths, commands = [], []
        for schema, channel, message, m in reader.iter_decoded_messages(
            topics=["/hello", "/truth", "/command", "/end"]
        ):
            if channel.topic == "/hello":
                hello = m
            elif channel.topic == "/truth":
                truths.append((message.log_time, m))
            elif channel.topic == "/command":
                commands.append(m)
            else:
                end = m
    assert hello.header.magic == 0x4C494853 and hello.seed == 7 and hello.ticks == 250
    assert hello.control_period_ns == 10_000_000 and hello.header.n == 7
    names = bytes(hello.joint_names)
    assert names[:6] == b"joint1" and names[32:38] == b"joint2"
    assert [t.header.tick for _, t in truths] == list(range(251))
    for log_time, t in truths:
        assert log_time - EPOCH_NS == t.header.t_ns == t.header.tick * 10_000_000
        assert bytes(t.header.run_id).rstrip(b"\0") == b"motion_sync-seed7", "the log's own run id"
        q = t.base_q_b_to_o
        assert abs(sum(x * x for x in q) - 1.0) < 1e-12
        assert len(t.joint_position) == 16
    assert [c.header.tick for c in commands] == list(range(250))
    assert end.reason == 0 and bytes(end.text).rstrip(b"\0") == b"completed"


def test_foxglove_channels_are_valid_json_of_their_schemas(log_path):
    with open(log_path, "rb") as f:
        reader = make_reader(f)
        tfs, scenes = [], []
        for schema, channel, message in reader.iter_messages(topics=["/tf", "/scene"]):
            doc = json.loads(message.data)
            (tfs if channel.topic == "/tf" else scenes).append((message.log_time, doc))
            assert schema.name in ("foxglove.FrameTransforms", "foxglove.SceneUpdate")
            json.loads(schema.data)
    t0, first = tfs[0]
    frames = {t["child_frame_id"]: t for t in first["transforms"]}
    for name in ["target", "capture", "ee_desired", "base_link", "link1", "ee_link"]:
        assert name in frames, name
    assert frames["capture"]["parent_frame_id"] == "target"
    for t in first["transforms"]:
        r = t["rotation"]
        assert abs(r["x"] ** 2 + r["y"] ** 2 + r["z"] ** 2 + r["w"] ** 2 - 1) < 1e-9
        assert t["timestamp"] == {"sec": EPOCH_NS // 10**9, "nsec": 0}
    _, scene = scenes[0]
    ids = {e["id"]: e for e in scene["entities"]}
    assert ids["target"]["cylinders"][0]["size"]["z"] > 0
    assert ids["link/base_link"]["cubes"], "the base box from the URDF"
    assert len(ids["capture"]["arrows"]) == 3 and len(ids["ee_desired"]["arrows"]) == 3
    for e in scene["entities"]:
        assert e["frame_locked"] is True and e["frame_id"]


def test_attachments_and_metadata(log_path):
    with open(log_path, "rb") as f:
        reader = make_reader(f)
        atts = {a.name: a for a in reader.iter_attachments()}
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
    with open(SCENARIO, "rb") as s:
        assert atts["motion_sync.toml"].data == s.read()
    assert b"<robot" in atts["../robots/servicer.urdf"].data
    run = meta["spacehil.run"]
    version = next(
        line.split()[2].rstrip("u")
        for line in open(os.path.join(ROOT, "interface", "include", "spacehil.h"))
        if line.startswith("#define SPACEHIL_INTERFACE_VERSION ")
    )
    assert run["seed"] == "7" and run["interface_version"] == version
    assert run["run_id"] == "motion_sync-seed7" and run["spacehil_version"]
    assert meta["spacehil.summary"]["end_reason"] == "completed"
    assert meta["spacehil.summary"]["success"] in ("PASS", "FAIL")
    # The adaptive integrator's statistics (the default for the rigid arm).
    summary = meta["spacehil.summary"]
    assert summary["integrator"] == "Dormand-Prince 5(4)"
    assert int(summary["integration_steps"]) >= 250
    assert int(summary["integration_forced"]) == 0
    assert 0.0 < float(summary["ee_error_estimate_m"]) < 1e-6


def test_a_truncated_log_streams_up_to_its_last_whole_chunk(log_path):
    with open(log_path, "rb") as f:
        data = f.read()
    cut = log_path + ".cut"
    with open(cut, "wb") as f:
        f.write(data[: len(data) // 2])
    channels, ticks = {}, []
    with open(cut, "rb") as f:
        try:
            for record in StreamReader(f, skip_magic=False).records:
                if isinstance(record, Channel):
                    channels[record.id] = record.topic
                elif isinstance(record, Message) and channels[record.channel_id] == "/truth":
                    ticks.append((record.log_time - EPOCH_NS) // 10_000_000)
        except Exception:
            pass  # the torn last chunk
    assert ticks == list(range(len(ticks))) and len(ticks) >= 100
    out = subprocess.run([BIN, "log", "info", cut], capture_output=True, text=True)
    assert out.returncode == 0 and "TRUNCATED" in out.stdout, out.stdout + out.stderr


def foxglove_json_to_protobuf_json(v, key=None):
    """Foxglove's JSON encoding writes times as {sec, nsec}; protobuf's JSON mapping wants
    RFC 3339 timestamps and "1.5s" durations. Everything else maps one to one."""
    if isinstance(v, dict):
        if set(v) == {"sec", "nsec"}:
            if key == "lifetime":
                return f"{v['sec']}.{v['nsec']:09d}s"
            t = datetime.datetime.fromtimestamp(v["sec"], datetime.timezone.utc)
            return t.strftime("%Y-%m-%dT%H:%M:%S") + f".{v['nsec']:09d}Z"
        return {k: foxglove_json_to_protobuf_json(x, k) for k, x in v.items()}
    if isinstance(v, list):
        return [foxglove_json_to_protobuf_json(x) for x in v]
    return v


def test_foxglove_messages_parse_strictly_with_foxglove_own_schemas(log_path):
    """Every /tf, /scene and /log message is a valid foxglove.FrameTransforms,
    foxglove.SceneUpdate or foxglove.Log by the schemas Foxglove publishes (protobuf
    definitions from PyPI `foxglove-schemas-protobuf`): unknown or mistyped fields fail."""
    classes = {"/tf": FrameTransforms, "/scene": SceneUpdate, "/log": Log}
    counts = {t: 0 for t in classes}
    with open(log_path, "rb") as f:
        for schema, channel, message in make_reader(f).iter_messages(topics=list(classes)):
            doc = foxglove_json_to_protobuf_json(json.loads(message.data))
            msg = Parse(json.dumps(doc), classes[channel.topic]())
            assert schema.name == "foxglove." + type(msg).__name__
            counts[channel.topic] += 1
            if channel.topic == "/tf":
                assert len(msg.transforms) >= 12
    assert counts["/tf"] == 251 and counts["/scene"] >= 3 and counts["/log"] >= 1


def test_a_flexible_run_logs_its_elastic_state():
    """The flexible forearm's truth fields, read back by the independent reader: counts,
    elastic coordinates, and the elastic energy recomputed from the coordinates and the
    stiffnesses the scenario implies (E, G and the tube, 8 elements)."""
    import math

    d = tempfile.mkdtemp(prefix="spacehil-py-flex-")
    path = os.path.join(d, "flex.mcap")
    scenario = os.path.join(ROOT, "config", "scenarios", "motion_sync_flexible.toml")
    out = subprocess.run(
        [BIN, "run", scenario, "--duration", "1", "--log", path, "--in-process"],
        capture_output=True,
        text=True,
    )
    assert out.returncode == 0, out.stdout + out.stderr
    ro, ri, length, n = 0.03, 0.0285, math.hypot(0.02, 0.4), 8
    i = math.pi / 4 * (ro**4 - ri**4)
    k = {"bend": 100e9 * i / (length / n), "twist": 20e9 * 2 * i / (length / n)}
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        truths = [m for _, _, _, m in reader.iter_decoded_messages(topics=["/truth"])]
    assert len(truths) == 101
    moved = 0
    for t in truths:
        assert t.n_flex_links == 1 and t.n_elastic == 24
        q = t.elastic_position[:24]
        assert all(v == 0.0 for v in t.elastic_position[24:])
        # Joint sets of (bend x, bend y, twist), element by element.
        energy = sum(0.5 * (k["twist"] if j % 3 == 2 else k["bend"]) * q[j] ** 2 for j in range(24))
        assert abs(energy - t.flex_elastic_energy_j[0]) <= 1e-9 * max(energy, 1e-30)
        moved += t.ee_flex_offset_m > 0.0
    assert moved > 90, "the forearm bends while the arm moves"


def test_a_contact_run_logs_its_contacts_and_draws_their_forces():
    """The capture scenario, closing in early: the independent reader decodes the contacts
    from /truth (the tool against the handle's top face, in the target frame), the begin
    event, and the force arrows on /scene, parsed strictly as foxglove.SceneUpdate."""
    import math

    d = tempfile.mkdtemp(prefix="spacehil-py-contact-")
    path = os.path.join(d, "contact.mcap")
    overrides = os.path.join(d, "overrides.json")
    with open(overrides, "w") as f:
        json.dump({"target.capture.approach.start_s": 14.0, "target.capture.approach.speed_m_s": 0.05}, f)
    scenario = os.path.join(ROOT, "config", "scenarios", "capture_contact.toml")
    out = subprocess.run(
        [BIN, "run", scenario, "--duration", "20", "--overrides", overrides, "--log", path, "--in-process"],
        capture_output=True,
        text=True,
    )
    assert out.returncode == 0, out.stdout + out.stderr
    target = 0xFFFFFFFF
    ee_link = 8  # URDF link order: base_link, link1..link7, ee_link
    touching, ticks_touching, most_points, begins, arrows = 0, 0, 0, 0, 0
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for schema, channel, _, m in reader.iter_decoded_messages(topics=["/truth", "/event"]):
            if channel.topic == "/event":
                begins += m.kind == 6
                text = bytes(m.text).rstrip(b"\0").decode()
                assert text.startswith("contact began: ee_link / target") or m.kind != 6, text
                assert text and bytes(m.header.run_id).rstrip(b"\0"), "events say what happened, in which run"
                continue
            ticks_touching += m.n_contacts > 0
            most_points = max(most_points, m.n_contacts)
            for i in range(m.n_contacts):
                touching += 1
                assert m.contact_body_a[i] == ee_link and m.contact_body_b[i] == target
                n = m.contact_normal_o[3 * i : 3 * i + 3]
                fo = m.contact_force_o[3 * i : 3 * i + 3]
                assert abs(math.sqrt(sum(x * x for x in n)) - 1.0) < 1e-12
                assert sum(a * b for a, b in zip(n, fo)) > 0.0, "the handle is pushed away from the tool"
                assert 0.0 < m.contact_penetration_m[i] < 2e-3
                # The point in the target frame T: on the handle's top face (z = 1.56).
                q = m.target_q_t_to_o
                p = [m.contact_point_o[3 * i + k] - m.target_position_o[k] for k in range(3)]
                x, y, z, w = q
                # Rotate O -> T by the conjugate of q.
                qv = (-x, -y, -z)
                t = [2 * (qv[1] * p[2] - qv[2] * p[1]), 2 * (qv[2] * p[0] - qv[0] * p[2]), 2 * (qv[0] * p[1] - qv[1] * p[0])]
                pt = [p[k] + w * t[k] + (qv[(k + 1) % 3] * t[(k + 2) % 3] - qv[(k + 2) % 3] * t[(k + 1) % 3]) for k in range(3)]
                assert abs(pt[2] - 1.56) < 2e-3, pt
                assert abs(pt[0]) <= 0.1 + 1e-3 and abs(pt[1]) <= 0.02 + 1e-3, pt
        scenes = []
        for schema, channel, message in make_reader(open(path, "rb")).iter_messages(topics=["/scene", "/contact_forces"]):
            msg = Parse(json.dumps(foxglove_json_to_protobuf_json(json.loads(message.data))), SceneUpdate())
            if channel.topic == "/scene":
                scenes.append(sorted(e.id for e in msg.entities))
                assert "target_features" in scenes[-1]
                for e in msg.entities:
                    if e.id == "target_features":
                        assert len(e.cubes) == 1, "the handle is drawn"
                continue
            for e in msg.entities:
                assert e.id == "contact_forces" and e.frame_id == "O" and len(e.arrows) >= 1
                for a in e.arrows:
                    assert a.shaft_length + a.head_length >= 0.1 - 1e-12, "long enough to see"
                arrows += 1
        # A viewer that seeks shows the last message of each topic: every /scene message
        # is the whole scene.
        assert len(scenes) >= 3 and all(s == scenes[0] for s in scenes), scenes[:3]
    assert touching > 100, touching
    # One /contact_forces message per tick touching; the tool's face on the handle's top
    # face touches at several points (a manifold).
    assert begins >= 1 and arrows == ticks_touching
    assert most_points >= 2, most_points


def test_the_shipped_viewer_layout_names_what_the_log_holds(log_path):
    """config/foxglove/spacehil.json: every plotted path is a field of a logged topic, the
    3D panel follows the root frame the /tf tree hangs from and shows /scene."""
    with open(os.path.join(ROOT, "config", "foxglove", "spacehil.json")) as f:
        layout = json.load(f)
    panels = layout["configById"]
    with open(log_path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        topics = {c.topic for c in reader.get_summary().channels.values()}
        first = {}
        for _, channel, _, m in reader.iter_decoded_messages(topics=["/truth", "/telemetry"]):
            first.setdefault(channel.topic, m)
    plotted = 0
    for pid, cfg in panels.items():
        if pid.startswith("Plot!"):
            for p in cfg["paths"]:
                topic, field = p["value"][1:].split(".", 1)
                assert "/" + topic in topics, p["value"]
                assert isinstance(getattr(first["/" + topic], field), float), p["value"]
                plotted += 1
        if pid.startswith("3D!"):
            assert cfg["followTf"] == "O"
            assert cfg["topics"]["/scene"]["visible"]
            assert set(cfg["topics"]) <= topics | {"/contact_forces"}
        if pid.startswith("RosOut!"):
            assert cfg["topicToRender"] in topics
    assert plotted >= 3
    # Where the viewers' own layout schema reads the settings (Lichtblick's and Foxglove's
    # 3D config: `scene.transforms`; the top-level `transforms` is a frame id -> settings
    # record): preloading on, no frame labels, and titles under the viewers' title keys.
    three_d = panels["3D!spacehil"]
    tf_settings = three_d["scene"]["transforms"]
    assert tf_settings["enablePreloading"] is True
    assert tf_settings["showLabel"] is False
    assert 0 < tf_settings["axisScale"] <= 1
    frames = three_d.get("transforms", {})
    assert all(isinstance(v, dict) for v in frames.values()), frames
    assert not {"showLabel", "enablePreloading", "axisScale"} & set(frames), frames
    for pid, cfg in panels.items():
        assert "title" not in cfg, f"{pid}: 'title' is read by no viewer"
        if pid.startswith(("Plot!", "RosOut!")):
            assert cfg["lichtblickPanelTitle"] == cfg["foxglovePanelTitle"] != ""
    assert "Eq. 7" in panels["Plot!position"]["lichtblickPanelTitle"]
    # The panels the layout tree places are the panels it configures.
    def leaves(node):
        return [node] if isinstance(node, str) else leaves(node["first"]) + leaves(node["second"])
    assert sorted(leaves(layout["layout"])) == sorted(panels)


def test_channels_made_mid_run_are_in_the_summary_and_read_back():
    """/gnc/console (the flight software's first line) and /timing (realtime) are made
    while the log is written: the summary's channels and statistics must hold them as the
    messages do, for a viewer that reads the summary first."""
    d = tempfile.mkdtemp(prefix="spacehil-py-midrun-")
    path = os.path.join(d, "rt.mcap")
    gnc = "echo booting; echo 'no star tracker yet' >&2; exec %s gnc --scenario {scenario} --run-id {run_id}" % BIN
    out = subprocess.run(
        [BIN, "run", SCENARIO, "--duration", "1", "--realtime", "--gnc-cmd", gnc, "--log", path],
        capture_output=True,
        text=True,
    )
    assert out.returncode == 0, out.stdout + out.stderr
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        topics = {c.topic: c for c in summary.channels.values()}
        counts = summary.statistics.channel_message_counts
        read = {}
        console = []
        for schema, channel, message in reader.iter_messages(topics=["/timing", "/gnc/console"]):
            read[channel.topic] = read.get(channel.topic, 0) + 1
            if channel.topic == "/gnc/console":
                console.append(json.loads(message.data))
    assert topics["/timing"].message_encoding == "json"
    assert summary.schemas[topics["/gnc/console"].schema_id].name == "foxglove.Log"
    assert read["/timing"] == counts[topics["/timing"].id] == 100
    assert read["/gnc/console"] == counts[topics["/gnc/console"].id] == 2
    by_text = {c["message"]: (c["level"], c["name"]) for c in console}
    assert by_text == {"booting": (2, "gnc.stdout"), "no star tracker yet": (3, "gnc.stderr")}


def test_a_faulted_run_logs_its_faults_byte_identically():
    """A scenario's [[faults]] in the log, read with the mcap package: the begin and end
    events and their sentences on /log, the stale channels of the Measurement and the
    active-fault bits of the Truth; and the same seed writes the same bytes."""
    d = tempfile.mkdtemp(prefix="spacehil-py-faults-")
    # Beside a copy of the robots, as the shipped scenarios are: the log's inputs replay.
    shutil.copytree(os.path.join(ROOT, "config", "robots"), os.path.join(d, "robots"))
    os.makedirs(os.path.join(d, "scenarios"))
    with open(SCENARIO) as f:
        text = f.read()
    text += (
        '\n[[faults]]\ntarget = "gyro"\nkind = "off"\nat_s = 0.5\nduration_s = 0.5\n'
        '\n[[faults]]\ntarget = "joint_encoders[3]"\nkind = "stuck"\nat_tick = 150\n'
    )
    scenario = os.path.join(d, "scenarios", "faults.toml")
    with open(scenario, "w") as f:
        f.write(text)
    paths = [os.path.join(d, f"run{i}.mcap") for i in range(2)]
    for path in paths:
        out = subprocess.run(
            [BIN, "run", scenario, "--duration", "2", "--log", path],
            capture_output=True,
            text=True,
        )
        assert out.returncode == 0, out.stdout + out.stderr
        assert "injected   gyro off 0.50 to 1.00 s" in out.stdout, out.stdout
        assert "injected   joint_encoders[3] stuck from 1.50 s to the end" in out.stdout
    with open(paths[0], "rb") as a, open(paths[1], "rb") as b:
        assert a.read() == b.read(), "the same seed, the same bytes"
    events, stale, active, logs = [], {}, {}, []
    with open(paths[0], "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for schema, channel, message, m in reader.iter_decoded_messages(
            topics=["/event", "/measurement", "/truth"]
        ):
            if channel.topic == "/event" and m.kind in (14, 15):
                events.append((m.header.tick, m.kind, m.index, bytes(m.text).rstrip(b"\0").decode()))
            elif channel.topic == "/measurement":
                stale[m.header.tick] = list(m.stale)
            elif channel.topic == "/truth":
                active[m.header.tick] = m.faults_active
    with open(paths[0], "rb") as f:
        reader = make_reader(f)
        for schema, channel, message in reader.iter_messages(topics=["/log"]):
            logs.append(json.loads(message.data)["message"])
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
    assert meta["spacehil.summary"]["faults"] == (
        "gyro off 0.50 to 1.00 s; joint_encoders[3] stuck from 1.50 s to the end"
    )
    assert events == [
        (50, 14, 0, "fault 0 began: gyro off, until 1.000 s"),
        (100, 15, 0, "fault 0 ended: gyro off"),
        (150, 14, 1, "fault 1 began: joint_encoders[3] stuck, to the end"),
    ]
    for tick in range(201):
        gyro_off = 50 <= tick < 100
        assert stale[tick][4] == (0b111 if gyro_off else 0), tick
        assert stale[tick][0] == 0, "a stuck sensor is not stale"
        assert active[tick] == int(gyro_off) | (int(tick >= 150) << 1), tick
    assert any("fault 0 began: gyro off" in line for line in logs), logs
    # `log plot` shades each fault's interval and names it in the legend.
    plots = os.path.join(d, "plots")
    out = subprocess.run([BIN, "log", "plot", paths[0], "--out", plots], capture_output=True, text=True)
    assert out.returncode == 0, out.stdout + out.stderr
    with open(os.path.join(plots, "errors.svg")) as f:
        svg = f.read()
    assert "fault: gyro off" in svg and "fault: joint_encoders[3] stuck" in svg
