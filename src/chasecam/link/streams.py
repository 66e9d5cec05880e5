"""The telemetry streams the companion asks the flight controller for, and keeps asking.

Each stream is requested with SET_MESSAGE_INTERVAL until it arrives. Once it flows, its
rate is checked over windows of ``RATE_WINDOW_S``: another client on the same link (a
ground station's REQUEST_DATA_STREAM through a router) may have set it lower, and a
stream arriving at under half the rate asked for in ``SLOW_WINDOWS`` windows in a row is
asked for again (said once, as an Event). A lossy radio (30 % loss) or a short outage does
not look like that; a window in which nothing arrived at all is a link down, not a rate.
"""

from __future__ import annotations

from pymavlink.dialects.v20 import ardupilotmega as mavlink

# Streams the companion needs, as (msgid, interval s).
STREAMS: tuple[tuple[int, float], ...] = (
    (mavlink.MAVLINK_MSG_ID_ATTITUDE, 0.02),
    (mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, 0.04),
    (mavlink.MAVLINK_MSG_ID_GIMBAL_DEVICE_ATTITUDE_STATUS, 0.04),
    (mavlink.MAVLINK_MSG_ID_GPS_RAW_INT, 0.2),
    (mavlink.MAVLINK_MSG_ID_SYS_STATUS, 0.5),
    (mavlink.MAVLINK_MSG_ID_EXTENDED_SYS_STATE, 0.5),
    (mavlink.MAVLINK_MSG_ID_EKF_STATUS_REPORT, 0.2),
)
RETRY_S = 1.0
RATE_WINDOW_S = 5.0
SLOW_WINDOWS = 2
RATE_SHORTFALL = 0.5  # a stream below half its asked rate over the window is asked again


class StreamKeeper:
    """Which streams to (re)request, from what has arrived."""

    def __init__(self, streams: tuple[tuple[int, float], ...] = STREAMS) -> None:
        self.streams = streams
        self.ok: set[int] = set()
        self._next_s = 0.0
        self._count: dict[int, int] = {}
        self._window_s: float | None = None
        self._warned: set[int] = set()
        self._slow_runs: dict[int, int] = {}

    def seen(self, msgid: int) -> None:
        """A message of ``msgid`` arrived from the vehicle."""
        self.ok.add(msgid)
        self._count[msgid] = self._count.get(msgid, 0) + 1

    def due(self, now_s: float) -> tuple[list[tuple[int, float]], list[str]]:
        """(msgid, interval) pairs to request now — slow ones first, then missing ones —
        and a line for each stream found slow for the first time."""
        missing = [(m, i) for m, i in self.streams if m not in self.ok]
        out, said = self._slow(now_s)
        if now_s >= self._next_s and missing:
            out += missing
            self._next_s = now_s + RETRY_S
        return out, said

    def _slow(self, now_s: float) -> tuple[list[tuple[int, float]], list[str]]:
        if self._window_s is None:
            self._window_s = now_s
            self._count.clear()
            return [], []
        span = now_s - self._window_s
        if span < RATE_WINDOW_S:
            return [], []
        out: list[tuple[int, float]] = []
        said: list[str] = []
        if not any(self._count.get(mid, 0) for mid, _ in self.streams):
            # Nothing came at all: the link is down (the supervisor says so), not a rate.
            self._window_s = now_s
            return out, said
        for mid, interval in self.streams:
            got = self._count.get(mid, 0)
            slow = mid in self.ok and got < RATE_SHORTFALL * span / interval
            runs = self._slow_runs[mid] = self._slow_runs.get(mid, 0) + 1 if slow else 0
            if runs >= SLOW_WINDOWS:
                self._slow_runs[mid] = 0
                out.append((mid, interval))
                if mid not in self._warned:
                    self._warned.add(mid)
                    name = mavlink.mavlink_map[mid].msgname if mid in mavlink.mavlink_map else mid
                    said.append(
                        f"{name} arrives at {got / span:.1f} Hz, asked for "
                        f"{1.0 / interval:.0f} Hz: asking again (another client on the "
                        "link may have set its rate)"
                    )
        self._window_s = now_s
        self._count.clear()
        return out, said
