"""Records simulated runs and SIGKILLs them at random times (tests/record/test_crash.py).

``python record_crash.py OUT N SEED``: imports and warms up once, then N times forks a
child that records a lockstep walk run into ``OUT/kNN`` until the parent kills it with
SIGKILL after a random 0.4–3.0 s. Prints one JSON line per kill. Forking saves each
child the start-up (imports, compiled kernels), so 20 kills fit in about a minute.
"""

from __future__ import annotations

import json
import os
import signal
import sys
import time
from pathlib import Path

import numpy as np

from chasecam.app.run_sim import ClosedLoop
from chasecam.app.scenario import load_scenario
from chasecam.record import RecordOptions


def child(out: Path, video: str, ready_fd: int) -> None:
    loop = ClosedLoop(load_scenario("walk"), 1)
    loop.start_recording(out, RecordOptions(video=video, wait_when_full=True))
    loop.step()
    os.write(ready_fd, b"1")
    while True:
        loop.step()


def main() -> None:
    out, n, seed = Path(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3])
    rng = np.random.default_rng(seed)
    warm = ClosedLoop(load_scenario("walk"), 1)  # load the compiled kernels before forking
    while warm.sim.t_s < 0.5:
        warm.step()
    for i in range(n):
        video = "both" if i % 2 == 0 else "jpeg"
        r, w = os.pipe()
        pid = os.fork()
        if pid == 0:
            os.close(r)
            try:
                child(out / f"k{i:02d}", video, w)
            finally:
                os._exit(1)
        os.close(w)
        os.read(r, 1)
        os.close(r)
        after = float(rng.uniform(0.4, 3.0))
        time.sleep(after)
        os.kill(pid, signal.SIGKILL)
        _, status = os.waitpid(pid, 0)
        print(json.dumps({"dir": str(out / f"k{i:02d}"), "after_s": after, "status": status}))
        sys.stdout.flush()


if __name__ == "__main__":
    main()
