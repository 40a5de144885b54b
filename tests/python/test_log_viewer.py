"""What a viewer (Lichtblick, Foxglove) needs of a log, checked with the Python `mcap`
package on the log of every shipped scenario: every chunk holds messages and its index
agrees with them, with the Statistics record and with the run's length (a viewer takes
the log's start and end from them); `/log` tells the run's story at its own ticks, with
levels that mean something and a grasp's contact chatter folded; what contact arrows
would hide in is see-through, and the grasp's axes have colours of their own.
"""

import datetime
import glob
import json
import os
import re
import struct
import subprocess
import tempfile

import pytest
import zstandard
from mcap.reader import make_reader
from mcap.records import Chunk
from mcap.stream_reader import StreamReader
from mcap_ros2.decoder import DecoderFactory

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
BIN = os.environ.get("SPACEHIL_BIN", os.path.join(ROOT, "target", "release", "spacehil"))
SCENARIOS = sorted(glob.glob(os.path.join(ROOT, "config", "scenarios", "*.toml")))
EPOCH_NS = int(datetime.datetime(2030, 1, 1, tzinfo=datetime.timezone.utc).timestamp()) * 10**9
RUN_S = 900
INFO, WARN, ERROR = 2, 3, 4


def duration_s(path):
    with open(path) as f:
        return float(re.search(r"^duration_s\s*=\s*([0-9.]+)", f.read(), re.M).group(1))


@pytest.fixture(scope="module")
def logs():
    """name -> (log path, stdout) of each shipped scenario run to its end, with a log."""
    d = tempfile.mkdtemp(prefix="spacehil-py-viewer-")
    out = {}
    for s in SCENARIOS:
        name = os.path.splitext(os.path.basename(s))[0]
        path = os.path.join(d, name + ".mcap")
        r = subprocess.run([BIN, "run", s, "--log", path], capture_output=True, text=True,
                           timeout=RUN_S)
        assert r.returncode == 0, r.stdout + r.stderr
        out[name] = (path, r.stdout)
    return out


def chunks(path):
    """(chunk record, [its messages]) for every chunk of the file, read from its bytes."""
    with open(path, "rb") as f:
        for rec in StreamReader(f, emit_chunks=True).records:
            if not isinstance(rec, Chunk):
                continue
            assert rec.compression == "zstd"
            data = zstandard.ZstdDecompressor().decompress(
                rec.data, max_output_size=rec.uncompressed_size)
            assert len(data) == rec.uncompressed_size
            yield rec, list(message_times(data))


def message_times(data):
    """The log times of the Message records (opcode 0x05) in a chunk's records (the MCAP
    spec's record framing: opcode u8, length u64, then a Message's channel id u16, sequence
    u32, log time u64)."""
    at = 0
    while at < len(data):
        opcode, length = struct.unpack_from("<BQ", data, at)
        if opcode == 0x05:
            yield struct.unpack_from("<Q", data, at + 9 + 6)[0]
        at += 9 + length
    assert at == len(data), "records end with the chunk"


def story(path):
    """The `/log` lines: (log time ns, level, name, message)."""
    with open(path, "rb") as f:
        reader = make_reader(f)
        return [
            (m.log_time, json.loads(m.data)["level"], json.loads(m.data)["name"],
             json.loads(m.data)["message"])
            for _, _, m in reader.iter_messages(topics=["/log"])
        ]


def summary_metadata(path):
    with open(path, "rb") as f:
        reader = make_reader(f)
        return next(m.metadata for m in reader.iter_metadata() if m.name == "spacehil.summary")


def test_every_chunk_holds_messages_and_every_index_agrees_with_them(logs):
    assert len(logs) == len(SCENARIOS) >= 5
    for name, (path, _) in logs.items():
        end_ns = EPOCH_NS + round(duration_s(os.path.join(ROOT, "config", "scenarios",
                                                          name + ".toml")) * 1e9)
        with open(path, "rb") as f:
            summary = make_reader(f).get_summary()
        st = summary.statistics
        # The timeline a viewer shows: 2030-01-01 00:00:00 to the scenario's end.
        assert (st.message_start_time, st.message_end_time) == (EPOCH_NS, end_ns), name
        read = list(chunks(path))
        assert len(read) == len(summary.chunk_indexes) == st.chunk_count, name
        total = 0
        for (rec, messages), index in zip(read, summary.chunk_indexes):
            assert messages, f"{name}: a chunk without messages"
            times = messages
            first, last = min(times), max(times)
            assert (rec.message_start_time, rec.message_end_time) == (first, last), name
            assert (index.message_start_time, index.message_end_time) == (first, last), name
            assert EPOCH_NS <= first <= last <= end_ns, name
            total += len(messages)
        assert min(i.message_start_time for i in summary.chunk_indexes) == st.message_start_time
        assert max(i.message_end_time for i in summary.chunk_indexes) == st.message_end_time
        assert total == st.message_count, name
        meta = summary_metadata(path)
        assert int(meta["ticks"]) * 10_000_000 == end_ns - EPOCH_NS, name


def test_the_log_tells_the_default_run_s_story_at_its_own_ticks(logs):
    path, stdout = logs["motion_sync"]
    lines = story(path)
    meta = summary_metadata(path)
    assert {lvl for _, lvl, _, _ in lines} <= {INFO, WARN, ERROR}
    assert {n for _, _, n, _ in lines} <= {"plant", "gnc", "mission", "recorder"}
    times = [t for t, _, _, _ in lines]
    assert times == sorted(times)
    # The flight software's phases, from its telemetry, in order, from the first ticks on.
    phases = [(t, m) for t, _, n, m in lines if n == "gnc"]
    assert phases[0][1].startswith("phase: initialising"), phases
    assert any(m.startswith("phase: synchronizing") for _, m in phases), phases
    assert phases[0][0] - EPOCH_NS < 1e9
    # Eq. 7 met at the settle time the summary reports, and the verdict at the end.
    settle_ns = round(float(meta["settle_time_s"]) * 1e9)
    met = [t for t, lvl, n, m in lines if m.startswith("Eq. 7 met") and lvl == INFO]
    assert met and met[-1] - EPOCH_NS == settle_ns, (met, settle_ns)
    progress = [t for t, lvl, _, m in lines if m.startswith("t = ") and lvl == INFO]
    assert len(progress) == 6 and progress[0] - EPOCH_NS == 10_000_000_000
    t_end, lvl, _, verdict = lines[-1]
    assert t_end - EPOCH_NS == 60_000_000_000
    assert verdict.startswith("verdict: PASS") and lvl == INFO, verdict
    assert f"{float(meta['settle_time_s']):.2f} s" in verdict
    # Most of the story is told while the run plays, not at its end.
    assert sum(1 for t in times if t - EPOCH_NS < 59e9) >= 6
    ends = [m for _, lvl, _, m in lines if m.startswith("end: completed") and lvl == INFO]
    assert len(ends) == 1
    assert "PASS" in stdout


def test_a_grasp_is_told_once_detected_and_its_contact_chatter_is_folded(logs):
    path, stdout = logs["capture_grasp"]
    lines = story(path)
    meta = summary_metadata(path)
    detected_ns = round(float(meta["grasp_detected_s"]) * 1e9)
    grasp_ns = round(float(meta["grasp_s"]) * 1e9)
    # The flight software detects the grasp after every finger touched (the truth's).
    assert grasp_ns < detected_ns
    told = [(t, m) for t, lvl, n, m in lines if n == "gnc" and m.startswith("phase: grasp detected")]
    assert len(told) == 1 and told[0][0] - EPOCH_NS == detected_ns, told
    assert f"{grasp_ns * 1e-9:.2f} s" in told[0][1]
    closing = [t for t, _, n, m in lines if n == "gnc" and m.startswith("phase: closing")]
    assert closing and closing[0] < grasp_ns + EPOCH_NS
    # The run summary and log info say both.
    assert f"grasp detected by the flight software at {detected_ns * 1e-9:.2f} s" in stdout
    info = subprocess.run([BIN, "log", "info", path], capture_output=True, text=True,
                          timeout=RUN_S)
    assert info.returncode == 0, info.stderr
    assert "grasp detected by the flight software at" in info.stdout
    # Contact onsets at WARN, ends at INFO; a pair's events closer than 0.5 s are one line.
    onsets = [(t, m) for t, lvl, _, m in lines if m.startswith("contact began")]
    assert onsets and all(lvl == WARN for _, lvl, _, m in lines if m.startswith("contact began"))
    by_pair = {}
    for t, m in onsets + [(t, m) for t, _, _, m in lines if m.startswith("contact ended")]:
        pair = m.split(": ", 1)[1].split(",")[0].split(" after ")[0]
        by_pair.setdefault(pair, []).append(t)
    for pair, ts in by_pair.items():
        ts.sort()
        assert all(b - a > 500_000_000 for a, b in zip(ts, ts[1:])), pair
    folded = [m for _, _, _, m in lines if "contact chatter:" in m]
    counts = [sum(map(int, re.search(r"chatter: (\d+) more begins and (\d+) more ends", m).groups()))
              for m in folded]
    events = sum(len(v) for v in by_pair.values()) + sum(counts)
    # Every contact event of /event is in the story: a line of its own or in a fold's count.
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        kinds = [e.kind for _, _, _, e in reader.iter_decoded_messages(topics=["/event"])]
    assert sum(1 for k in kinds if k in (6, 7)) == events
    assert folded, "a grasp's fingers chatter: folded"
    assert len(lines) < 150, f"{len(lines)} lines: the story drowns"
    assert lines[-1][3].startswith("verdict: PASS"), lines[-1]


def test_contact_arrows_are_not_hidden_and_the_grasp_has_colours_of_its_own(logs):
    path, _ = logs["capture_grasp"]
    with open(path, "rb") as f:
        reader = make_reader(f)
        scene = None
        grasp = None
        for _, channel, m in reader.iter_messages(topics=["/scene", "/contact_forces"]):
            doc = json.loads(m.data)
            ids = {e["id"]: e for e in doc["entities"]}
            if channel.topic == "/scene" and scene is None:
                scene = ids
            if channel.topic == "/contact_forces" and "grasp" in ids:
                grasp = ids["grasp"]
                break
    def alphas(entity):
        return [p["color"]["a"] for kind in ("cubes", "cylinders", "spheres", "models")
                for p in entity[kind]]
    for e in ["target_features", "link/ee_link", "link/finger_left", "link/finger_right"]:
        assert alphas(scene[e]) and max(alphas(scene[e])) <= 0.4 + 1e-12, e
    assert min(alphas(scene["link/base_link"])) == 1.0, "the rest stays opaque"
    frame_colours = {tuple(a["color"].values()) for a in scene["capture"]["arrows"]}
    grasp_colours = {tuple(a["color"].values()) for a in grasp["arrows"]}
    assert len(grasp_colours) == 3 and not grasp_colours & frame_colours
