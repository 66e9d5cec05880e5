"""The fleet link: this companion's bus joined to its peers' over Zenoh.

Key expressions: ``chasecam/<vehicle>/state`` carries each vehicle's
:class:`~chasecam.msgs.fleet.PeerState` (:mod:`chasecam.fleet.codec`),
``chasecam/<vehicle>/alive`` is its Zenoh liveliness token — it disappears when the
vehicle's session ends or the network parts, which is how a lost peer is told from a
quiet one. Peer to peer by default with the endpoints given; a router (zenohd) with
``mode: client``.

Zenoh delivers on its own threads; they only queue the bytes. :meth:`FleetLink.tick`,
run by the companion's scheduler, sends this vehicle's news and hands the peers' to the
bus on the pipeline's thread, so the pipeline stays single-threaded. Each peer message:

- refused and counted if it cannot be read (``malformed``), is of another wire version
  or schema (``refused``, said once per peer), is older than ``stale_s`` when it arrives
  (``stale``: its send time on the sender's wall clock plus the age it declared), is not
  newer than the last one from that peer (``reordered``), or claims this vehicle's name;
- otherwise converted to this vehicle's NED frame (:mod:`chasecam.fleet.frames`) and clock
  and published on ``fleet/peer``.

Peers joining, lost (liveliness gone, or silent for ``peer_timeout_s``) and back are
said on ``events``: "fleet: peer b lost — going on alone".
"""

from __future__ import annotations

import collections
import json
import logging
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from chasecam.bus import Bus
from chasecam.clock import Clock
from chasecam.fleet import frames
from chasecam.fleet.codec import FleetDecodeError, decode, encode
from chasecam.fleet.config import FleetConfig
from chasecam.msgs import Event, SupervisorState, Track, TrackSet, VehicleState
from chasecam.msgs import topics as T
from chasecam.msgs.fleet import PeerSighting, PeerState

log = logging.getLogger("chasecam.fleet")

Home = tuple[float, float, float]


def zenoh_config(cfg: FleetConfig) -> Any:
    """The Zenoh session config for ``cfg`` (explicit endpoints; scouting as configured)."""
    import zenoh

    c = zenoh.Config()
    c.insert_json5("mode", json.dumps(cfg.mode))
    if cfg.listen:
        c.insert_json5("listen/endpoints", json.dumps(list(cfg.listen)))
    if cfg.connect:
        c.insert_json5("connect/endpoints", json.dumps(list(cfg.connect)))
    c.insert_json5("scouting/multicast/enabled", json.dumps(bool(cfg.multicast_scouting)))
    return c


@dataclass
class PeerInfo:
    """What this vehicle knows of one peer."""

    name: str
    last_epoch_s: float = -np.inf
    last_rx_s: float = -np.inf
    alive: bool = False
    lost: bool = False
    refused_said: bool = False
    messages: int = 0


@dataclass
class FleetCounts:
    """Messages sent, received and refused, by reason."""

    sent: int = 0
    received: int = 0
    malformed: int = 0
    refused: int = 0
    stale: int = 0
    reordered: int = 0
    name_clash: int = 0
    no_home: int = 0
    by_peer: dict[str, int] = field(default_factory=dict)


class FleetLink:
    """Shares this vehicle's news with the fleet and brings the peers' onto the bus.

    Parameters
    ----------
    bus, clock : Bus, Clock
        The companion's bus and clock.
    cfg : FleetConfig
        Endpoints, rates, the stale limit.
    vehicle : str
        This vehicle's fleet name.
    home_fn : callable
        This vehicle's home (lat, lon, alt AMSL) or None while unknown.
    epoch_fn : callable
        The wall clock shared by the fleet (s since 1970; GPS- or NTP-disciplined on a
        drone). A lockstep simulation passes its simulated clock.
    open_session : callable, optional
        Opens the session from a Zenoh config (default ``zenoh.open``); a lockstep
        simulation passes its in-process hub's (:mod:`chasecam.fleet.local`).
    """

    def __init__(
        self,
        bus: Bus,
        clock: Clock,
        cfg: FleetConfig,
        vehicle: str,
        home_fn: Callable[[], Home | None],
        epoch_fn: Callable[[], float] = time.time,
        open_session: Callable[[Any], Any] | None = None,
    ) -> None:
        self.bus, self.clock, self.cfg = bus, clock, cfg
        self.open_session = open_session
        self.vehicle = vehicle
        self.home_fn, self.epoch_fn = home_fn, epoch_fn
        self.counts = FleetCounts()
        self.peers: dict[str, PeerInfo] = {}
        self._inbox: collections.deque[tuple[str, Any]] = collections.deque(maxlen=10_000)
        self._seq = 0
        self._vehicle: VehicleState | None = None
        self._subject: Track | None = None
        self._sees = False
        self._state = "STANDBY"
        self.sighting: PeerSighting | None = None  # this camera's last bearing to the subject
        self._session: Any = None
        self._entities: list[Any] = []
        self._next_send_s = -np.inf
        bus.subscribe(T.VEHICLE_STATE, self._on_vehicle)
        bus.subscribe(T.TRACKS, self._on_tracks)
        bus.subscribe(T.SUPERVISOR, self._on_supervisor)

    # -- Zenoh session -------------------------------------------------------------------
    def start(self) -> None:
        """Open the Zenoh session, declare the publisher, subscribers and liveliness."""
        if self.open_session is not None:
            s = self.open_session(None)
        else:
            import zenoh

            s = zenoh.open(zenoh_config(self.cfg))
        self._session = s
        self._pub = s.declare_publisher(f"chasecam/{self.vehicle}/state")
        q = self._inbox
        self._entities = [
            self._pub,
            s.declare_subscriber("chasecam/*/state", lambda smp: q.append(("msg", smp))),
            s.liveliness().declare_token(f"chasecam/{self.vehicle}/alive"),
            s.liveliness().declare_subscriber(
                "chasecam/*/alive", lambda smp: q.append(("alive", smp)), history=True
            ),
        ]
        log.info(
            "fleet: %s joined (%s; listen %s, connect %s)",
            self.vehicle,
            self.cfg.mode,
            self.cfg.listen or "default",
            self.cfg.connect or "none",
        )

    def close(self) -> None:
        """Leave the fleet (peers see this vehicle's liveliness token go)."""
        if self._session is None:
            return
        for e in reversed(self._entities):
            try:
                e.undeclare()
            except Exception:  # noqa: BLE001 - closing anyway
                pass
        self._entities = []
        self._session.close()
        self._session = None

    # -- local news ------------------------------------------------------------------------
    def _on_vehicle(self, s: VehicleState) -> None:
        self._vehicle = s

    def _on_tracks(self, ts: TrackSet) -> None:
        self._subject = ts.subject()
        self._sees = self._subject is not None and self._subject.status == "confirmed"

    def _on_supervisor(self, st: SupervisorState) -> None:
        self._state = st.state

    def news(self, now_s: float) -> PeerState | None:
        """This vehicle's news now (None until it knows where it is)."""
        v = self._vehicle
        if v is None:
            return None
        sig = float(np.sqrt(max(0.0, 0.5 * (v.pos_cov_ned_m2[0, 0] + v.pos_cov_ned_m2[1, 1]))))
        return PeerState(
            self.vehicle,
            v.stamp_s,
            v.pos_ned_m,
            v.vel_ned_m_s,
            sig,
            self._state,
            self._subject,
            self._sees,
            self.sighting if self._sees else None,
        )

    # -- the scheduler's task --------------------------------------------------------------
    def tick(self, now_s: float) -> None:
        """Send this vehicle's news when due; deliver the peers' that arrived."""
        home = self.home_fn()
        if self._session is not None and home is not None and now_s >= self._next_send_s:
            self._next_send_s = now_s + 1.0 / self.cfg.share_hz
            msg = self.news(now_s)
            if msg is not None:
                self._seq += 1
                age = max(0.0, now_s - msg.stamp_s)
                self._pub.put(encode(msg, self.vehicle, self._seq, self.epoch_fn(), age, home))
                self.counts.sent += 1
        while self._inbox:
            kind, smp = self._inbox.popleft()
            if kind == "alive":
                self._on_alive(smp, now_s)
            else:
                self._on_message(smp.payload.to_bytes(), now_s, home)
        self._check_silence(now_s)

    def receive(self, data: bytes, now_s: float) -> PeerState | None:
        """One peer message's bytes (what the subscriber queues); the converted news or None."""
        return self._on_message(data, now_s, self.home_fn())

    def _on_message(self, data: bytes, now_s: float, home: Home | None) -> PeerState | None:
        c = self.counts
        try:
            env = decode(data)
        except FleetDecodeError as exc:
            if exc.kind == "malformed":
                c.malformed += 1
                log.debug("fleet: malformed message dropped: %s", exc)
            else:
                c.refused += 1
                self._say_refused(data, str(exc), now_s)
            return None
        if env.vehicle == self.vehicle:
            if env.seq != self._seq or env.epoch_s > self.epoch_fn() + 1e-6:
                c.name_clash += 1  # another vehicle with this name, not our own echo
                if c.name_clash == 1:
                    self._event(
                        now_s,
                        "peer_refused",
                        f"fleet: another vehicle calls itself {self.vehicle!r}: ignored; "
                        "give each vehicle its own fleet.vehicle",
                        "warning",
                    )
            return None
        delay = (self.epoch_fn() - env.epoch_s) + env.age_s
        if delay > self.cfg.stale_s:
            c.stale += 1
            return None
        p = self.peers.setdefault(env.vehicle, PeerInfo(env.vehicle))
        if env.epoch_s <= p.last_epoch_s:
            c.reordered += 1
            return None
        if home is None:
            c.no_home += 1
            return None
        p.last_epoch_s, p.last_rx_s = env.epoch_s, now_s
        p.messages += 1
        c.received += 1
        c.by_peer[env.vehicle] = c.by_peer.get(env.vehicle, 0) + 1
        if p.lost or p.messages == 1:
            back = p.lost
            p.lost = False
            self._event(
                now_s,
                "peer_joined",
                f"fleet: peer {env.vehicle} {'back' if back else 'joined'}",
                "info",
            )
        msg = self._to_local(env.msg, env.home, home, now_s - max(0.0, delay))
        self.bus.publish(T.FLEET_PEER, msg)
        return msg

    def _to_local(self, m: PeerState, peer_home: Home, home: Home, stamp_s: float) -> PeerState:
        R = frames.rotation(peer_home, home)
        subj = m.subject
        if subj is not None:
            x, P = frames.state6(subj.state, subj.cov, peer_home, home)
            subj = replace(subj, stamp_s=subj.stamp_s + (stamp_s - m.stamp_s), state=x, cov=P)
        sight = m.sighting
        if sight is not None:  # its own time, on this clock: the same delay as the news'
            sight = replace(
                sight,
                stamp_s=sight.stamp_s + (stamp_s - m.stamp_s),
                apex_ned_m=frames.point(sight.apex_ned_m, peer_home, home),
                axis=R @ sight.axis,
                basis=R @ sight.basis,
                apex_cov_ned_m2=R @ sight.apex_cov_ned_m2 @ R.T,
            )
        return replace(
            m,
            sighting=sight,
            stamp_s=stamp_s,
            vehicle_pos_ned_m=frames.point(m.vehicle_pos_ned_m, peer_home, home),
            vehicle_vel_ned_m_s=R @ m.vehicle_vel_ned_m_s,
            subject=subj,
        )

    def _say_refused(self, data: bytes, why: str, now_s: float) -> None:
        name = "?"
        try:
            name = str(json.loads(data).get("vehicle", "?"))
        except (ValueError, AttributeError):
            pass
        p = self.peers.setdefault(name, PeerInfo(name))
        if not p.refused_said:
            p.refused_said = True
            self._event(now_s, "peer_refused", f"fleet: peer {name}: {why}", "warning")

    def _on_alive(self, smp: Any, now_s: float) -> None:
        parts = str(smp.key_expr).split("/")
        if len(parts) != 3 or parts[1] == self.vehicle:
            return
        name = parts[1]
        p = self.peers.setdefault(name, PeerInfo(name))
        gone = "DELETE" in str(smp.kind)
        p.alive = not gone
        if gone and not p.lost:
            p.lost = True
            self._event(now_s, "peer_lost", f"fleet: peer {name} lost — going on alone", "warning")

    def _check_silence(self, now_s: float) -> None:
        for p in self.peers.values():
            if not p.lost and p.messages and now_s - p.last_rx_s > self.cfg.peer_timeout_s:
                p.lost = True
                self._event(
                    now_s,
                    "peer_lost",
                    f"fleet: peer {p.name} silent for {now_s - p.last_rx_s:.1f} s — going on alone",
                    "warning",
                )

    def _event(self, now_s: float, kind: str, text: str, severity: str) -> None:
        (log.warning if severity == "warning" else log.info)("%s", text)
        self.bus.publish(T.EVENT, Event(now_s, kind, text, severity))

    def live_peers(self) -> list[str]:
        """Names of the peers heard from and not lost."""
        return sorted(n for n, p in self.peers.items() if p.messages and not p.lost)
