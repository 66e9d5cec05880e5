"""An in-process stand-in for a Zenoh session: the lockstep simulation's fleet network.

A lockstep run of several vehicles must be deterministic and must not touch the network,
so its companions' fleet links share one :class:`LocalHub` instead of Zenoh sessions. It
offers the part of Zenoh's API that :class:`~chasecam.fleet.link.FleetLink` uses
(publishers, subscribers with ``*`` in a key segment, liveliness tokens and their
subscribers with history) and delivers every put at once, in order, on the caller's
thread. The bytes are the same as over Zenoh: the codec runs as on a real fleet.
:meth:`LocalHub.partition` cuts a session off (a fault), :meth:`LocalHub.heal` mends it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class _Payload:
    data: bytes

    def to_bytes(self) -> bytes:
        return self.data


@dataclass(frozen=True)
class Sample:
    """What a subscriber receives (Zenoh's Sample: key, payload, kind)."""

    key_expr: str
    payload: _Payload
    kind: str = "SampleKind.PUT"


def _matches(pattern: str, key: str) -> bool:
    p, k = pattern.split("/"), key.split("/")
    return len(p) == len(k) and all(a == "*" or a == b for a, b in zip(p, k, strict=True))


class _Entity:
    def __init__(self, undeclare: Callable[[], None]) -> None:
        self._undeclare = undeclare

    def undeclare(self) -> None:
        self._undeclare()


class _Publisher(_Entity):
    def __init__(self, session: LocalSession, key: str) -> None:
        super().__init__(lambda: None)
        self.session, self.key = session, key

    def put(self, data: bytes) -> None:
        self.session.hub.put(self.session, self.key, bytes(data))


class _Liveliness:
    def __init__(self, session: LocalSession) -> None:
        self.session = session

    def declare_token(self, key: str) -> _Entity:
        hub = self.session.hub
        hub.token(self.session, key, alive=True)
        return _Entity(lambda: hub.token(self.session, key, alive=False))

    def declare_subscriber(
        self, pattern: str, callback: Callable[[Sample], None], history: bool = False
    ) -> _Entity:
        hub, entry = self.session.hub, (self.session, pattern, callback)
        hub.live_subs.append(entry)
        if history:
            for owner, key in list(hub.tokens):
                if hub.connected(owner, self.session) and _matches(pattern, key):
                    callback(Sample(key, _Payload(b"")))
        return _Entity(lambda: hub.live_subs.remove(entry) if entry in hub.live_subs else None)


class LocalSession:
    """One companion's session on the hub."""

    def __init__(self, hub: LocalHub, name: str) -> None:
        self.hub, self.name = hub, name
        self.open = True

    def declare_publisher(self, key: str) -> _Publisher:
        return _Publisher(self, key)

    def declare_subscriber(self, pattern: str, callback: Callable[[Sample], None]) -> _Entity:
        entry = (self, pattern, callback)
        self.hub.subs.append(entry)
        return _Entity(lambda: self.hub.subs.remove(entry) if entry in self.hub.subs else None)

    def liveliness(self) -> _Liveliness:
        return _Liveliness(self)

    def close(self) -> None:
        self.hub.close(self)


class LocalHub:
    """The in-process fleet network (see the module docstring)."""

    def __init__(self) -> None:
        self.subs: list[tuple[LocalSession, str, Callable[[Sample], None]]] = []
        self.live_subs: list[tuple[LocalSession, str, Callable[[Sample], None]]] = []
        self.tokens: list[tuple[LocalSession, str]] = []
        self.cut: set[str] = set()
        self.delivered = 0

    def session(self, name: str) -> LocalSession:
        """A new session (what ``zenoh.open`` returns for a FleetLink)."""
        return LocalSession(self, name)

    def connected(self, a: LocalSession, b: LocalSession) -> bool:
        return a is b or (a.open and b.open and a.name not in self.cut and b.name not in self.cut)

    def put(self, src: LocalSession, key: str, data: bytes) -> None:
        for dst, pattern, cb in list(self.subs):
            if dst is not src and self.connected(src, dst) and _matches(pattern, key):
                self.delivered += 1
                cb(Sample(key, _Payload(data)))

    def token(self, owner: LocalSession, key: str, alive: bool) -> None:
        if alive:
            self.tokens.append((owner, key))
        elif (owner, key) in self.tokens:
            self.tokens.remove((owner, key))
        self._announce(owner, key, alive)

    def _announce(self, owner: LocalSession, key: str, alive: bool) -> None:
        kind = "SampleKind.PUT" if alive else "SampleKind.DELETE"
        for dst, pattern, cb in list(self.live_subs):
            if dst is not owner and _matches(pattern, key):
                cb(Sample(key, _Payload(b""), kind))

    def close(self, s: LocalSession) -> None:
        for owner, key in [t for t in self.tokens if t[0] is s]:
            self.token(owner, key, alive=False)
        self.subs = [e for e in self.subs if e[0] is not s]
        self.live_subs = [e for e in self.live_subs if e[0] is not s]
        s.open = False

    def partition(self, name: str) -> None:
        """Cut session ``name`` off from the others (its peers see its tokens go)."""
        self.cut.add(name)
        for owner, key in self.tokens:
            if owner.name == name:
                self._announce(owner, key, alive=False)
            else:
                for dst, pattern, cb in list(self.live_subs):
                    if dst.name == name and _matches(pattern, key):
                        cb(Sample(key, _Payload(b""), "SampleKind.DELETE"))

    def heal(self, name: str) -> None:
        """Mend a partition (tokens on both sides are announced again)."""
        self.cut.discard(name)
        for owner, key in self.tokens:
            for dst, pattern, cb in list(self.live_subs):
                if dst is not owner and (owner.name == name or dst.name == name):
                    if _matches(pattern, key):
                        cb(Sample(key, _Payload(b"")))


def session_factory(hub: LocalHub, name: str) -> Callable[[Any], LocalSession]:
    """A ``zenoh.open`` replacement bound to ``hub`` (its config argument is ignored)."""
    return lambda _config: hub.session(name)
