"""The operator's page's cost to the pipeline, with one viewer (prints numbers; not a test).

The walk scenario (640×480, 30 fps) runs closed-loop at real-time pace with the page
served, as ``chasecam sim --web`` does. Two parts of the page's cost are measured:

1. Its bus subscribers on the pipeline thread (the page's state and the operator's track
   projections): every callback they registered is timed, summed per frame.
2. Its server thread (MJPEG encoding, telemetry JSON, the WebSocket) competing with the
   pipeline: one viewer — another process reading ``/video.mjpg`` and the WebSocket, as a
   browser does — is connected and disconnected in alternate blocks of ``--block`` s, and
   the pipeline's own time per frame (``Companion.pipeline_ms``: detection, localisation,
   tracking, on the wall clock, so waiting for the interpreter counts) is compared
   between the blocks with and without it (medians; blocks alternate so that the
   machine's load falls on both alike).

The overhead is (1) + the difference of (2), as a share of the 33.3 ms frame time
(goal ≤ 5 %).

Usage: ``python benchmarks/bench_web.py [--blocks N] [--block S]``.
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import threading
import time
from typing import Any

from chasecam.app.realtime import PacedSim
from chasecam.app.scenario import load_scenario
from chasecam.web import serve

VIEWER = """
import sys, threading, httpx
from websockets.sync.client import connect
port, token = sys.argv[1], sys.argv[2]
def ws():
    with connect(f"ws://127.0.0.1:{port}/ws?token={token}") as c:
        while True:
            c.recv()
threading.Thread(target=ws, daemon=True).start()
n = 0
with httpx.stream("GET", f"http://127.0.0.1:{port}/video.mjpg?token={token}", timeout=30) as r:
    for chunk in r.iter_bytes():
        n += len(chunk)
"""


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--blocks", type=int, default=6, help="blocks, alternately without/with")
    ap.add_argument("--block", type=float, default=8.0, help="seconds per block")
    args = ap.parse_args()

    sim = PacedSim(load_scenario("walk"), 1)
    bus = sim.companion.bus
    cost = [0.0]
    subscribe = bus.subscribe

    def timed(topic: Any, cb: Any) -> None:
        def wrapped(msg: Any) -> None:
            t = time.perf_counter()
            cb(msg)
            cost[0] += time.perf_counter() - t

        subscribe(topic, wrapped)

    # PacedSim's own operator stays untimed (it serves ground stations with or without
    # the page, and costs both blocks alike); the page's gets a timed one of its own
    bus.subscribe = timed  # type: ignore[method-assign]
    from chasecam.companion.operator import Operator

    op = Operator(sim.companion, sim.loop.sim.camera)
    sim.operator = op
    server = serve(op, sim.commands, "127.0.0.1:0")
    bus.subscribe = subscribe  # type: ignore[method-assign]
    sim.fast_forward(20.0)
    frames0 = len(sim.companion.pipeline_ms)
    cost0 = cost[0]
    thread = threading.Thread(target=sim.run, args=(1e9, 1.0), daemon=True)
    thread.start()
    blocks: dict[bool, list[float]] = {False: [], True: []}
    for b in range(args.blocks):
        with_viewer = b % 2 == 1
        viewer = None
        if with_viewer:
            viewer = subprocess.Popen(
                [sys.executable, "-c", VIEWER, str(server.port), server.tokens.viewer]
            )
            time.sleep(1.0)  # connected and streaming before the block counts
        start = len(sim.companion.pipeline_ms)
        time.sleep(args.block)
        blocks[with_viewer] += sim.companion.pipeline_ms[start:]
        if viewer is not None:
            viewer.terminate()
            viewer.wait(5)
    sim.stop()
    thread.join(5)
    frames = len(sim.companion.pipeline_ms) - frames0
    sub_ms = (cost[0] - cost0) / max(1, frames) * 1e3
    off, on = statistics.median(blocks[False]), statistics.median(blocks[True])
    frame_ms = 1e3 / 30.0
    total = sub_ms + (on - off)
    print(f"frames {frames} ({len(blocks[False])} without a viewer, {len(blocks[True])} with)")
    print(f"page's bus subscribers on the pipeline thread: {sub_ms:.3f} ms a frame")
    print(
        f"pipeline median without a viewer {off:.2f} ms, with one {on:.2f} ms: {on - off:+.2f} ms"
    )
    print(
        f"overhead {total:.2f} ms a frame = {100 * total / frame_ms:.1f} % of {frame_ms:.1f} ms "
        f"(goal ≤ 5 %); real-time lag at most {sim.late_s:.2f} s"
    )
    server.stop()


if __name__ == "__main__":
    main()
