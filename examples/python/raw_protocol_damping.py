#!/usr/bin/env python3
"""A foreign flight software in Python straight on PyPI `iceoryx2` (no SDK library): the
ctypes structs of spacehil_fsw.messages, generated from the declaration spacehil.h comes
from. It answers the plant's Hello, then commands joint damping (tau = -c q_dot) for every
measurement until the plant ends the run. For the easy way, see examples/python/pd_hold.py.

Run it through the launcher:  spacehil run SCENARIO --gnc-cmd "python3 examples/python/raw_protocol_damping.py"
(the run id comes in SPACEHIL_RUN_ID, the run's secret in SPACEHIL_RUN_SECRET)."""

import ctypes
import hashlib
import math
import os
import sys
import time

import iceoryx2 as iox

# The message layouts, generated from the same declaration as spacehil.h (pure ctypes: the
# SDK's library is not loaded).
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "fsw", "python"))
from spacehil_fsw.messages import (  # noqa: E402
    HELLO_AUTHENTICATED, INTERFACE_VERSION, LAYOUT_HASH, MAGIC, NAME_LEN,
    Command, End, EndReason, Header, Hello, Kind, Measurement, Ready, Role,
)


def auth_tag(secret, message):
    """Keyed BLAKE2b-64 of a Hello or Ready with its auth field zeroed (bridge/README.md)."""
    copy = type(message).from_buffer_copy(bytes(message))  # received samples are read-only
    copy.auth = 0
    tag = hashlib.blake2b(bytes(copy), digest_size=8, key=secret).digest()
    return int.from_bytes(tag, "little")


MAX_PORTS = 8


class Run:
    """The services of one run, configured as the Rust side configures them."""

    def __init__(self, run_id):
        self.run_id = run_id
        self.node = (iox.NodeBuilder.new().name(iox.NodeName.new(f"spacehil-gnc-{run_id}"))
                     .create(iox.ServiceType.Ipc))

    def _ps(self, topic, t, buffer, history):
        name = iox.ServiceName.new(f"spacehil/{self.run_id}/{topic}")
        # One publisher per topic (its owner); "ready" is answered by every participant.
        publishers = MAX_PORTS if topic == "ready" else 1
        return (self.node.service_builder(name).publish_subscribe(t).max_publishers(publishers)
                .max_subscribers(MAX_PORTS).max_nodes(MAX_PORTS + 2).subscriber_max_buffer_size(buffer)
                .history_size(history).enable_safe_overflow(True).open_or_create())

    def _ev(self, topic):
        name = iox.ServiceName.new(f"spacehil/{self.run_id}/{topic}/wake")
        return (self.node.service_builder(name).event().max_notifiers(MAX_PORTS).max_listeners(MAX_PORTS)
                .max_nodes(MAX_PORTS + 2).open_or_create())

    def receiver(self, topic, t, buffer, history):
        return self._ps(topic, t, buffer, history).subscriber_builder().create()

    def sender(self, topic, t, buffer, history):
        return (self._ps(topic, t, buffer, history).publisher_builder().create(),
                self._ev(topic).notifier_builder().create())


def send(tx, value):
    pub, notifier = tx
    sample = pub.loan_uninit()
    sample = sample.write_payload(value)
    sample.send()
    notifier.notify()


def receive(sub):
    sample = sub.receive()
    return None if sample is None else sample.payload().contents


def main():
    run_id = os.environ.get("SPACEHIL_RUN_ID") or (sys.argv[1] if len(sys.argv) > 1 else None)
    if not run_id:
        sys.exit("error: python gnc: no run id (set SPACEHIL_RUN_ID)")
    secret_hex = os.environ.get("SPACEHIL_RUN_SECRET", "")
    secret = bytes.fromhex(secret_hex) if secret_hex else None
    iox.set_log_level(iox.LogLevel.Error)
    layout_hash = LAYOUT_HASH
    run = Run(run_id)
    hello_rx = run.receiver("hello", Hello, 1, 1)
    ready_tx = run.sender("ready", Ready, 16, 0)
    meas_rx = run.receiver("measurement", Measurement, 16, 0)
    end_rx = run.receiver("end", End, 1, 1)
    cmd_tx = run.sender("command", Command, 16, 0)

    deadline = time.monotonic() + 60.0
    hello = None
    while hello is None:
        hello = receive(hello_rx)
        if hello is None:
            if time.monotonic() > deadline:
                sys.exit("error: python gnc: no plant joined the run within 60 s")
            time.sleep(0.001)
    if hello.header.interface_version != INTERFACE_VERSION or hello.layout_hash != layout_hash:
        sys.exit(f"error: python gnc: plant speaks interface {hello.header.interface_version}, "
                 f"layout 0x{hello.layout_hash:016x}; this controller {INTERFACE_VERSION}, 0x{layout_hash:016x}")
    if secret is not None and hello.auth != auth_tag(secret, hello):
        sys.exit(f"error: python gnc: intruder: a Hello from pid {hello.pid} without this run's secret")
    if secret is None and hello.flags & HELLO_AUTHENTICATED:
        sys.exit("error: python gnc: the run is authenticated: SPACEHIL_RUN_SECRET is needed")
    n, final_tick = hello.header.n, hello.ticks
    header = Header(MAGIC, INTERFACE_VERSION, Kind.READY, n, (ctypes.c_uint8 * NAME_LEN)(*run_id.encode()), 0, 0)
    ready = Ready(header, layout_hash, Role.GNC, os.getpid(), 0)
    if secret is not None:
        ready.auth = auth_tag(secret, ready)
    send(ready_tx, ready)
    damping = 0.5  # N m s/rad: small enough for the lightest wrist joint at 100 Hz
    last = time.monotonic()
    ticks = 0
    while True:
        end = receive(end_rx)
        if end is not None:
            if end.reason != EndReason.COMPLETED:
                text = bytes(end.text).split(b"\0", 1)[0].decode("utf-8", "replace")
                sys.exit(f"error: python gnc: the plant ended the run: {text}")
            print(f"python gnc: {ticks} commands sent", file=sys.stderr)
            return
        m = receive(meas_rx)
        if m is None:
            if time.monotonic() - last > 2.0:
                sys.exit("error: python gnc: the plant went silent for 2 s")
            time.sleep(0.00005)
            continue
        last = time.monotonic()
        if m.header.tick == final_tick:
            continue  # the final measurement needs no command
        cmd = Command()
        cmd.header = Header(MAGIC, INTERFACE_VERSION, Kind.COMMAND, m.header.n, m.header.run_id, m.header.tick, m.header.t_ns)
        for i in range(n):
            rate = m.joint_rate[i]
            cmd.joint_effort[i] = -damping * rate if math.isfinite(rate) else 0.0
        send(cmd_tx, cmd)
        ticks += 1


if __name__ == "__main__":
    main()
