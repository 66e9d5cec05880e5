"""The operator's commands, from the web page or a ground station, into the pipeline.

Commands arrive on other threads (the web server's, DESIGN §1: the page is just another
bus subscriber) and are carried out on the pipeline's own thread: :class:`CommandQueue`
is the only thing both sides touch; the pipeline loop calls :meth:`CommandQueue.drain`
once a pass (``LiveRunner.step``, the real-time simulator), which runs each command on
:class:`Operator` and hands its result back through a future.

Picking the subject on the video (:meth:`Operator.select_at`, :meth:`Operator.select_box`):
every live track is projected into the image of the last frame through the camera pose
at that frame (:func:`project_tracks`: mean and the 2×2 pixel covariance J Σ Jᵀ of its
position). A tap selects the track whose projection lies within its projected uncertainty
of the tap — d² = (p − t)ᵀ (Σ_px + σ_tap² I)⁻¹ (p − t) ≤ χ²₂(0.99), with σ_tap the tap's
own imprecision — the nearest in d² among several. A box selects the track projected
inside it (the nearest to its centre in d²); with none there, the appearance inside the
box is learnt: the learnt-colour detector and an OpenCV tracker are seeded from it
(:func:`chasecam.perception.registry.seed_detector`) and replace the detector, and the
first confirmed track that then appears inside the box becomes the subject.

The ``shot`` command changes the shot and the framing in flight (no consent needed: the
vantage moves to the new one without a jump, through the envelope; its values are
validated as a config file's). Flight commands go through the supervisor and the consent
keys (DESIGN §6): engage/stop
need no consent when the vehicle is already in GUIDED (stop only takes authority away);
hold (BRAKE), RTL and LAND need ``consent.mode_changes``; engaging from another mode needs
it too (or ``consent.takeoff``); arming and taking off need ``consent.takeoff``.
"""

from __future__ import annotations

import concurrent.futures
import math
import queue
from collections import deque
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from chasecam.companion.pipeline import Companion
from chasecam.geometry import PinholeCamera
from chasecam.geometry.rotations import R_NC_from_gimbal
from chasecam.link.camera_protocol import CameraStatus, send_follow_target
from chasecam.localisation.pose_buffer import CameraPose
from chasecam.msgs import CommandRequest, DetectionSet, Event, Frame, TrackSet
from chasecam.msgs import topics as T
from chasecam.perception.registry import make_detector, seed_detector
from chasecam.perception.registry import tracker as cv_tracker
from chasecam.perception.trackers import ReseededTracker
from chasecam.planning.shots import with_shot
from chasecam.schema import ConfigError

GUIDED, BRAKE, RTL, LAND = 4, 17, 6, 9
TAP_SIGMA_PX = 12.0  # a finger on a phone, in image pixels
PICK_D2 = 9.21  # χ²₂ at 0.99
LEARN_PICK_S = 5.0  # how long a learnt box waits for its track
MAX_QUEUE = 64
HISTORY_FRAMES = 45  # 1.5 s at 30 fps: the video the operator sees lags the pipeline


@dataclass(frozen=True)
class ImageTrack:
    """One track seen in the image: projected mean and covariance, px and px²."""

    track_id: int
    uv_px: NDArray[np.float64]
    cov_px2: NDArray[np.float64]
    status: str
    is_subject: bool


def project_tracks(camera: PinholeCamera, pose: CameraPose, tracks: TrackSet) -> list[ImageTrack]:
    """Every track in front of the camera projected into the image.

    ``uv_px`` is the projection of the track's position; ``cov_px2`` = J Σ_pos Jᵀ with J
    the pinhole Jacobian (distortion's own slope neglected) composed with R_CN.
    """
    if not tracks.tracks:
        return []
    R_NC = R_NC_from_gimbal(pose.yaw_rad, pose.pitch_rad, pose.roll_rad)
    P = np.array([t.pos_ned_m for t in tracks.tracks])
    pc = (P - pose.pos_ned_m) @ R_NC  # rows: R_CN (p − c)
    px, front = camera.project(pc)
    out = []
    for k, t in enumerate(tracks.tracks):
        if not front[k]:
            continue
        x, y, z = pc[k]
        J = (
            np.array(
                [
                    [camera.fx_px / z, 0.0, -camera.fx_px * x / (z * z)],
                    [0.0, camera.fy_px / z, -camera.fy_px * y / (z * z)],
                ]
            )
            @ R_NC.T
        )
        cov = J @ t.cov[:3, :3] @ J.T
        out.append(ImageTrack(t.track_id, px[k], 0.5 * (cov + cov.T), t.status, t.is_subject))
    return out


def _d2(it: ImageTrack, uv: NDArray[np.float64]) -> float:
    S = it.cov_px2 + TAP_SIGMA_PX**2 * np.eye(2)
    d = it.uv_px - uv
    return float(d @ np.linalg.solve(S, d))


@dataclass
class Pending:
    """One queued command and where its result goes."""

    name: str
    args: dict[str, Any]
    future: concurrent.futures.Future[dict[str, Any]] = field(
        default_factory=concurrent.futures.Future
    )


class CommandQueue:
    """Thread-safe hand-over of operator commands to the pipeline thread (bounded)."""

    def __init__(self, maxsize: int = MAX_QUEUE) -> None:
        self._q: queue.Queue[Pending] = queue.Queue(maxsize)

    def put(self, name: str, args: dict[str, Any]) -> concurrent.futures.Future[dict[str, Any]]:
        """Queue a command (any thread); raises queue.Full when the pipeline is behind."""
        p = Pending(name, dict(args))
        self._q.put_nowait(p)
        return p.future

    def drain(self, operator: Operator, limit: int = 8) -> int:
        """Run up to ``limit`` queued commands on ``operator`` (the pipeline thread)."""
        n = 0
        while n < limit:
            try:
                p = self._q.get_nowait()
            except queue.Empty:
                break
            n += 1
            try:
                res = operator.run(p.name, p.args)
            except Exception as exc:  # noqa: BLE001 - a bad command never stops the chase
                res = {"ok": False, "text": f"{p.name} failed: {exc}"}
            if not p.future.done():
                p.future.set_result(res)
        return n


class Operator:
    """Carries out the operator's commands on the companion (pipeline thread only).

    Parameters
    ----------
    companion : Companion
        The pipeline.
    camera : PinholeCamera
        The camera model (for projecting tracks).

    Attributes
    ----------
    frame : Frame or None
        The last camera frame (for learning an appearance from it).
    image_tracks : list of ImageTrack
        The last tracks projected into the last frame.
    tracking : tuple or None
        A ground station's camera-tracking request in progress: ("point" | "rectangle",
        normalised box (x0, y0, x1, y1)).
    """

    def __init__(self, companion: Companion, camera: PinholeCamera) -> None:
        self.companion = companion
        self.camera = camera
        self.frame: Frame | None = None
        self.detections: DetectionSet | None = None
        self.image_tracks: list[ImageTrack] = []
        # what the operator may have been looking at: the last second's projections
        self.history: deque[tuple[int, list[ImageTrack]]] = deque(maxlen=HISTORY_FRAMES)
        self.pose: CameraPose | None = None
        self.tracks: TrackSet | None = None
        self.tracking: tuple[str, tuple[float, float, float, float]] | None = None
        self._learn: tuple[float, NDArray[np.float64]] | None = None  # (until_s, box)
        self.learnt = False
        self.follow_target_period_s = 0.0  # FOLLOW_TARGET out (0: off)
        self._follow_next_s = 0.0
        bus = companion.bus
        bus.subscribe(T.FRAME, self._on_frame)
        bus.subscribe(T.DETECTIONS, self._on_detections)
        bus.subscribe(T.TRACKS, self._on_tracks)

    # ---------------------------------------------------------------- inputs
    def _on_frame(self, f: Frame) -> None:
        self.frame = f

    def _on_detections(self, d: DetectionSet) -> None:
        self.detections = d

    def _on_tracks(self, ts: TrackSet) -> None:
        self.tracks = ts
        pose = self.companion.poses.at(ts.stamp_s)
        self.pose = pose
        self.image_tracks = [] if pose is None else project_tracks(self.camera, pose, ts)
        if self.frame is not None:
            self.history.append((self.frame.seq, self.image_tracks))
        self._follow_target(ts)
        if self._learn is not None:
            until, box = self._learn
            if ts.stamp_s > until:
                self._learn = None
                self._say("no track appeared in the learnt box; subject unchanged", "warning")
                return
            conf = [it for it in self.image_tracks if it.status == "confirmed"]
            inside = [it for it in conf if _inside(it.uv_px, box)]
            if inside:
                centre = box[:2] + box[2:] / 2
                best = min(inside, key=lambda it: _d2(it, centre))
                self._learn = None
                self.companion.select_subject(track_id=best.track_id)

    def _follow_target(self, ts: TrackSet) -> None:
        link = self.companion.link
        subj = ts.subject()
        if not self.follow_target_period_s or subj is None or link.home is None:
            return
        if subj.status != "confirmed" or ts.stamp_s < self._follow_next_s:
            return
        self._follow_next_s = ts.stamp_s + self.follow_target_period_s
        send_follow_target(
            link.mav, ts.stamp_s, link.home, subj.pos_ned_m, subj.vel_ned_m_s, subj.cov[:3, :3]
        )

    # ---------------------------------------------------------------- ground station
    def attach_camera(self, stream_uri: str, status_hz: float = 5.0) -> None:
        """Answer ground stations as a MAVLink camera (link.camera_protocol)."""
        link = self.companion.link
        link.enable_camera(
            width_px=self.camera.width_px,
            height_px=self.camera.height_px,
            hfov_deg=self._hfov_deg(),
            stream_uri=stream_uri,
            on_command=self._gcs_command,
            status=self.camera_status,
            home=lambda: link.home,
            status_hz=status_hz,
        )

    def _gcs_command(self, name: str, args: dict[str, float]) -> tuple[bool, str]:
        res = self.run(name, args)
        return bool(res["ok"]), str(res["text"])

    def subject_box_px(self) -> NDArray[np.float64] | None:
        """The subject's box in the last frame (its detection's, else ±2σ), px."""
        it = next((t for t in self.image_tracks if t.is_subject), None)
        if it is None:
            return None
        if self.detections is not None:
            best, best_d2 = None, PICK_D2
            for d in self.detections.detections:
                d2 = _d2(it, d.centre_px)
                if d2 <= best_d2:
                    best, best_d2 = d.box_xywh_px, d2
            if best is not None:
                return np.asarray(best, float)
        s = 2.0 * np.sqrt(np.maximum(np.diag(it.cov_px2), 25.0))
        return np.array([it.uv_px[0] - s[0], it.uv_px[1] - s[1], 2 * s[0], 2 * s[1]])

    def camera_status(self) -> CameraStatus:
        """The subject for the ground station's tracking status messages."""
        if self.tracking is None:
            return CameraStatus("")
        mode = self.tracking[0]
        subj = self.tracks.subject() if self.tracks is not None else None
        box = self.subject_box_px()
        norm = None
        if box is not None:
            W, H = self.camera.width_px, self.camera.height_px
            x, y, w, h = box
            norm = (x / W, y / H, (x + w) / W, (y + h) / H)
        if subj is None:
            return CameraStatus(mode, norm)
        return CameraStatus(
            mode,
            norm,
            subj.pos_ned_m.copy(),
            subj.cov[:3, :3].copy(),
            subj.vel_ned_m_s.copy(),
            subj.cov[3:, 3:].copy(),
            None if self.pose is None else self.pose.pos_ned_m.copy(),
        )

    # ---------------------------------------------------------------- commands
    def run(self, name: str, args: dict[str, Any]) -> dict[str, Any]:
        """Carry out one validated command; returns {"ok": bool, "text": str, ...}."""
        fn = getattr(self, f"cmd_{name}", None)
        if fn is None:
            return {"ok": False, "text": f"unknown command {name!r}"}
        return fn(**args)  # type: ignore[no-any-return]

    def cmd_select(self, u: float, v: float, seq: float = -1) -> dict[str, Any]:
        """Tap at pixel (u, v) of frame ``seq`` (the one the operator saw; −1 the last)."""
        return self.select_at(u, v, int(seq))

    def cmd_select_box(
        self, x: float, y: float, w: float, h: float, seq: float = -1
    ) -> dict[str, Any]:
        """Box (left, top, width, height) in pixels of frame ``seq`` (−1: the last)."""
        return self.select_box(np.array([x, y, w, h], float), int(seq))

    def seen(self, seq: int = -1) -> list[ImageTrack]:
        """The tracks as projected into frame ``seq`` (the last one if unknown or −1);
        only tracks still alive."""
        alive = {it.track_id for it in self.image_tracks}
        if self.tracks is not None:
            alive = {t.track_id for t in self.tracks.tracks}
        for s, its in reversed(self.history):
            if s == seq:
                return [it for it in its if it.track_id in alive]
        return self.image_tracks

    def select_at(self, u: float, v: float, seq: int = -1) -> dict[str, Any]:
        """Select the track whose projection is within its uncertainty of the tap."""
        uv = np.array([u, v], float)
        cand = [(it, _d2(it, uv)) for it in self.seen(seq) if it.status != "tentative"]
        near = [(it, d2) for it, d2 in cand if d2 <= PICK_D2]
        if not near:
            text = f"no track within its uncertainty of ({u:.0f}, {v:.0f})"
            if cand:
                it = min(cand, key=lambda c: c[1])[0]
                px = float(np.hypot(*(it.uv_px - uv)))
                text += f"; the nearest, track {it.track_id}, is {px:.0f} px away"
            return self._refuse(text)
        cand = near
        best = min(cand, key=lambda c: c[1])[0]
        return self._choose(best.track_id, "tap")

    def select_box(self, box: NDArray[np.float64], seq: int = -1) -> dict[str, Any]:
        """Select the track inside the box, else learn the appearance inside it."""
        centre = box[:2] + box[2:] / 2
        inside = [
            it for it in self.seen(seq) if it.status != "tentative" and _inside(it.uv_px, box)
        ]
        if inside:
            best = min(inside, key=lambda it: _d2(it, centre))
            return self._choose(best.track_id, "box")
        return self.learn(box)

    def learn(self, box: NDArray[np.float64]) -> dict[str, Any]:
        """Learn the appearance inside ``box`` of the last frame (colour + OpenCV tracker)."""
        f = self.frame
        if f is None:
            return self._refuse("no camera frame yet")
        H, W = f.image.shape[:2]
        x, y, w, h = (float(b) for b in box)
        if w < 4 or h < 4 or x < 0 or y < 0 or x + w > W or y + h > H:
            return self._refuse("the box must be at least 4 px and inside the image")
        colour = make_detector("colour-learnt", width_px=W, height_px=H, hfov_deg=self._hfov_deg())
        det = ReseededTracker(cv_tracker("kcf", True), colour, reseed_every=15)
        if not seed_detector(det, f.image, box):
            return self._refuse("nothing to learn in that box (too uniform or too small)")
        self.companion.detector = det
        self.learnt = True
        self._learn = (f.stamp_s + LEARN_PICK_S, np.asarray(box, float))
        self._say("appearance learnt from the operator's box; waiting for its track", "info")
        return {
            "ok": True,
            "text": f"no track in the box at ({x:.0f}, {y:.0f}) {w:.0f}×{h:.0f} px: appearance "
            "learnt, the next track there is the subject",
        }

    def _hfov_deg(self) -> float:
        return math.degrees(2.0 * math.atan(self.camera.width_px / (2.0 * self.camera.fx_px)))

    def _choose(self, track_id: int, how: str) -> dict[str, Any]:
        chosen = self.companion.select_subject(track_id=track_id)
        if chosen is None:
            return {"ok": False, "text": f"track {track_id} is gone"}
        return {"ok": True, "text": f"subject is track {chosen} ({how})", "track_id": chosen}

    def cmd_stop_tracking(self) -> dict[str, Any]:
        """A ground station's STOP_TRACKING: forget its request (the chase goes on)."""
        self.tracking = None
        return {"ok": True, "text": "camera tracking stopped"}

    def cmd_track_rectangle(self, x0: float, y0: float, x1: float, y1: float) -> dict[str, Any]:
        """MAV_CMD_CAMERA_TRACK_RECTANGLE: normalised corners (0..1)."""
        W, H = self.camera.width_px, self.camera.height_px
        box = np.array([x0 * W, y0 * H, (x1 - x0) * W, (y1 - y0) * H])
        res = self.select_box(box, -1)
        if res["ok"]:
            self.tracking = ("rectangle", (x0, y0, x1, y1))
        return res

    def cmd_track_point(self, x: float, y: float, radius: float) -> dict[str, Any]:
        """MAV_CMD_CAMERA_TRACK_POINT: normalised point and radius (0..1)."""
        W, H = self.camera.width_px, self.camera.height_px
        res = self.select_at(x * W, y * H)
        if res["ok"]:
            self.tracking = ("point", (x, y, x, y))
        return res

    # flight
    def cmd_engage(self) -> dict[str, Any]:
        """Engage the chase: at once if in GUIDED, else ask for GUIDED (with consent)."""
        comp, sup = self.companion, self.companion.supervisor
        now = comp.clock.now_s()
        out, why = sup.operator_engage(now)
        if not why:
            comp.publish(out)
            return {"ok": True, "text": "engaged"}
        c = comp.config.consent
        if why == "the vehicle is not in GUIDED" and (c.mode_changes or c.takeoff):
            sup.operator_mode = None
            return self._request("set_mode", GUIDED, "asked for GUIDED: engages once there")
        if why == "the vehicle is not in GUIDED":
            why += " (switch to GUIDED yourself: consent.mode_changes is off)"
        return self._refuse(f"cannot engage: {why}")

    def cmd_stop(self) -> dict[str, Any]:
        """Stop the chase: hold where the vehicle is and stop commanding."""
        comp = self.companion
        out = comp.supervisor.operator_stop(comp.clock.now_s())
        if not out:
            return self._refuse("not engaged")
        comp.publish(out)
        return {"ok": True, "text": "stopped: the vehicle holds where it is"}

    def cmd_shot(self, **changes: Any) -> dict[str, Any]:
        """Change the shot in flight (no consent needed: the vantage moves there within
        ``shot_change_speed_m_s``, through the envelope): ``shot`` (cone, behind, ahead,
        side, orbit, offset, look) and its parameters, e.g. ``{"shot": "orbit",
        "orbit_rate_deg_s": 12, "orbit_direction": "ccw"}``; see planning/shots.py."""
        sup = self.companion.supervisor
        try:
            chase = with_shot(sup.chase, changes)
        except ConfigError as exc:
            return self._refuse(f"shot refused: {exc}")
        sup.set_chase(chase)
        said = ", ".join(f"{k} {v}" for k, v in changes.items() if k != "shot")
        text = f"shot: {chase.shot}" + (f" ({said})" if said else "")
        self._say(f"operator: {text}", "info")
        return {"ok": True, "text": text}

    def cmd_hold(self) -> dict[str, Any]:
        """Hold: BRAKE mode (the vehicle stops and stays; no sticks needed)."""
        return self._mode(BRAKE, "hold (BRAKE)")

    def cmd_rtl(self) -> dict[str, Any]:
        """Return to launch."""
        return self._mode(RTL, "RTL")

    def cmd_land(self) -> dict[str, Any]:
        """Land where it is."""
        return self._mode(LAND, "LAND")

    def _mode(self, mode: int, name: str) -> dict[str, Any]:
        if not self.companion.config.consent.mode_changes:
            return self._refuse(f"{name} is not allowed: consent.mode_changes is off")
        self.companion.supervisor.operator_mode = (mode, name)
        return self._request("set_mode", mode, f"asked for {name}")

    def _request(self, kind: str, value: float, text: str) -> dict[str, Any]:
        comp = self.companion
        comp.bus.publish(T.COMMAND_REQUEST, CommandRequest(comp.clock.now_s(), kind, float(value)))
        self._say(f"operator: {text}", "info")
        return {"ok": True, "text": text}

    def _refuse(self, text: str) -> dict[str, Any]:
        self._say(f"operator: {text}", "warning")
        return {"ok": False, "text": text}

    def _say(self, text: str, severity: str) -> None:
        comp = self.companion
        comp.bus.publish(T.EVENT, Event(comp.clock.now_s(), "operator", text, severity))


def _inside(uv: NDArray[np.float64], box: NDArray[np.float64]) -> bool:
    x, y, w, h = box
    return bool(x <= uv[0] <= x + w and y <= uv[1] <= y + h)
