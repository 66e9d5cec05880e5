"""What the page shows, gathered from the bus (DESIGN §1: the page is a bus subscriber).

The subscribers run on the pipeline's thread and only keep references to the newest
(immutable) messages, append to short rings and copy nothing: the page's cost on the
pipeline is a few attribute stores a message. Everything else — JSON, JPEG, projections
for the map — happens on the server's thread, in :meth:`WebState.snapshot` and
:meth:`WebState.jpeg`.
"""

from __future__ import annotations

import json
import math
import threading
import time
from collections import deque
from typing import Any

import cv2

from chasecam.companion.operator import Operator
from chasecam.msgs import DetectionSet, Event, Frame, SupervisorState, TrackSet, VehicleState
from chasecam.msgs import topics as T
from chasecam.web.commands import COMMANDS, FLIGHT_COMMANDS

MODES = {
    0: "STABILIZE",
    1: "ACRO",
    2: "ALT_HOLD",
    3: "AUTO",
    4: "GUIDED",
    5: "LOITER",
    6: "RTL",
    7: "CIRCLE",
    9: "LAND",
    16: "POSHOLD",
    17: "BRAKE",
    21: "SMART_RTL",
    23: "FOLLOW",
}
PATH_STEP_S = 0.5
PATH_LEN = 600
TRAIL_LEN = 120
_ENGAGED = ("TAKEOFF", "ACQUIRE", "FOLLOW", "LOST", "NAV_HOLD", "CAMERA_LOST")


class WebState:
    """The newest of everything the page shows.

    Parameters
    ----------
    operator : Operator
        The pipeline's operator (its companion's bus, link, supervisor and config; its
        projected tracks).
    jpeg_quality : int
        JPEG quality of the video, 1–100.
    """

    def __init__(self, operator: Operator, jpeg_quality: int = 70) -> None:
        self.operator = operator
        comp = operator.companion
        self.companion = comp
        self.jpeg_quality = jpeg_quality
        self.frame: Frame | None = None
        self.vehicle: VehicleState | None = None
        self.supervisor: SupervisorState | None = None
        self.detections: DetectionSet | None = None
        self.tracks: TrackSet | None = None
        self.events: deque[Event] = deque(maxlen=12)
        self.statustexts: deque[Event] = deque(maxlen=6)
        self.path: deque[tuple[float, float]] = deque(maxlen=PATH_LEN)
        self.trail: deque[tuple[float, float]] = deque(maxlen=TRAIL_LEN)
        self._path_next_s = -math.inf
        self._trail_id = -1
        self._lock = threading.Lock()  # the rings, read by the server thread
        self._jpeg: tuple[int, bytes] | None = None
        self._jpeg_lock = threading.Lock()
        self.encoded = 0
        self._json: dict[str, tuple[float, str]] = {}
        bus = comp.bus
        bus.subscribe(T.FRAME, self._on_frame)
        bus.subscribe(T.VEHICLE_STATE, self._on_vehicle)
        bus.subscribe(T.SUPERVISOR, self._on_supervisor)
        bus.subscribe(T.DETECTIONS, self._on_detections)
        bus.subscribe(T.TRACKS, self._on_tracks)
        bus.subscribe(T.EVENT, self._on_event)

    # ------------------------------------------------------------ pipeline thread
    def _on_frame(self, f: Frame) -> None:
        self.frame = f

    def _on_vehicle(self, s: VehicleState) -> None:
        self.vehicle = s
        if s.stamp_s >= self._path_next_s:
            self._path_next_s = s.stamp_s + PATH_STEP_S
            with self._lock:
                self.path.append((float(s.pos_ned_m[0]), float(s.pos_ned_m[1])))

    def _on_supervisor(self, s: SupervisorState) -> None:
        self.supervisor = s

    def _on_detections(self, d: DetectionSet) -> None:
        self.detections = d

    def _on_tracks(self, ts: TrackSet) -> None:
        self.tracks = ts
        subj = ts.subject()
        if subj is not None and subj.status == "confirmed" and len(ts.tracks) < 64:
            p = (float(subj.state[0]), float(subj.state[1]))
            with self._lock:
                if subj.track_id != self._trail_id:  # a new subject: a new trail
                    self._trail_id = subj.track_id
                    self.trail.clear()
                if not self.trail or math.dist(self.trail[-1], p) > 0.3:
                    self.trail.append(p)

    def _on_event(self, e: Event) -> None:
        with self._lock:
            (self.statustexts if e.kind == "statustext" else self.events).append(e)

    # ------------------------------------------------------------ server thread
    def jpeg(self) -> tuple[int, bytes] | None:
        """The newest frame as JPEG, encoded once per frame whoever asks: (seq, bytes)."""
        f = self.frame
        if f is None:
            return None
        with self._jpeg_lock:
            if self._jpeg is not None and self._jpeg[0] == f.seq:
                return self._jpeg
            ok, buf = cv2.imencode(".jpg", f.image, [cv2.IMWRITE_JPEG_QUALITY, self.jpeg_quality])
            if not ok:
                return self._jpeg
            self._jpeg = (f.seq, buf.tobytes())
            self.encoded += 1
            return self._jpeg

    def controls(self) -> dict[str, dict[str, Any]]:
        """Each flight command: whether it can be used now, and why not."""
        comp = self.companion
        c = comp.config.consent
        sup = comp.supervisor
        v = sup.vehicle
        engaged = sup.state in _ENGAGED
        out: dict[str, dict[str, Any]] = {}
        mode_why = "" if c.mode_changes else "the deployment does not consent to mode changes"
        for name in FLIGHT_COMMANDS:
            why = ""
            if name == "engage":
                if engaged:
                    why = "already engaged"
                elif v is None:
                    why = "no vehicle telemetry"
                elif v.custom_mode != 4 and not (c.mode_changes or c.takeoff):
                    why = "switch to GUIDED on the transmitter (no consent to mode changes)"
            elif name == "stop":
                why = "" if engaged else "not engaged"
            else:
                why = mode_why or ("" if v is not None else "no vehicle telemetry")
            out[name] = {"enabled": not why, "why": why, "doc": COMMANDS[name][1]}
        return out

    def snapshot_json(self, role: str, max_age_s: float = 0.05) -> str:
        """:meth:`snapshot` as JSON, built at most every ``max_age_s`` per role (wall
        time): many viewers, or a flood, cost one build."""
        now = time.monotonic()
        hit = self._json.get(role)
        if hit is not None and now - hit[0] < max_age_s:
            return hit[1]
        text = json.dumps(self.snapshot(role), allow_nan=False)
        self._json[role] = (now, text)
        return text

    def snapshot(self, role: str) -> dict[str, Any]:
        """Everything the page shows, as JSON-ready data."""
        comp = self.companion
        op = self.operator
        link = comp.link
        now = comp.clock.now_s()
        v = self.vehicle
        sup = comp.supervisor
        cam = op.camera
        with self._lock:
            path = list(self.path)
            trail = list(self.trail)
            events = [_event(e) for e in self.events]
            texts = [_event(e) for e in self.statustexts]
        vehicle = None
        if v is not None:
            vel = v.vel_ned_m_s
            vehicle = {
                "mode": MODES.get(v.custom_mode, str(v.custom_mode)),
                "armed": v.armed,
                "landed": v.landed,
                "battery_pct": v.battery_remaining_pct,
                "gps_fix": v.gps_fix_type,
                "gps_sats": v.gps_satellites,
                "alt_m": round(-float(v.pos_ned_m[2]), 2),
                "ground_speed_m_s": round(math.hypot(vel[0], vel[1]), 2),
                "climb_m_s": round(-float(vel[2]), 2),
                "n_m": round(float(v.pos_ned_m[0]), 2),
                "e_m": round(float(v.pos_ned_m[1]), 2),
                "yaw_deg": round(math.degrees(v.yaw_rad), 1),
                "failsafe": v.system_status == 5,
                "age_s": round(now - v.stamp_s, 2),
            }
        hb = link.heartbeat_seen_s
        image: dict[str, Any] = {"w": cam.width_px, "h": cam.height_px}
        f = self.frame
        image["seq"] = f.seq if f is not None else -1
        d = self.detections
        image["detections"] = (
            [[round(float(x), 1) for x in det.box_xywh_px] for det in d.detections[:32]]
            if d is not None
            else []
        )
        image["tracks"] = [
            {
                "id": it.track_id,
                "u": round(float(it.uv_px[0]), 1),
                "v": round(float(it.uv_px[1]), 1),
                "cov": [round(float(x), 2) for x in it.cov_px2.ravel()[[0, 1, 3]]],
                "status": it.status,
                "subject": it.is_subject,
            }
            for it in op.image_tracks[:32]
        ]
        image["target"] = [round(cam.cx_px, 1), round(cam.cy_px, 1)]
        tracks = []
        ts = self.tracks
        for t in ts.tracks[:64] if ts is not None else ():
            P = t.cov
            tracks.append(
                {
                    "id": t.track_id,
                    "n": round(float(t.state[0]), 2),
                    "e": round(float(t.state[1]), 2),
                    "cov": [
                        round(float(P[0, 0]), 4),
                        round(float(P[0, 1]), 4),
                        round(float(P[1, 1]), 4),
                    ],
                    "vn": round(float(t.state[3]), 2),
                    "ve": round(float(t.state[4]), 2),
                    "status": t.status,
                    "subject": t.is_subject,
                }
            )
        env = comp.config.envelope
        return {
            "role": role,
            "t_s": round(now, 2),
            "vehicle": vehicle,
            "link": {
                "heartbeat_age_s": None if hb is None else round(now - hb, 2),
                "rtt_ms": None if link.link_rtt_s is None else round(link.link_rtt_s * 1e3, 1),
                "rx_bad": link.rx_bad,
            },
            "chasecam": {
                "state": sup.state,
                "reason": sup.reason,
                "subject_id": (
                    sup.subject.track_id
                    if sup.subject is not None and ts is not None and ts.subject() is not None
                    else None
                ),
                "learnt": op.learnt,
            },
            "image": image,
            "map": {
                "tracks": tracks,
                "path": path,
                "trail": trail,
                "fence_radius_m": env.fence_radius_m,
                "fence_margin_m": env.fence_margin_m,
            },
            "events": events,
            "statustexts": texts,
            "controls": self.controls() if role == "operator" else {},
        }


def _event(e: Event) -> list[Any]:
    return [round(e.stamp_s, 1), e.severity, e.kind, e.text[:160]]
