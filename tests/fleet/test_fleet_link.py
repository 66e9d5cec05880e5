"""Two companions' fleet links over real Zenoh sessions on loopback."""

from __future__ import annotations

import socket
import time

import numpy as np
import pymap3d
import pytest
from builders import flying

from chasecam.bus import Bus
from chasecam.clock import SimClock
from chasecam.fleet import FleetConfig, FleetLink, frames
from chasecam.fleet.codec import WIRE_VERSION, FleetDecodeError, decode, encode
from chasecam.msgs import Event, Track, TrackSet
from chasecam.msgs import topics as T
from chasecam.msgs.fleet import PeerState
from chasecam.schema import ConfigError

HOME_A = (-31.9804, 115.8175, 20.0)
HOME_B = (-31.9780, 115.8205, 25.0)  # about 390 m away


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class Node:
    """One companion's bus, clock and fleet link (the clock follows the wall here)."""

    def __init__(self, name: str, home, listen: int, connect: int | None) -> None:
        self.bus, self.clock = Bus(), SimClock()
        self.peers: list[PeerState] = []
        self.events: list[Event] = []
        self.bus.subscribe(T.FLEET_PEER, self.peers.append)
        self.bus.subscribe(T.EVENT, self.events.append)
        cfg = FleetConfig(
            enabled=True,
            vehicle=name,
            listen=[f"tcp/127.0.0.1:{listen}"],
            connect=[f"tcp/127.0.0.1:{connect}"] if connect else [],
            peer_timeout_s=1.0,
        )
        self.t0 = time.monotonic()
        self.link = FleetLink(self.bus, self.clock, cfg, name, lambda: home)

    def step(self) -> None:
        self.clock.set(time.monotonic() - self.t0)
        self.link.tick(self.clock.now_s())

    def texts(self) -> list[str]:
        return [e.text for e in self.events]


def run_until(nodes, cond, timeout_s: float = 8.0) -> bool:
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        for n in nodes:
            n.step()
        if cond():
            return True
        time.sleep(0.02)
    return False


def subject_track(stamp_s: float, pos) -> TrackSet:
    state = np.r_[pos, 1.0, 0.5, 0.0]
    tr = Track(stamp_s, 4, state, np.diag([1.0, 1.0, 4.0, 0.1, 0.1, 0.1]), "confirmed", True)
    return TrackSet(stamp_s, (tr,))


@pytest.fixture
def pair():
    pa, pb = free_port(), free_port()
    a = Node("alpha", HOME_A, pa, None)
    b = Node("bravo", HOME_B, pb, pa)
    a.link.start()
    b.link.start()
    yield a, b
    b.link.close()
    a.link.close()


def test_a_peer_news_arrives_in_the_receivers_frame(pair) -> None:
    a, b = pair
    a.bus.publish(T.VEHICLE_STATE, flying(0.0, alt=12.0, pos_ne=(10.0, -5.0)))
    a.bus.publish(T.TRACKS, subject_track(0.0, [30.0, 20.0, 0.0]))
    b.bus.publish(T.VEHICLE_STATE, flying(0.0, alt=10.0))
    assert run_until([a, b], lambda: b.peers and a.peers), (b.texts(), a.texts())
    got = b.peers[-1]
    assert got.vehicle == "alpha" and got.sees_subject and got.subject is not None
    # alpha's subject at (30, 20, 0) about A is, about B, where pymap3d puts it
    lat, lon, alt = pymap3d.ned2geodetic(30.0, 20.0, 0.0, *HOME_A)
    want = np.array(pymap3d.geodetic2ned(lat, lon, alt, *HOME_B))
    assert np.allclose(got.subject.state[:3], want, atol=1e-6)
    assert abs(np.linalg.norm(want[:2]) - 0) > 300  # the homes really are apart
    assert "fleet: peer alpha joined" in b.texts()
    assert b.link.counts.received >= 1 and a.link.counts.received >= 1


def test_a_lost_peer_is_said_and_its_return_too(pair) -> None:
    a, b = pair
    a.bus.publish(T.VEHICLE_STATE, flying(0.0, alt=10.0))
    b.bus.publish(T.VEHICLE_STATE, flying(0.0, alt=10.0))
    assert run_until([a, b], lambda: b.peers and a.peers)
    a.link.close()  # alpha's session drops
    assert run_until([b], lambda: any("peer alpha lost" in t for t in b.texts())), b.texts()
    assert b.link.live_peers() == []
    a.link.start()  # and comes back
    n = len(b.peers)
    assert run_until([a, b], lambda: len(b.peers) > n), b.texts()
    assert "fleet: peer alpha back" in b.texts()


def test_other_versions_stale_and_malformed_news_is_refused_and_counted(pair) -> None:
    a, b = pair
    b.bus.publish(T.VEHICLE_STATE, flying(0.0, alt=10.0))
    msg = PeerState("zulu", 0.0, [1, 2, 3], [0, 0, 0], 1.0, "FOLLOW")
    good = encode(msg, "zulu", 1, time.time(), 0.0, HOME_A)
    newer = good.replace(b'"v":%d' % WIRE_VERSION, b'"v":%d' % (WIRE_VERSION + 1))
    other_schema = good.replace(b'"fp":"', b'"fp":"x')
    stale = encode(msg, "zulu", 2, time.time() - 10.0, 0.0, HOME_A)
    junk = [b"", b"\xff\xfe", b"[1,2]", b'{"v":1}', good.replace(b'"FOLLOW"', b"null")]
    nan_pos = good.replace(b'"vehicle_pos_ned_m":[1.0,2.0,3.0]', b'"vehicle_pos_ned_m":[1.0]')
    pub = a.link._session.declare_publisher("chasecam/zulu/state")
    time.sleep(0.3)
    for data in (newer, other_schema, stale, *junk, nan_pos):
        pub.put(data)
    pub.undeclare()
    c = b.link.counts
    assert run_until([b], lambda: c.refused + c.stale + c.malformed >= 9), c
    assert (c.refused, c.stale, c.malformed) == (2, 1, 6)
    assert not [p for p in b.peers if p.vehicle == "zulu"]
    said = [t for t in b.texts() if "zulu" in t]
    assert len(said) == 1 and "wire version 2" in said[0]  # said once, with the reason
    assert b.link.receive(good, b.clock.now_s()) is not None  # the good one still works


def test_decode_says_what_is_wrong() -> None:
    msg = PeerState("a", 0.0, [1, 2, 3], [0, 0, 0], 1.0, "FOLLOW")
    data = encode(msg, "a", 1, 1e9, 0.0, HOME_A)
    assert decode(data).msg.vehicle_pos_ned_m.tolist() == [1.0, 2.0, 3.0]
    with pytest.raises(FleetDecodeError, match="wire version"):
        decode(data.replace(b'"v":1', b'"v":0'))
    with pytest.raises(FleetDecodeError) as e:
        decode(data.replace(b'"fp":"', b'"fp":"0'))
    assert e.value.kind == "schema"
    with pytest.raises(FleetDecodeError) as e:
        decode(b"x" * 70_000)
    assert e.value.kind == "malformed"


def test_frames_round_trip_and_rotate_covariances() -> None:
    P = np.diag([1.0, 4.0, 9.0, 0.1, 0.2, 0.3])
    x = np.array([100.0, -50.0, 2.0, 3.0, 1.0, 0.0])
    x2, P2 = frames.state6(x, P, HOME_A, HOME_B)
    x3, P3 = frames.state6(x2, P2, HOME_B, HOME_A)
    assert np.allclose(x3, x, atol=1e-6) and np.allclose(P3, P, atol=1e-9)
    assert np.allclose(np.linalg.eigvalsh(P2), np.linalg.eigvalsh(P))  # a rotation
    R = frames.rotation(HOME_A, HOME_B)
    assert 1e-5 < np.abs(R - np.eye(3)).max() < 1e-3  # ~390 m: 6e-5 rad


def test_bad_fleet_config_is_refused() -> None:
    with pytest.raises(ConfigError, match="fleet.vehicle"):
        FleetConfig(vehicle="a/b")
    with pytest.raises(ConfigError, match="router"):
        FleetConfig(mode="client")
