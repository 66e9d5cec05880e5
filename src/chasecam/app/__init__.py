"""chasecam.app: the command line and the wiring of the companion and the simulator."""

from __future__ import annotations

import sys

#: The GIL's hand-over interval in ``chasecam fly`` and ``chasecam sitl``, s. Python's
#: default, 5 ms, lets a thread that is running Python hold the interpreter that long while
#: a frame or a packet waits on another thread (the MJPEG reader, the grabber, the link).
#: Frame-to-setpoint across the processes (`chasecam bench --fly-latency 30`, 2026-12-22):
#: 5 ms: median 17.0–23.1 ms, p99 54–91 ms (4 runs); 0.5 ms in fly and sitl: median
#: 14.9–17.4 ms, p99 24–57 ms (6 runs). Not in ``chasecam world``: with it there too its
#: render and encode took up to 2.5 times as long (its threads handing over ten times as
#: often), median 16–51 ms (4 runs; docs/fly.md).
REALTIME_SWITCH_INTERVAL_S = 0.0005


def realtime_process() -> None:
    """Set up this process for real-time work (the GIL hand-over interval)."""
    sys.setswitchinterval(REALTIME_SWITCH_INTERVAL_S)
