"""The fleet's wire format: one JSON object per message, with its version and schema.

``{"v": 1, "type": "PeerState", "fp": "<schema fingerprint>", "vehicle": …, "seq": …,
"epoch_s": …, "age_s": …, "home": [lat, lon, alt], "msg": {…}}``. ``epoch_s`` is the
sender's wall clock when it sent (companions on drones keep it from GPS or NTP),
``age_s`` how old the estimates were then, ``home`` the origin of the message's NED
positions. The message body is :mod:`chasecam.record.encode`'s JSON (the MCAP recording's
encoding), so a float survives bit for bit.

A peer running another wire version, or whose message type has other fields (a newer or
older chasecam), is refused with :class:`FleetDecodeError` naming what differs — never a
crash, never a half-read message.
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
import typing
from dataclasses import dataclass
from functools import cache

import orjson

from chasecam.msgs.fleet import PeerState
from chasecam.record.encode import dumps, from_plain, json_schema, to_plain

WIRE_VERSION = 1
MAX_BYTES = 64 * 1024
TYPES: dict[str, type] = {"PeerState": PeerState}


class FleetDecodeError(ValueError):
    """A fleet message that cannot be used; ``kind`` is malformed, version or schema."""

    def __init__(self, kind: str, reason: str) -> None:
        super().__init__(reason)
        self.kind = kind


@dataclass(frozen=True)
class Envelope:
    """A decoded fleet message, still in the sender's frame and clock."""

    vehicle: str
    seq: int
    epoch_s: float
    age_s: float
    home: tuple[float, float, float]
    msg: PeerState


@cache
def fingerprint(cls: type) -> str:
    """A short hash of a message type's JSON schema (its field names and types)."""
    schema = orjson.dumps(json_schema(cls), option=orjson.OPT_SORT_KEYS)
    return hashlib.sha256(schema).hexdigest()[:12]


def encode(
    msg: PeerState,
    vehicle: str,
    seq: int,
    epoch_s: float,
    age_s: float,
    home: tuple[float, float, float],
) -> bytes:
    """One message as the bytes a peer reads."""
    name = type(msg).__name__
    head = orjson.dumps(
        {
            "v": WIRE_VERSION,
            "type": name,
            "fp": fingerprint(type(msg)),
            "vehicle": vehicle,
            "seq": int(seq),
            "epoch_s": float(epoch_s),
            "age_s": float(age_s),
            "home": [float(h) for h in home],
        }
    )
    return head[:-1] + b',"msg":' + dumps(msg) + b"}"


def decode(data: bytes) -> Envelope:
    """Bytes from a peer → :class:`Envelope`; :class:`FleetDecodeError` says why not."""
    if len(data) > MAX_BYTES:
        raise FleetDecodeError("malformed", f"message of {len(data)} bytes (at most {MAX_BYTES})")
    try:
        d = orjson.loads(data)
    except orjson.JSONDecodeError as exc:
        raise FleetDecodeError("malformed", f"not JSON: {exc}") from None
    if not isinstance(d, dict):
        raise FleetDecodeError("malformed", "not a JSON object")
    v = d.get("v")
    if v != WIRE_VERSION:
        raise FleetDecodeError(
            "version", f"wire version {v!r}, this chasecam speaks {WIRE_VERSION}: update both"
        )
    name = d.get("type")
    if not isinstance(name, str):
        raise FleetDecodeError("malformed", "no message type")
    cls = TYPES.get(name)
    if cls is None:
        raise FleetDecodeError("schema", f"unknown message type {name!r}")
    if d.get("fp") != fingerprint(cls):
        raise FleetDecodeError(
            "schema",
            f"{cls.__name__} schema {d.get('fp')!r} differs from this chasecam's "
            f"{fingerprint(cls)!r} (another version): refused",
        )
    try:
        vehicle = str(d["vehicle"])
        seq = int(d["seq"])
        epoch_s, age_s = float(d["epoch_s"]), float(d["age_s"])
        home = tuple(float(h) for h in d["home"])
        body = d["msg"]
        if not isinstance(body, dict) or len(home) != 3:
            raise TypeError("msg must be an object and home three numbers")
        if not all(math.isfinite(x) for x in (epoch_s, age_s, *home)):
            raise ValueError("non-finite epoch, age or home")
        msg = from_plain(cls, body)
        _check_types(msg)
    except (KeyError, TypeError, ValueError) as exc:
        raise FleetDecodeError("malformed", f"bad {cls.__name__}: {exc}") from None
    return Envelope(vehicle, seq, epoch_s, age_s, home, msg)  # type: ignore[arg-type]


@cache
def _scalar_fields(cls: type) -> tuple[tuple[str, object], ...]:
    hints = typing.get_type_hints(cls)
    return tuple((f.name, hints[f.name]) for f in dataclasses.fields(cls))


def _check_types(obj: object) -> None:
    """Scalar fields of the declared types (JSON lets a peer send anything)."""
    for name, tp in _scalar_fields(type(obj)):
        v = getattr(obj, name)
        if dataclasses.is_dataclass(v):
            _check_types(v)
        elif tp is str and not isinstance(v, str):
            raise TypeError(f"{name} must be a string, got {v!r}")
        elif tp is bool and not isinstance(v, bool):
            raise TypeError(f"{name} must be true or false, got {v!r}")
        elif tp in (int, float) and (isinstance(v, bool) or not isinstance(v, int | float)):
            raise TypeError(f"{name} must be a number, got {v!r}")


__all__ = ["Envelope", "FleetDecodeError", "WIRE_VERSION", "decode", "encode", "to_plain"]
