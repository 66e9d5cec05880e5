"""Fleet news between two processes over Zenoh on loopback, beside the in-process bus
(prints numbers; not a test).

What travels is what a companion shares: a :class:`~chasecam.msgs.fleet.PeerState` with
the subject's track, encoded by :mod:`chasecam.fleet.codec` (JSON with version and schema)
and put on ``chasecam/<vehicle>/state``. A child process subscribes, decodes each message
and writes the receive time; both processes read ``time.monotonic_ns`` (CLOCK_MONOTONIC,
one clock for the whole machine on Linux), so each latency is one-way: put → decoded in
the other process. Throughput: the child counts messages decoded per second while the
parent puts as fast as it can. The in-process bus is timed on the same message (publish
→ subscriber called). Load is printed: the machine's speed varies 2–3× with it.

Usage: ``python benchmarks/bench_fleet.py [--messages N] [--rate HZ]``.
"""

from __future__ import annotations

import argparse
import os
import socket
import subprocess
import sys
import time

import numpy as np

from chasecam.bus import Bus
from chasecam.fleet.codec import decode, encode
from chasecam.msgs import Track
from chasecam.msgs import topics as T
from chasecam.msgs.fleet import PeerState

CHILD = r"""
import json, sys, time, zenoh
from chasecam.fleet.codec import decode
port, n = sys.argv[1], int(sys.argv[2])
c = zenoh.Config()
c.insert_json5("mode", '"peer"')
c.insert_json5("listen/endpoints", json.dumps([f"tcp/127.0.0.1:{port}"]))
c.insert_json5("scouting/multicast/enabled", "false")
s = zenoh.open(c)
got = []
def on(smp):
    env = decode(smp.payload.to_bytes())
    got.append((env.seq, time.monotonic_ns()))
sub = s.declare_subscriber("chasecam/*/state", on)
print("ready", flush=True)
deadline = time.monotonic() + 120
while len(got) < n and time.monotonic() < deadline:
    time.sleep(0.01)
for seq, t in got:
    print(seq, t)
print("done", flush=True)
s.close()
"""


def message(seq: int) -> PeerState:
    tr = Track(0.0, 7, np.arange(6.0), np.diag([1.0, 1.0, 4.0, 0.1, 0.1, 0.1]), "confirmed", True)
    return PeerState("alpha", 0.0, [1.0, 2.0, -12.0], [0.5, 0.0, 0.0], 0.5, "FOLLOW", tr, True)


def zenoh_run(n: int, rate_hz: float) -> tuple[np.ndarray, float]:
    """One-way latencies (ms) of ``n`` messages at ``rate_hz`` (0: as fast as possible),
    and the receive rate (messages/s)."""
    import json

    import zenoh

    with socket.socket() as sk:
        sk.bind(("127.0.0.1", 0))
        port = sk.getsockname()[1]
    child = subprocess.Popen(
        [sys.executable, "-c", CHILD, str(port), str(n)], stdout=subprocess.PIPE, text=True
    )
    assert child.stdout is not None
    assert child.stdout.readline().strip() == "ready"
    c = zenoh.Config()
    c.insert_json5("mode", '"peer"')
    c.insert_json5("connect/endpoints", json.dumps([f"tcp/127.0.0.1:{port}"]))
    c.insert_json5("scouting/multicast/enabled", "false")
    s = zenoh.open(c)
    pub = s.declare_publisher("chasecam/alpha/state")
    time.sleep(1.0)  # the session connects and the subscription propagates
    msg = message(0)
    sent: dict[int, int] = {}
    period = 1.0 / rate_hz if rate_hz > 0 else 0.0
    t_next = time.monotonic()
    for seq in range(1, n + 1):
        if period:
            t_next += period
            while time.monotonic() < t_next:
                time.sleep(max(0.0, t_next - time.monotonic() - 0.0005))
        sent[seq] = time.monotonic_ns()
        pub.put(encode(msg, "alpha", seq, time.time(), 0.0, (0.0, 0.0, 0.0)))
    lines = []
    for line in child.stdout:
        if line.strip() == "done":
            break
        lines.append(line.split())
    child.wait(30)
    s.close()
    rx = [(int(a), int(b)) for a, b in lines]
    lat = np.array([(t - sent[q]) / 1e6 for q, t in rx if q in sent])
    span = (rx[-1][1] - rx[0][1]) / 1e9 if len(rx) > 1 else float("nan")
    return lat, (len(rx) - 1) / span if span > 0 else float("nan")


def bus_run(n: int) -> tuple[np.ndarray, float]:
    """In-process bus: publish → subscriber latencies (ms) and messages/s."""
    bus = Bus()
    got: list[int] = []
    bus.subscribe(T.FLEET_PEER, lambda m: got.append(time.perf_counter_ns()))
    msg = message(0)
    lat = np.empty(n)
    t0 = time.perf_counter()
    for i in range(n):
        a = time.perf_counter_ns()
        bus.publish(T.FLEET_PEER, msg)
        lat[i] = (got[-1] - a) / 1e6
    return lat, n / (time.perf_counter() - t0)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--messages", type=int, default=2000)
    ap.add_argument("--rate", type=float, default=100.0, help="latency run's rate, Hz")
    a = ap.parse_args()
    size = len(encode(message(0), "alpha", 1, 0.0, 0.0, (0.0, 0.0, 0.0)))
    print(f"load {os.getloadavg()[0]:.1f}; message {size} bytes")
    t = time.perf_counter()
    for _ in range(2000):
        decode(encode(message(0), "alpha", 1, 0.0, 0.0, (0.0, 0.0, 0.0)))
    print(f"codec encode+decode: {(time.perf_counter() - t) / 2000 * 1e6:.1f} µs per message")
    lat, _ = zenoh_run(a.messages, a.rate)
    print(
        f"zenoh, two processes, {a.rate:.0f} Hz: one-way latency median "
        f"{np.median(lat):.3f} ms, p99 {np.percentile(lat, 99):.3f} ms ({len(lat)} of "
        f"{a.messages} received)"
    )
    _, thr = zenoh_run(a.messages * 5, 0.0)
    print(f"zenoh, two processes, as fast as possible: {thr:,.0f} messages/s received")
    blat, bthr = bus_run(a.messages * 5)
    print(
        f"in-process bus: publish→subscriber median {np.median(blat) * 1e3:.1f} µs, p99 "
        f"{np.percentile(blat, 99) * 1e3:.1f} µs; {bthr:,.0f} messages/s"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
