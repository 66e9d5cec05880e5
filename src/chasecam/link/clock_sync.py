"""The vehicle's boot clock mapped onto the pipeline's clock.

Every telemetry message carries ``time_boot_ms``; the pipeline needs its own time base.
The earliest-arrival estimate (``time_offset_s``: the smallest ``now − boot`` seen, since a
message never arrives before it was sent) is exact on a link without latency (lockstep).
On a live link TIMESYNC refines it: a request stamped with our time, answered with the
vehicle's (``tc1``, ns since boot); the reply with the shortest round trip gives
``offset = t_sent + rtt/2 − tc1``, never above the earliest-arrival bound.

A sample from well in the future of the mapping (``TIME_JUMP_S``), or far in its past
(``STALE_S``: time ran back), is not believed (ValueError); when the vehicle keeps doing
so for ``REBOOT_SAMPLES`` samples it has rebooted, and the mapping starts again.
"""

from __future__ import annotations

import math

TIMESYNC_PERIOD_S = 1.0
TIMESYNC_MAX_RTT_S = 0.2
TIME_JUMP_S = 0.5  # a sample from this far in the future of the clock mapping is not believed
STALE_S = 5.0  # nor one this much later than the mapping (time ran back: garbled or a reboot)
REBOOT_SAMPLES = 20


class ClockSync:
    """Boot time → pipeline time.

    Parameters
    ----------
    timesync : bool
        Ask with TIMESYNC (live links); without it the earliest-arrival estimate alone.
    """

    def __init__(self, timesync: bool = False) -> None:
        self.timesync = timesync
        self.time_offset_s: float | None = None  # earliest-arrival estimate, s
        self.ts_offset_s: float | None = None  # TIMESYNC's, s
        self.link_rtt_s: float | None = None
        self._best_rtt_s = math.inf
        self._sent: dict[int, float] = {}
        self._next_s = 0.0
        self._jumps = 0

    def offset(self) -> float | None:
        """Pipeline time minus vehicle boot time, s (None before any sample)."""
        if self.ts_offset_s is None:
            return self.time_offset_s
        if self.time_offset_s is None:
            return self.ts_offset_s
        return min(self.ts_offset_s, self.time_offset_s)

    def stamp(self, time_boot_ms: int, now_s: float) -> float:
        """The pipeline time of a sample stamped ``time_boot_ms`` and received at ``now_s``;
        ValueError for a sample whose clock jumped (it is dropped)."""
        off = now_s - time_boot_ms * 1e-3
        d = 0.0 if self.time_offset_s is None else off - self.time_offset_s
        if d < -TIME_JUMP_S or d > STALE_S:
            # Its clock stepped: hostile or garbled, or the vehicle rebooted. Believe it
            # only when it keeps doing so (a reboot), re-synchronising from scratch.
            self._jumps += 1
            if self._jumps < REBOOT_SAMPLES:
                raise ValueError("vehicle time jumped")
            self.time_offset_s = None
            self.ts_offset_s = None
            self._best_rtt_s = math.inf
        self._jumps = 0
        if self.time_offset_s is None or off < self.time_offset_s:
            self.time_offset_s = off
        stamp = time_boot_ms * 1e-3 + (self.offset() or self.time_offset_s)
        return min(stamp, now_s)

    def boot_ms(self, stamp_s: float | None) -> int:
        """Pipeline time ``stamp_s`` on the vehicle's boot clock, ms (0 if unknown)."""
        off = self.offset()
        if stamp_s is None or off is None:
            return 0
        return max(0, min(2**32 - 1, int(round((stamp_s - off) * 1e3))))

    def request(self, now_s: float) -> int | None:
        """The ``ts1`` (ns) of a TIMESYNC request to send now, or None."""
        if not self.timesync or now_s < self._next_s:
            return None
        ns = int(now_s * 1e9)
        self._sent[ns] = now_s
        if len(self._sent) > 8:
            self._sent.pop(next(iter(self._sent)))
        self._next_s = now_s + TIMESYNC_PERIOD_S
        return ns

    def on_reply(self, tc1: int, ts1: int, now_s: float) -> None:
        """A TIMESYNC reply (``tc1`` the vehicle's ns since boot, ``ts1`` our request's)."""
        sent = self._sent.pop(int(ts1), None)
        if sent is None or not 0 <= tc1 < 2**62:
            return
        rtt = now_s - sent
        if not 0.0 <= rtt <= TIMESYNC_MAX_RTT_S:
            return
        self.link_rtt_s = rtt
        if rtt <= self._best_rtt_s * 1.5 or self.ts_offset_s is None:
            self._best_rtt_s = min(rtt, self._best_rtt_s)
            self.ts_offset_s = sent + 0.5 * rtt - tc1 * 1e-9
