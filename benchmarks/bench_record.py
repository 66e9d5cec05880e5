"""Recorder benchmark (prints numbers; not a test): what recording costs the pipeline.

A lockstep walk run (640×480 at 30 fps) is made twice, without and with ``--record``,
alternating ``--repeats`` times so the machine's load falls on both alike. Printed:

1. **Pipeline-thread cost**: CPU time spent in the recorder on the pipeline's thread
   (its bus subscribers, the MAVLink and task hooks; every call timed with
   ``time.thread_time``) per frame, as a share of the pipeline's frame time (the
   companion's median per-frame processing time, ``pipeline_ms``) and of the 33.3 ms
   frame period. This is the cost the goal (≤ 5 %) is about: the pipeline never waits for
   the disk.
2. **Pipeline frame time with and without recording** (median ``pipeline_ms``): the
   writer thread also competes for the GIL and the cores, which (1) does not see. This
   machine's speed drifts by more than the effect between runs (the plain median moved
   2.8 → 6.1 ms between two processes minutes apart), so each recorded run is also
   compared with the plain run just before it, and the median and range of those paired
   ratios are printed.
3. **Writer-thread CPU** per frame (JPEG and zstd encoding, JSON, MAVLink splitting,
   fsync), as a share of the frame period: on a companion computer it runs on another
   core.

``--realtime`` paces the lockstep run at 30 fps of wall time (each frame waits for its
moment), as a drone's camera delivers them: the writer then has the frame period to do
its work in, and (2) shows what it costs the pipeline at that rate, not when the
simulator races ahead of the clock.

``--writer`` compares the writer in its own process (the default since it was moved there:
:mod:`chasecam.record.proc_writer`) with the writer thread of before; its CPU (3) is then
the child process's, from ``getrusage(RUSAGE_CHILDREN)``.

Usage: ``python benchmarks/bench_record.py [--seconds S] [--video both|jpeg|lossless]
[--repeats N] [--realtime] [--writer process|thread|both]``.
"""

from __future__ import annotations

import argparse
import resource
import statistics
import tempfile
import threading
import time
from pathlib import Path

from chasecam.app.run_sim import RecordRequest, run
from chasecam.app.scenario import load_scenario
from chasecam.record import RecordOptions
from chasecam.record import recorder as recmod
from chasecam.record import writer as wmod

SPENT = {"s": 0.0, "calls": 0}


def _timed(fn):  # type: ignore[no-untyped-def]
    def wrapper(*a, **k):  # type: ignore[no-untyped-def]
        t0 = time.thread_time()
        try:
            return fn(*a, **k)
        finally:
            SPENT["s"] += time.thread_time() - t0
            SPENT["calls"] += 1

    return wrapper


def _timer_overhead_s() -> float:
    """What the timing window attributes to a call that does nothing (subtracted)."""
    noop = _timed(lambda: None)
    saved = dict(SPENT)
    SPENT["s"], n = 0.0, 20000
    for _ in range(n):
        noop()
    per = SPENT["s"] / n
    SPENT.update(saved)
    return per


def instrument() -> None:
    """Time every pipeline-thread entry point of the recorder."""
    R = recmod.Recorder
    for name in ("_on_frame", "mavlink_in", "mavlink_out", "tick", "pull"):
        setattr(R, name, _timed(getattr(R, name)))
    sub = R._subscriber
    R._subscriber = lambda self, name: _timed(sub(self, name))  # type: ignore[method-assign]


class _WriterCPU:
    """CPU time of the writer thread, read from its own thread at the end of its run."""

    def __init__(self) -> None:
        self.s = 0.0
        run0 = wmod.RecordWriter._run
        outer = self

        def run_timed(self: wmod.RecordWriter) -> None:
            t0 = time.thread_time()
            try:
                run0(self)
            finally:
                outer.s += time.thread_time() - t0

        wmod.RecordWriter._run = run_timed  # type: ignore[method-assign]


class _Pacer:
    """A frame filter that holds each frame until its time on the wall clock."""

    def start(self):  # type: ignore[no-untyped-def]
        t0: list[float] = []  # the wall time of stamp 0, set by the first frame (the run's
        # set-up before it is not paced: a clock started before it released a burst of
        # late frames at once, which overflowed the recorder's frame queue)

        def hold(frame):  # type: ignore[no-untyped-def]
            if not t0:
                t0.append(time.perf_counter() - frame.stamp_s)
            wait = t0[0] + frame.stamp_s - time.perf_counter()
            if wait > 0:
                time.sleep(wait)
            return frame

        return hold


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=30.0)
    ap.add_argument("--video", default="both", choices=("both", "jpeg", "lossless", "none"))
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--realtime", action="store_true", help="pace the run at 30 fps")
    ap.add_argument(
        "--writer",
        default="both",
        choices=("process", "thread", "both"),
        help="the writer in its own process (the default), on a thread of the pipeline's "
        "process (as before), or both, alternating with the runs without recording",
    )
    args = ap.parse_args()
    writers = ("thread", "process") if args.writer == "both" else (args.writer,)
    pace = _Pacer() if args.realtime else None
    sc = load_scenario("walk")
    instrument()
    wcpu = _WriterCPU()
    plain_ms: list[float] = []
    rec = {w: {"ms": [], "hook_s": 0.0, "writer_s": 0.0, "frames": 0, "dropped": 0, "wall": 0.0,
               "size": 0, "pairs": []} for w in writers}  # fmt: skip
    wall_plain = 0.0
    run(sc, 1, 1.0)  # warm-up: the compiled kernels
    overhead = _timer_overhead_s()
    for _ in range(args.repeats):
        t0 = time.perf_counter()
        m, comp, _ = run(sc, 1, args.seconds, frame_filter=pace.start() if pace else None)
        wall_plain += time.perf_counter() - t0
        plain_ms += comp.pipeline_ms
        plain_now = statistics.median(comp.pipeline_ms)
        for w in writers:
            r = rec[w]
            with tempfile.TemporaryDirectory(prefix="chasecam-bench-rec-") as tmp:
                SPENT["s"], SPENT["calls"], wcpu.s = 0.0, 0, 0.0
                # paced: as 'fly' (never wait, drop and count); lockstep: as 'sim' (wait)
                opts = RecordOptions(
                    video=args.video, wait_when_full=not args.realtime, process=w == "process"
                )
                req = RecordRequest(Path(tmp), opts)
                children0 = resource.getrusage(resource.RUSAGE_CHILDREN)
                t0 = time.perf_counter()
                ff = pace.start() if pace else None
                m, comp, _ = run(sc, 1, args.seconds, record=req, frame_filter=ff)
                r["wall"] += time.perf_counter() - t0
                children1 = resource.getrusage(resource.RUSAGE_CHILDREN)
                r["ms"] += comp.pipeline_ms
                r["pairs"].append(statistics.median(comp.pipeline_ms) / plain_now)
                r["hook_s"] += SPENT["s"] - SPENT["calls"] * overhead
                if w == "thread":
                    r["writer_s"] += wcpu.s
                else:  # the writer process, joined at the recording's close
                    r["writer_s"] += (children1.ru_utime + children1.ru_stime) - (
                        children0.ru_utime + children0.ru_stime
                    )
                r["frames"] += m.frames
                assert req.recorder is not None
                r["dropped"] += req.recorder.dropped
                r["size"] = sum(p.stat().st_size for p in req.recorder.folder.iterdir())
    assert threading.active_count() >= 1
    period_ms = 1000.0 / 30.0
    base = statistics.median(plain_ms)
    mode = "paced at 30 fps" if args.realtime else "lockstep, as fast as it goes"
    print(f"bench_record: walk, {args.seconds:.0f} s × {args.repeats}, video {args.video}, {mode}")
    print(f"  pipeline frame time (median pipeline_ms) without recording: {base:.3f} ms")
    print(f"  (timing wrapper's own cost, subtracted: {overhead * 1e6:.2f} µs a call)")
    print(f"  wall without recording: {wall_plain:.1f} s")
    for w in writers:
        r = rec[w]
        frames = max(1, int(r["frames"]))
        hook_ms = 1000.0 * float(r["hook_s"]) / frames
        med = statistics.median(r["ms"])  # type: ignore[arg-type]
        w_ms = 1000.0 * float(r["writer_s"]) / frames
        size = float(r["size"])
        print(f"  writer on a {w}:")
        print(
            f"    recorder on the pipeline thread: {hook_ms:.3f} ms a frame = "
            f"{100 * hook_ms / base:.2f} % of the pipeline's frame time, "
            f"{100 * hook_ms / period_ms:.2f} % of the 33.3 ms frame period"
        )
        print(
            f"    pipeline frame time with recording: {med:.3f} ms "
            f"({100 * (med / base - 1):+.1f} %)"
        )
        pairs = sorted(r["pairs"])  # type: ignore[arg-type]
        print(
            f"    paired (each recorded run against the plain run just before it): median "
            f"{100 * (statistics.median(pairs) - 1):+.1f} %, range "
            f"{100 * (pairs[0] - 1):+.1f} … {100 * (pairs[-1] - 1):+.1f} % over {len(pairs)} pairs"
        )
        print(
            f"    writer: {w_ms:.2f} ms CPU a frame = {100 * w_ms / period_ms:.1f} % of one "
            f"core at 30 fps; last run wrote {size / 2**20:.0f} MB "
            f"({size / 2**20 / args.seconds:.1f} MB/s of flight); dropped {r['dropped']} "
            f"records and frames of {frames} frames' worth"
        )
        wall = float(r["wall"])
        print(f"    wall: {wall:.1f} s ({100 * (wall / wall_plain - 1):+.1f} % against none)")


if __name__ == "__main__":
    main()
