"""`spacehil run --live`: a Foxglove WebSocket client written here with the `websockets`
package (not our code) speaks `foxglove.websocket.v1` to the live view of a real run,
subscribes to `/tf` and `/truth`, decodes them (`/truth` with `mcap-ros2-support`, from the
schema the server advertised), and checks that watching changes nothing: the same stream
digest and the same log bytes as a run nobody watched, even with a viewer that never reads.
"""

import json
import os
import re
import socket
import struct
import subprocess
import tempfile
import time

import pytest
from mcap_ros2.decoder import DecoderFactory
from websockets.exceptions import InvalidStatus
from websockets.sync.client import connect

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
BIN = os.environ.get("SPACEHIL_BIN", os.path.join(ROOT, "target", "release", "spacehil"))
SCENARIO = os.path.join(ROOT, "config", "scenarios", "motion_sync.toml")
# websockets 17 prefers `with connect(...)`; a viewer here lives across a test's steps.
pytestmark = pytest.mark.filterwarnings("ignore:connect\\(\\) must be used")
# Bounds against a hang, not timing checks.
CONNECT_S = 60
RUN_S = 300


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def digest(stdout):
    m = re.search(r"stream digest ([0-9a-f]{16})", stdout)
    assert m, stdout
    return m.group(1)


def start(args):
    return subprocess.Popen(
        [BIN, "run", SCENARIO, *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )


def finish(proc):
    out, err = proc.communicate(timeout=RUN_S)
    assert proc.returncode == 0, out + err
    return out, err


class Viewer:
    """A Foxglove WebSocket client: connects (retrying while the run starts), reads the
    server's info and its channels."""

    def __init__(self, port, protocol="foxglove.websocket.v1"):
        until = time.monotonic() + CONNECT_S
        while True:
            try:
                self.ws = connect(
                    f"ws://127.0.0.1:{port}", subprotocols=[protocol], max_size=None,
                    open_timeout=5,
                )
                break
            except (ConnectionRefusedError, OSError):
                assert time.monotonic() < until, f"no live view on port {port}"
                time.sleep(0.05)
        assert self.ws.subprotocol == protocol
        self.info = json.loads(self.ws.recv(timeout=CONNECT_S))
        assert self.info["op"] == "serverInfo"
        adv = json.loads(self.ws.recv(timeout=CONNECT_S))
        assert adv["op"] == "advertise"
        self.channels = {c["topic"]: c for c in adv["channels"]}

    def subscribe(self, topics):
        subs = [{"id": i, "channelId": self.channels[t]["id"]} for i, t in enumerate(topics)]
        self.ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
        return {i: t for i, t in enumerate(topics)}

    def messages(self):
        """(subscription id, log time ns, payload) until the server ends the channels; the
        server's time messages go to `self.times`, and `self.clock` is the time of the last
        one before each message (what a viewer plays the message at)."""
        self.times, self.clock = [], []
        while True:
            msg = self.ws.recv(timeout=RUN_S)
            if isinstance(msg, str):
                j = json.loads(msg)
                if j["op"] == "unadvertise":
                    return
                continue
            if msg[0] == 0x02:
                assert len(msg) == 9, len(msg)
                self.times.append(struct.unpack_from("<Q", msg, 1)[0])
                continue
            assert msg[0] == 0x01, f"opcode {msg[0]}"
            sid, t_ns = struct.unpack_from("<IQ", msg, 1)
            self.clock.append(self.times[-1] if self.times else None)
            yield sid, t_ns, msg[13:]


def ros2_decoder(channel):
    factory = DecoderFactory()
    from mcap.records import Schema

    schema = Schema(id=1, name=channel["schemaName"], encoding=channel["schemaEncoding"],
                    data=channel["schema"].encode())
    return factory.decoder_for("cdr", schema)


def test_a_realtime_run_is_watched_frame_by_frame():
    port = free_port()
    proc = start(["--duration", "2.5", "--realtime", "--live", str(port), "--live-wait-s", "60"])
    v = Viewer(port)
    assert v.info["name"].startswith("spacehil")
    for t in ["/tf", "/scene", "/truth", "/log", "/measurement", "/command"]:
        assert t in v.channels, sorted(v.channels)
    assert v.channels["/tf"]["encoding"] == "json"
    assert v.channels["/tf"]["schemaName"] == "foxglove.FrameTransforms"
    assert v.channels["/truth"]["encoding"] == "cdr"
    decode_truth = ros2_decoder(v.channels["/truth"])
    names = v.subscribe(["/tf", "/truth"])
    tf_times, ticks, frames = [], [], set()
    for sid, t_ns, data in v.messages():
        if names[sid] == "/tf":
            tf = json.loads(data)
            frames.update(x["child_frame_id"] for x in tf["transforms"])
            tf_times.append(t_ns)
        else:
            ticks.append(decode_truth(data).header.tick)
    out, _ = finish(proc)
    assert (tf_times[-1] - tf_times[0]) * 1e-9 >= 1.0, len(tf_times)
    assert tf_times == sorted(tf_times)
    assert {"base_link", "target"} <= frames, frames
    # A viewer that keeps up misses nothing: tick after tick, to the end.
    assert ticks == list(range(ticks[0], ticks[0] + len(ticks))) and ticks[-1] == 250
    misses = int(re.search(r"(\d+) deadline misses", out).group(1))
    if misses == 0:
        lockstep = subprocess.run([BIN, "run", SCENARIO, "--duration", "2.5"],
                                  capture_output=True, text=True, timeout=RUN_S)
        assert digest(out) == digest(lockstep.stdout)


def test_the_server_publishes_the_log_time_so_a_viewer_plays_the_run_on_simulated_time():
    """`serverInfo` offers `time`; time messages come before each tick's messages, never go
    back, and equal the `/tf` stamps (the log's clock), so a viewer's 3D panel and plots
    follow the run, not the wall clock."""
    port = free_port()
    proc = start(["--duration", "2", "--realtime", "--live", str(port), "--live-wait-s", "60"])
    v = Viewer(port)
    assert "time" in v.info["capabilities"], v.info
    names = v.subscribe(["/tf"])
    stamps, clock = [], []
    for sid, t_ns, data in v.messages():
        assert names[sid] == "/tf"
        tf = json.loads(data)["transforms"]
        stamp = tf[0]["timestamp"]
        stamps.append(stamp["sec"] * 1_000_000_000 + stamp["nsec"])
        assert all(x["timestamp"] == stamp for x in tf)
        clock.append(v.clock[-1])
        assert t_ns == stamps[-1]
    finish(proc)
    assert len(stamps) > 100, len(stamps)
    assert v.times == sorted(v.times) and len(set(v.times)) == len(v.times), "time went back"
    # Each /tf arrives at the viewer's clock equal to its own stamp.
    assert clock == stamps
    # The run's time on the log's epoch (2030-01-01 for the shipped scenarios), not now.
    assert abs(stamps[-1] * 1e-9 - time.time()) > 86400
    assert set(stamps) <= set(v.times)


def test_watching_a_lockstep_run_changes_nothing_even_for_a_viewer_that_never_reads():
    d = tempfile.mkdtemp(prefix="spacehil-py-live-")
    watched, plain = os.path.join(d, "watched.mcap"), os.path.join(d, "plain.mcap")
    port = free_port()
    proc = start(["--duration", "8", "--seed", "5", "--log", watched,
                  "--live", str(port), "--live-wait-s", "60"])
    stalled = Viewer(port)
    # Subscribes to every channel, then never reads again: its queue drops, the run goes on.
    stalled.subscribe(list(stalled.channels))
    v = Viewer(port)
    names = v.subscribe(["/tf"])
    times = [t for sid, t, _ in v.messages() if names[sid] == "/tf"]
    out, _ = finish(proc)
    assert (times[-1] - times[0]) * 1e-9 >= 1.0
    ref = subprocess.run([BIN, "run", SCENARIO, "--duration", "8", "--seed", "5", "--log", plain],
                         capture_output=True, text=True, timeout=RUN_S)
    assert ref.returncode == 0, ref.stdout + ref.stderr
    assert digest(out) == digest(ref.stdout)
    with open(watched, "rb") as a, open(plain, "rb") as b:
        assert a.read() == b.read(), "the log of a watched run differs"
    stalled.ws.close()


def test_an_in_process_run_without_a_log_is_watched_too():
    port = free_port()
    proc = start(["--duration", "3", "--in-process", "--live", f"127.0.0.1:{port}",
                  "--live-wait-s", "60"])
    # The SDK's subprotocol name is spoken as well (Foxglove 2.x offers it).
    v = Viewer(port, protocol="foxglove.sdk.v1")
    names = v.subscribe(["/tf", "/log"])
    got = {"/tf": 0, "/log": []}
    for sid, _, data in v.messages():
        if names[sid] == "/tf":
            got["/tf"] += 1
        else:
            got["/log"].append(json.loads(data)["message"])
    out, _ = finish(proc)
    assert got["/tf"] > 100
    assert any(m.startswith("end: completed") for m in got["/log"]), got["/log"]
    ref = subprocess.run([BIN, "run", SCENARIO, "--duration", "3"],
                         capture_output=True, text=True, timeout=RUN_S)
    assert digest(out) == digest(ref.stdout)


def test_a_client_without_the_subprotocol_is_refused_and_a_taken_port_is_named():
    port = free_port()
    proc = start(["--duration", "2", "--live", str(port), "--live-wait-s", "60"])
    with pytest.raises(InvalidStatus) as e:
        until = time.monotonic() + CONNECT_S
        while True:
            try:
                connect(f"ws://127.0.0.1:{port}", subprotocols=["x.other.v1"], open_timeout=5)
                break
            except (ConnectionRefusedError, OSError):
                assert time.monotonic() < until
                time.sleep(0.05)
    assert e.value.response.status_code == 400
    assert b"foxglove.websocket.v1" in e.value.response.body
    # The port is held by this run's live view: a second run cannot take it.
    second = subprocess.run([BIN, "run", SCENARIO, "--duration", "1", "--live", str(port)],
                            capture_output=True, text=True, timeout=RUN_S)
    assert second.returncode != 0
    assert f"--live 127.0.0.1:{port}: cannot listen" in second.stdout + second.stderr
    # Nobody subscribed: the first run starts after its wait... or now, with a viewer.
    v = Viewer(port)
    v.subscribe(["/end"])
    list(v.messages())
    finish(proc)
