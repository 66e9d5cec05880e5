"""A UDP relay between a vehicle and a companion: the radio in a cross-process rehearsal.

It forwards the vehicle's ``udpout`` datagrams to the companion's ``udpin`` port and the
companion's replies back, records every MAVLink message the companion sends with its
arrival time (monotonic), learns the vehicle's boot time on this machine's Unix clock
from the earliest arrivals of its timestamped messages, and can cut the link both ways
(``cut = True``) as a radio out of range. Tests and the latency benchmark measure the
companion at this receiver, never from what the companion says about itself.
"""

from __future__ import annotations

import select
import socket
import threading
import time

from pymavlink.dialects.v20 import ardupilotmega as mavlink


class UdpRelay:
    """A UDP relay between a vehicle's ``udpout`` and ``chasecam fly``'s ``udpin``, on its
    own thread: it records every MAVLink message fly sends (with its wall time) and can
    cut the link both ways (``cut = True``), as a radio that goes out of range."""

    def __init__(self, fly_port: int) -> None:
        self.vehicle_side = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.vehicle_side.bind(("127.0.0.1", 0))
        self.vehicle_port = int(self.vehicle_side.getsockname()[1])
        self.fly_side = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.fly_side.bind(("127.0.0.1", 0))
        for s in (self.vehicle_side, self.fly_side):
            s.setblocking(False)
        self.fly_addr = ("127.0.0.1", fly_port)
        self.vehicle_addr: tuple[str, int] | None = None
        self.cut = False
        self.from_fly: list[tuple[float, object]] = []  # (wall time, message)
        self._rx = mavlink.MAVLink(None)
        self._rx.robust_parsing = True
        self._vrx = mavlink.MAVLink(None)
        self._vrx.robust_parsing = True
        self.vehicle_boot_unix_s: float | None = None
        self.epoch_offset_s = time.time() - time.monotonic()
        self._stop = False
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while not self._stop:
            ready, _, _ = select.select([self.vehicle_side, self.fly_side], [], [], 0.05)
            for src in ready:
                for _ in range(1000):  # drain what has arrived, datagram by datagram
                    try:
                        data, addr = src.recvfrom(65536)
                    except (BlockingIOError, InterruptedError, OSError):
                        break
                    self._forward(src, data, addr)

    def _forward(self, src: socket.socket, data: bytes, addr: tuple[str, int]) -> None:
        if src is self.vehicle_side:
            self.vehicle_addr = addr
            self._watch_vehicle(data)
            if not self.cut:
                self._send(self.fly_side, data, self.fly_addr)
            return
        now = time.monotonic()
        self.epoch_offset_s = time.time() - now
        try:
            msgs = self._rx.parse_buffer(data) or []
        except Exception:  # noqa: BLE001 - record what parses, forward everything
            msgs = []
        self.from_fly.extend((now, m) for m in msgs if m.get_type() != "BAD_DATA")
        if not self.cut and self.vehicle_addr is not None:
            self._send(self.vehicle_side, data, self.vehicle_addr)

    @staticmethod
    def _send(sock: socket.socket, data: bytes, addr: tuple[str, int]) -> None:
        try:
            sock.sendto(data, addr)
        except OSError:
            pass  # the other end is not listening (yet): a radio drops it

    def _watch_vehicle(self, data: bytes) -> None:
        """The vehicle's boot time on this machine's Unix clock, by earliest arrival."""
        now = time.time()
        try:
            msgs = self._vrx.parse_buffer(data) or []
        except Exception:  # noqa: BLE001 - a garbled datagram must not stop the relay
            return
        for m in msgs:
            if m.get_type() == "BAD_DATA":
                continue
            tb = getattr(m, "time_boot_ms", None)
            if tb is not None and m.get_srcComponent() == 1:
                boot = now - tb * 1e-3
                if self.vehicle_boot_unix_s is None or boot < self.vehicle_boot_unix_s:
                    self.vehicle_boot_unix_s = boot

    def sent(self, mtype: str, since: float = 0.0, until: float = float("inf")) -> list[object]:
        """Messages of ``mtype`` fly sent between two wall times."""
        return [m for t, m in list(self.from_fly) if m.get_type() == mtype and since <= t < until]

    def times(self, mtype: str) -> list[float]:
        """Wall times of fly's ``mtype`` messages."""
        return [t for t, m in list(self.from_fly) if m.get_type() == mtype]

    def close(self) -> None:
        self._stop = True
        self._thread.join(2.0)
        self.vehicle_side.close()
        self.fly_side.close()
