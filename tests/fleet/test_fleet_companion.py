"""A companion that sees nothing still knows where the subject is from a fleet peer that
does: two companions, their fleet links over real Zenoh sessions, the peer's news fed to
the blind one's tracker."""

from __future__ import annotations

import socket
import time

import numpy as np
import pymap3d
from builders import flying
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from chasecam.bus import Bus
from chasecam.clock import SimClock
from chasecam.companion import Companion
from chasecam.companion.config import ConnectionConfig, DeploymentConfig
from chasecam.fleet import FleetConfig
from chasecam.geometry import PinholeCamera
from chasecam.msgs import Frame, Track, TrackSet
from chasecam.msgs import topics as T

HOME_A = (-31.9804, 115.8175, 20.0)
HOME_B = (-31.9790, 115.8190, 22.0)


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class _Sink:
    def __init__(self) -> None:
        self.data = b""

    def write(self, b: bytes) -> None:
        self.data += bytes(b)


def home_bytes(home) -> bytes:
    """An autopilot's HEARTBEAT and HOME_POSITION, as pymavlink encodes them."""
    sink = _Sink()
    mav = mavlink.MAVLink(sink, srcSystem=1, srcComponent=1)
    mav.heartbeat_send(2, 3, 0, 0, 3)
    mav.home_position_send(
        int(home[0] * 1e7), int(home[1] * 1e7), int(home[2] * 1e3), 0, 0, 0, [1, 0, 0, 0], 0, 0, 0
    )
    return sink.data


def companion(name: str, home, listen: int, connect: int | None) -> Companion:
    cfg = DeploymentConfig(
        connection=ConnectionConfig(vehicle_sysid=1, timesync=False, statustext=False),
        fleet=FleetConfig(
            enabled=True,
            vehicle=name,
            listen=[f"tcp/127.0.0.1:{listen}"],
            connect=[f"tcp/127.0.0.1:{connect}"] if connect else [],
        ),
    )
    cam = PinholeCamera.from_hfov(640, 480, 70.0)
    c = Companion(Bus(), SimClock(), cam, cfg)
    c.link.receive(home_bytes(home))
    assert c.link.home is not None
    return c


def test_a_blind_companion_tracks_the_subject_a_peer_sees() -> None:
    pa, pb = free_port(), free_port()
    a = companion("alpha", HOME_A, pa, None)
    b = companion("bravo", HOME_B, pb, pa)
    a.fleet.start()  # type: ignore[union-attr]
    b.fleet.start()  # type: ignore[union-attr]
    try:
        subj_a = np.array([40.0, 10.0, 0.0])  # where alpha sees the subject, alpha's NED
        lat, lon, alt = pymap3d.ned2geodetic(*subj_a, *HOME_A)
        truth_b = np.array(pymap3d.geodetic2ned(lat, lon, alt, *HOME_B))
        blank = np.zeros((480, 640, 3), np.uint8)
        t0 = time.monotonic()
        seq = 0
        while time.monotonic() - t0 < 6.0:
            t = time.monotonic() - t0
            for c in (a, b):
                c.clock.set(t)  # type: ignore[attr-defined]
            a.bus.publish(T.VEHICLE_STATE, flying(t, alt=12.0))
            tr = Track(
                t,
                9,
                np.r_[subj_a, 0.0, 0.0, 0.0],
                np.diag([0.5] * 3 + [0.05] * 3),
                "confirmed",
                True,
            )
            a.bus.publish(T.TRACKS, TrackSet(t, (tr,)))
            a.scheduler.run_due(t)
            b.scheduler.run_due(t)
            seq += 1
            b.bus.publish(T.FRAME, Frame(t, blank, seq))  # bravo's camera sees nothing
            sub = b.tracker.tracks
            if b.peer_fused > 20 and len(sub) and sub.confirmed.any():
                break
            time.sleep(1 / 30)
        assert b.peer_fused > 20, (b.fleet.counts, b.events)  # type: ignore[union-attr]
        subj = b.tracker.tracks  # the blind companion's tracks
        rows = np.flatnonzero(subj.confirmed)
        assert len(rows) == 1
        assert np.linalg.norm(subj.x[rows[0], :3] - truth_b) < 1.0  # in bravo's own frame
        assert np.linalg.norm(truth_b - subj_a) > 100  # the frames really differ
        assert any("peer alpha joined" in e.text for e in b.events)
    finally:
        b.fleet.close()  # type: ignore[union-attr]
        a.fleet.close()  # type: ignore[union-attr]
