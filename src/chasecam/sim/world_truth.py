"""The world process's truth file: JSON lines, each with a ``"type"``.

::

    {"type": "header", "format": "chasecam-world-truth/1", "scenario": "walk", "seed": 1,
     "camera": {"width_px": 640, "height_px": 480, "fps": 30.0}, "vehicle": "udpin:..."}
    {"type": "origin", "lat_deg": -31.98, "lon_deg": 115.8, "alt_amsl_m": 20.0,
     "source": "home"}                                  (or "first_position")
    {"type": "frame", "capture_unix_s": 1766318400.123456, "published_unix_s": 1766318400.1274,
     "frame": 12, "stamp_s": 0.4,
     "width_px": 640, "height_px": 480, "actors": [...]}   (sim/truth_io.py's frame format)
    {"type": "world", "stamp_s": 0.5, "vehicle_pos_ned_m": [n, e, d],
     "vehicle_vel_ned_m_s": [...], "vehicle_yaw_rad": 0.1, "gimbal_pitch_rad": -0.6,
     "actors": [{"id": 1, "kind": "walker", "is_subject": true, "centre_ned_m": [...],
                 "vel_ned_m_s": [...], "heading_rad": 0.5, "torso_ned_m": [...]}]}
    {"type": "setpoint", "stamp_s": 21.3, "msg_type": "POSITION_TARGET_GLOBAL_INT",
     "finite": true, "pos_ned_m": [n, e, d]}            (pos_ned_m null: no position part)

``stamp_s`` is world time: the vehicle's boot time minus that of its first sample
(NED metres about the origin, radians). Frames carry both their world time and their
capture time on the wall clock (Unix epoch, as the camera's ``X-Timestamp``), and when
the camera served them (rendered and encoded, handed to its viewers). World
truth is written at 10 Hz of world time; ``setpoint`` lines are the guided targets the
vehicle reported flying to, each new one once. The file is flushed at least every
second, so a killed world leaves a readable file (a cut last line is skipped).
"""

from __future__ import annotations

import json
import time
from collections.abc import Iterator
from pathlib import Path
from typing import IO, Any

import numpy as np

from chasecam.msgs.truth import ActorTruth, FrameTruth, SetpointReceived, WorldTruth
from chasecam.sim.truth_io import frame_from_dict, frame_to_dict

FORMAT = "chasecam-world-truth/1"
FLUSH_S = 0.5


def _vec(v: Any) -> list[float] | None:
    if v is None:
        return None
    return [round(float(x), 4) for x in v]


def world_to_dict(wt: WorldTruth) -> dict[str, Any]:
    """One world-truth sample as its JSON-ready dict."""
    return {
        "type": "world",
        "stamp_s": round(float(wt.stamp_s), 6),
        "vehicle_pos_ned_m": _vec(wt.vehicle_pos_ned_m),
        "vehicle_vel_ned_m_s": _vec(wt.vehicle_vel_ned_m_s),
        "vehicle_yaw_rad": round(float(wt.vehicle_yaw_rad), 6),
        "gimbal_pitch_rad": round(float(wt.gimbal_pitch_rad), 6),
        "actors": [
            {
                "id": int(a.actor_id),
                "kind": a.kind,
                "is_subject": bool(a.is_subject),
                "centre_ned_m": _vec(a.centre_ned_m),
                "vel_ned_m_s": _vec(a.vel_ned_m_s),
                "heading_rad": round(float(a.heading_rad), 6),
                "torso_ned_m": _vec(a.torso_ned_m),
            }
            for a in wt.actors
        ],
    }


def world_from_dict(d: dict[str, Any]) -> WorldTruth:
    """Parse a ``world`` line's dict."""
    actors = tuple(
        ActorTruth(
            int(a["id"]),
            str(a["kind"]),
            bool(a["is_subject"]),
            np.array(a["centre_ned_m"], float),
            np.array(a["vel_ned_m_s"], float),
            float(a["heading_rad"]),
            None if a.get("torso_ned_m") is None else np.array(a["torso_ned_m"], float),
        )
        for a in d["actors"]
    )
    return WorldTruth(
        float(d["stamp_s"]),
        np.array(d["vehicle_pos_ned_m"], float),
        np.array(d["vehicle_vel_ned_m_s"], float),
        float(d["vehicle_yaw_rad"]),
        float(d["gimbal_pitch_rad"]),
        actors,
    )


class WorldTruthWriter:
    """Appends truth lines to a file, flushing at least every :data:`FLUSH_S` s."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self._f: IO[str] = self.path.open("w", encoding="utf-8")
        self._flushed = time.monotonic()
        self.lines = 0

    def _write(self, d: dict[str, Any]) -> None:
        self._f.write(json.dumps(d, separators=(", ", ": ")) + "\n")
        self.lines += 1
        self.maybe_flush()

    def maybe_flush(self) -> None:
        """Flush if the last flush is :data:`FLUSH_S` old."""
        now = time.monotonic()
        if now - self._flushed >= FLUSH_S:
            self._f.flush()
            self._flushed = now

    def header(self, **fields: Any) -> None:
        """The first line: what produced the file."""
        self._write({"type": "header", "format": FORMAT, **fields})
        self._f.flush()

    def origin(self, lat_deg: float, lon_deg: float, alt_amsl_m: float, source: str) -> None:
        """Where the world's NED origin is."""
        self._write(
            {
                "type": "origin",
                "lat_deg": lat_deg,
                "lon_deg": lon_deg,
                "alt_amsl_m": alt_amsl_m,
                "source": source,
            }
        )

    def frame(
        self, ft: FrameTruth, capture_unix_s: float, published_unix_s: float | None = None
    ) -> None:
        """One rendered frame's truth, its capture time and when the camera served it
        (rendered and encoded: handed to the viewers), Unix epoch s."""
        rec: dict[str, object] = {"type": "frame", "capture_unix_s": round(capture_unix_s, 6)}
        if published_unix_s is not None:
            rec["published_unix_s"] = round(published_unix_s, 6)
        self._write({**rec, **frame_to_dict(ft)})

    def world(self, wt: WorldTruth) -> None:
        """One world-truth sample."""
        self._write(world_to_dict(wt))

    def setpoint(self, sp: SetpointReceived) -> None:
        """One guided target the vehicle reported."""
        self._write(
            {
                "type": "setpoint",
                "stamp_s": round(float(sp.stamp_s), 6),
                "msg_type": sp.msg_type,
                "finite": bool(sp.finite),
                "pos_ned_m": _vec(sp.pos_ned_m),
            }
        )

    def close(self) -> None:
        """Flush and close."""
        self._f.close()


Record = dict[str, Any] | FrameTruth | WorldTruth | SetpointReceived


def iter_world_truth(path: str | Path) -> Iterator[Record]:
    """Records of a truth file in order: header/origin dicts, FrameTruth, WorldTruth,
    SetpointReceived. ValueError naming the file and line for a bad line (a cut last
    line, as a killed world leaves, is skipped)."""
    p = Path(path)
    lines = p.read_text(encoding="utf-8").splitlines()
    for n, line in enumerate(lines, start=1):
        if not line.strip():
            continue
        try:
            d = json.loads(line)
        except json.JSONDecodeError as exc:
            if n == len(lines):
                return  # the writer was killed mid-line
            raise ValueError(f"{p}:{n}: not JSON: {exc}") from exc
        kind = d.get("type") if isinstance(d, dict) else None
        try:
            if kind == "frame":
                yield frame_from_dict(d, f"{p}:{n}")
            elif kind == "world":
                yield world_from_dict(d)
            elif kind == "setpoint":
                pos = d["pos_ned_m"]
                yield SetpointReceived(
                    float(d["stamp_s"]),
                    str(d["msg_type"]),
                    bool(d["finite"]),
                    None if pos is None else np.array(pos, float),
                )
            elif kind in ("header", "origin"):
                yield d
            else:
                raise ValueError(f"unknown type {kind!r}")
        except (KeyError, TypeError, ValueError) as exc:
            raise ValueError(f"{p}:{n}: malformed {kind} line: {exc}") from exc
