"""Helpers that run ``chasecam sitl`` as a separate process and talk to it over UDP.

Two pymavlink clients are connected: a ground station (sysid 255, compid 190) and a
companion (sysid 1, compid 191), each on its own ``--out udpout:`` endpoint, as with
ArduPilot's SITL and MAVProxy. Every read has a timeout and the process is always
killed (generator finalisers, used by the fixtures in conftest.py).
"""

from __future__ import annotations

import math
import os
import socket
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path

from pymavlink import mavutil

ROOT = Path(__file__).resolve().parents[2]
CHASECAM = [sys.executable, "-m", "chasecam.app.cli"]
SPEEDUP = 10.0


def free_udp_port() -> int:
    """An unused local UDP port."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def free_tcp_port() -> int:
    """An unused local TCP port."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class Client:
    """One pymavlink client of the SITL with helpers that wait on socket reads."""

    def __init__(
        self, conn: mavutil.mavfile, sysid: int, compid: int, hb_type: int, hb_autopilot: int
    ) -> None:
        self.conn = conn
        self.sysid = sysid
        self.compid = compid
        self.hb_type = hb_type
        self.hb_autopilot = hb_autopilot
        self.heartbeats = True
        self._last_hb = 0.0
        self.texts: list[str] = []
        self.last: dict[str, object] = {}

    @property
    def mav(self) -> object:
        return self.conn.mav

    def tick(self) -> None:
        """Send our heartbeat if 50 ms (wall) have passed: ≥ 1 Hz of simulated time."""
        now = time.monotonic()
        if self.heartbeats and now - self._last_hb > 0.05:
            self._last_hb = now
            self.conn.mav.heartbeat_send(self.hb_type, self.hb_autopilot, 0, 0, 4)

    def recv(self, timeout: float = 0.05) -> object | None:
        """One message from the vehicle (or None after ``timeout`` s)."""
        self.tick()
        m = self.conn.recv_match(blocking=True, timeout=timeout)
        if m is None:
            return None
        t = m.get_type()
        if t == "BAD_DATA":
            return None
        self.last[t] = m
        if t == "STATUSTEXT":
            self.texts.append(m.text)
        return m

    def wait(
        self,
        mtype: str | tuple[str, ...] | None = None,
        cond: Callable[[object], bool] | None = None,
        timeout: float = 10.0,
    ) -> object:
        """The first message of ``mtype`` satisfying ``cond``; AssertionError after ``timeout``."""
        types = (mtype,) if isinstance(mtype, str) else mtype
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            m = self.recv()
            if m is None:
                continue
            if types is not None and m.get_type() not in types:
                continue
            if src_ok(m) and (cond is None or cond(m)):
                return m
        raise AssertionError(
            f"no {mtype} matching the condition within {timeout} s (last texts: {self.texts[-5:]})"
        )

    def none_within(
        self, mtype: str, cond: Callable[[object], bool] | None = None, timeout: float = 1.0
    ) -> None:
        """Assert that no ``mtype`` matching ``cond`` arrives within ``timeout`` s."""
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            m = self.recv()
            if m is not None and m.get_type() == mtype and (cond is None or cond(m)):
                raise AssertionError(f"unexpected {m}")

    def text(self, needle: str, timeout: float = 10.0) -> str:
        """Wait for a STATUSTEXT containing ``needle`` (also one already received)."""
        for t in self.texts:
            if needle in t:
                return t
        m = self.wait("STATUSTEXT", lambda m: needle in m.text, timeout)
        return m.text

    def command(
        self,
        cmd: int,
        *params: float,
        timeout: float = 5.0,
        target_system: int = 1,
        target_component: int = 1,
    ) -> int:
        """COMMAND_LONG and the result of its COMMAND_ACK."""
        p = list(params) + [0.0] * (7 - len(params))
        self.conn.mav.command_long_send(target_system, target_component, cmd, 0, *p)
        ack = self.wait("COMMAND_ACK", lambda m: m.command == cmd and self.for_me(m), timeout)
        return int(ack.result)

    def for_me(self, m: object) -> bool:
        """Whether a targeted message is addressed to this client."""
        return m.target_system == self.sysid and m.target_component == self.compid

    def command_int(
        self,
        cmd: int,
        frame: int,
        p1: float = 0,
        p2: float = 0,
        p3: float = 0,
        p4: float = 0,
        x: int = 0,
        y: int = 0,
        z: float = 0,
        timeout: float = 5.0,
    ) -> int:
        """COMMAND_INT and the result of its COMMAND_ACK."""
        self.conn.mav.command_int_send(1, 1, frame, cmd, 0, 0, p1, p2, p3, p4, x, y, z)
        return int(
            self.wait("COMMAND_ACK", lambda m: m.command == cmd and self.for_me(m), timeout).result
        )

    def interval(self, msgid: int, hz: float) -> int:
        """SET_MESSAGE_INTERVAL at ``hz`` (simulated)."""
        return self.command(511, msgid, 1e6 / hz)

    def mode(self) -> int:
        """The vehicle's custom_mode from its next heartbeat."""
        return int(self.wait("HEARTBEAT").custom_mode)

    def wait_mode(self, mode: int, timeout: float = 20.0) -> None:
        self.wait("HEARTBEAT", lambda m: m.custom_mode == mode, timeout)

    def set_mode(self, mode: int) -> int:
        return self.command(176, 1, mode)

    def param_set(self, name: str, value: float) -> object:
        self.conn.mav.param_set_send(1, 1, name.encode(), value, 9)
        return self.wait("PARAM_VALUE", lambda m: m.param_id == name, 5.0)

    def rel_alt_m(self) -> float:
        return self.wait("GLOBAL_POSITION_INT").relative_alt * 1e-3

    def ready(self) -> None:
        """Stream GPS_RAW_INT and GLOBAL_POSITION_INT; wait for a 3D fix and an estimate."""
        assert self.interval(24, 5) == 0 and self.interval(33, 10) == 0
        self.wait("GPS_RAW_INT", lambda m: m.fix_type >= 3, 10)
        self.wait("GPS_RAW_INT")  # one more fix: the estimate has fused it

    def takeoff(self, alt_m: float = 10.0) -> None:
        """GUIDED, arm, NAV_TAKEOFF and wait until within 1 m of ``alt_m``."""
        self.ready()
        assert self.set_mode(4) == 0
        assert self.command(400, 1) == 0
        assert self.command(22, 0, 0, 0, 0, 0, 0, alt_m) == 0
        self.wait("GLOBAL_POSITION_INT", lambda m: m.relative_alt > (alt_m - 1.0) * 1000, 30)


def src_ok(m: object) -> bool:
    """Messages the tests look at come from the autopilot (1/1)."""
    return m.get_srcSystem() == 1 and m.get_srcComponent() == 1


class Sitl:
    """A running ``chasecam sitl`` process and its two clients."""

    def __init__(self, proc: subprocess.Popen, gcs: Client, comp: Client) -> None:
        self.proc = proc
        self.gcs = gcs
        self.comp = comp

    def output(self) -> str:
        return ""


def _connect(port: int, sysid: int, compid: int, hb_type: int, hb_ap: int) -> Client:
    conn = mavutil.mavlink_connection(
        f"udpin:127.0.0.1:{port}",
        source_system=sysid,
        source_component=compid,
        dialect="ardupilotmega",
    )
    return Client(conn, sysid, compid, hb_type, hb_ap)


def start_sitl(
    tmp_path: Path,
    params: dict[str, float] | None = None,
    extra: list[str] | None = None,
    speedup: float = SPEEDUP,
) -> Iterator[Sitl]:
    """Start the process with two endpoints; always killed when the generator closes."""
    gport, cport = free_udp_port(), free_udp_port()
    args = [
        *CHASECAM,
        "sitl",
        "--quiet",
        "--speedup",
        str(speedup),
        "--seed",
        "1",
        "--out",
        f"udpout:127.0.0.1:{gport}",
        "--out",
        f"udpout:127.0.0.1:{cport}",
    ]
    if params:
        parm = tmp_path / "test.parm"
        parm.write_text("".join(f"{k} {v}\n" for k, v in params.items()))
        args += ["--params", str(parm)]
    args += extra or []
    gcs = _connect(gport, 255, 190, 6, 8)
    comp = _connect(cport, 1, 191, 18, 8)
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    proc = subprocess.Popen(
        args, cwd=ROOT, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE
    )
    try:
        gcs.wait("HEARTBEAT", timeout=20)
        comp.wait("HEARTBEAT", timeout=20)
        yield Sitl(proc, gcs, comp)
    finally:
        proc.kill()
        proc.wait(timeout=10)
        if proc.stderr is not None:
            proc.stderr.close()
        gcs.conn.close()
        comp.conn.close()


def close_to(a: float, b: float, tol: float) -> bool:
    return math.isfinite(a) and abs(a - b) <= tol
