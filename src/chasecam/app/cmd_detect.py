"""``chasecam detect``: run one detector over any camera source, optionally score it.

Also the evaluation-video maker used by the perception tests and benchmark
(:func:`render_eval_video`): a closed-loop simulated chase written to a real MP4 with its
truth sidecar (see :mod:`chasecam.bench.detection` for the format). Until the simulator
has markers and trees of its own, it draws them into the rendered frames itself: an
ArUco marker on the front and back of each actor's shirt, and trees (trunk + canopy)
nearer to the camera than the subject. Trees farther than the subject are not drawn
(the renderer has already painted the actors); visible fractions account for the image
border, the trees and nearer actors' silhouettes (convex hulls).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import cv2
import numpy as np
from numpy.typing import NDArray

from chasecam.app.run_sim import ClosedLoop
from chasecam.app.scenario import Scenario, load_scenario
from chasecam.bench.detection import (
    DetectionScorer,
    TruthFileError,
    detection_record,
    read_truth,
    subject_of,
    truth_path_for,
    visible_fraction,
    write_truth,
)
from chasecam.bus import Bus
from chasecam.geometry import PinholeCamera, R_NC_from_gimbal
from chasecam.msgs import Frame
from chasecam.msgs import topics as T
from chasecam.msgs.truth import FrameTruth
from chasecam.perception.fiducial import marker_image
from chasecam.perception.grabber import CameraNode, Grabber
from chasecam.perception.registry import DETECTORS, make_detector, seed_detector
from chasecam.perception.sources import CameraError, open_source
from chasecam.schema import ConfigError
from chasecam.sim.config import ActorConfig
from chasecam.sim.lockstep import Simulation
from chasecam.sim.render import Renderer

MARKER_DICT = "4x4_50"
MARKER_SIZE_M = 0.36
SUBJECT_MARKER_ID = 7


def eval_scenario(name: str) -> Scenario:
    """The walk scenario or one of its variants: ``run``, ``crowd``, ``trees``, ``close``."""
    base = load_scenario("walk")
    subj = base.actors[0]
    if name == "walk":
        return base
    if name == "run":
        runner = replace(
            subj, speed_m_s=5.0, turn_max_deg=90.0, turn_interval_s=4.0, turn_rate_deg_s=120.0
        )
        return replace(
            base,
            name="run",
            actors=[runner],
            vehicle=replace(
                base.vehicle,
                params={**base.vehicle.params, "WPNAV_SPEED": 1000.0, "WPNAV_ACCEL": 400.0},
            ),
        )
    if name == "crowd":
        others = [
            ActorConfig(
                shirt=s,
                trousers=t,
                is_subject=False,
                start_n_m=n,
                start_e_m=e,
                heading_deg=h,
                speed_m_s=1.3,
            )
            for s, t, n, e, h in (
                ("red", "black", 12.0, 4.0, 40.0),
                ("red", "blue", 18.0, -4.0, 20.0),
                ("orange", "blue", 14.0, 6.0, 10.0),
                ("yellow", "black", 20.0, 3.0, 60.0),
                ("blue", "black", 11.0, -3.0, 30.0),
            )
        ]
        return replace(base, name="crowd", actors=[subj, *others])
    if name == "trees":
        return replace(base, name="trees")
    if name == "close":  # the walk; the video is taken through a 30° lens (zoom)
        return replace(base, name="close")
    raise ConfigError(
        f"unknown evaluation scenario {name!r}; known: walk, run, crowd, trees, close"
    )


@dataclass
class Trees:
    """Trees on a jittered grid: trunk base (n, e) m, canopy radius and height, m."""

    pos_ne_m: NDArray[np.float64]
    canopy_r_m: float = 1.8
    canopy_z_m: float = 4.0
    trunk_top_m: float = 2.8
    trunk_w_m: float = 0.35

    @classmethod
    def grid(
        cls, rng: np.random.Generator, spacing_m: float = 10.0, extent_m: float = 140.0
    ) -> Trees:
        """A grid of ``spacing_m`` with ±40 % jitter over ±``extent_m``."""
        g = np.arange(-extent_m, extent_m + 1e-9, spacing_m)
        nn, ee = np.meshgrid(g, g)
        pts = np.stack([nn.ravel(), ee.ravel()], 1)
        pts += rng.uniform(-0.4, 0.4, pts.shape) * spacing_m
        return cls(pts)


def _project(
    cam: PinholeCamera, R_CN: NDArray, t: NDArray, pts_ned: NDArray
) -> tuple[NDArray, NDArray]:
    pc = pts_ned @ R_CN.T + t
    px, front = cam.project(pc)
    return px, front & (pc[:, 2] > 0.3)


def _hull(cam: PinholeCamera, R_CN: NDArray, t: NDArray, actor: Any) -> NDArray | None:
    corners = np.concatenate([actor.corners_ned(p) for p in actor.parts])
    px, front = _project(cam, R_CN, t, corners)
    if not front.all():
        return None
    return cv2.convexHull(px.astype(np.float32)).reshape(-1, 2)


class Decorator:
    """Draws markers and trees into rendered frames and computes visible fractions."""

    def __init__(
        self,
        sim: Simulation,
        markers: bool,
        trees: Trees | None,
        camera: PinholeCamera | None = None,
    ) -> None:
        self.sim = sim
        self.camera = camera or sim.camera
        self.markers = markers
        self.trees = trees
        self._marker = marker_image(MARKER_DICT, SUBJECT_MARKER_ID, 96)
        self._others = {i: marker_image(MARKER_DICT, i, 96) for i in range(1, 7)}

    def apply(self, img: NDArray[np.uint8]) -> list[float]:
        """Decorate ``img`` in place; the visible fraction of every actor, in id order."""
        sim, cam = self.sim, self.camera
        s, g = sim.vehicle.body.state, sim.vehicle.gimbal
        R_CN = R_NC_from_gimbal(s.yaw_rad + g.yaw_rad, g.pitch_rad, g.roll_rad).T
        cam_pos = s.pos_ned_m
        t = -R_CN @ cam_pos
        H, W = img.shape[:2]
        actors = sim.world.actors
        dist = [float(np.linalg.norm(a.truth().centre_ned_m - cam_pos)) for a in actors]
        hulls = [_hull(cam, R_CN, t, a) for a in actors]
        occl = np.zeros((H, W), np.uint8)
        subj = next(i for i, a in enumerate(actors) if a.cfg.is_subject)
        if self.trees is not None:
            self._draw_trees(img, occl, cam, R_CN, t, cam_pos, dist[subj])
        fracs = []
        for i, hull in enumerate(hulls):
            if hull is None:
                fracs.append(0.0)
                continue
            area = float(cv2.contourArea(hull))
            if area < 1.0:
                fracs.append(0.0)
                continue
            m = np.zeros((H, W), np.uint8)
            cv2.fillConvexPoly(m, np.round(hull).astype(np.int32), 255)
            block = occl.copy()
            for j, other in enumerate(hulls):
                if j != i and other is not None and dist[j] < dist[i]:
                    cv2.fillConvexPoly(block, np.round(other).astype(np.int32), 255)
            seen = int(np.count_nonzero(m & ~block))
            free = seen / area
            fracs.append(float(min(1.0, free)))
            unblocked = int(np.count_nonzero(m & ~block)) >= 0.99 * np.count_nonzero(m)
            if self.markers and unblocked:
                self._draw_marker(img, actors[i], i == subj, cam, R_CN, t, cam_pos)
        return fracs

    def _draw_marker(
        self,
        img: NDArray,
        actor: Any,
        is_subject: bool,
        cam: PinholeCamera,
        R_CN: NDArray,
        t: NDArray,
        cam_pos: NDArray,
    ) -> None:
        h = actor.cfg.height_m
        zc = -0.655 * h
        half = MARKER_SIZE_M / 2 * (6 + 2) / 6  # black square plus a one-cell white border
        ch, sh = np.cos(actor.heading_rad), np.sin(actor.heading_rad)
        fwd, right = np.array([ch, sh, 0.0]), np.array([-sh, ch, 0.0])
        base = np.array([actor.pos_ne_m[0], actor.pos_ne_m[1], zc])
        mk = self._marker if is_subject else self._others[1 + actor.actor_id % 6]
        for normal in (fwd, -fwd):
            centre = base + normal * 0.151
            if normal @ (cam_pos - centre) <= 0:
                continue
            across = -right if normal @ fwd > 0 else right  # the viewer's right
            down = np.array([0.0, 0.0, 1.0])
            quad = np.array(
                [
                    centre - across * half - down * half,
                    centre + across * half - down * half,
                    centre + across * half + down * half,
                    centre - across * half + down * half,
                ]
            )
            px, front = _project(cam, R_CN, t, quad)
            if not front.all():
                continue
            S = mk.shape[0]
            src = np.array([[0, 0], [S, 0], [S, S], [0, S]], np.float32)
            Hm = cv2.getPerspectiveTransform(src, px.astype(np.float32))
            Hh, Ww = img.shape[:2]
            warped = cv2.warpPerspective(mk, Hm, (Ww, Hh), flags=cv2.INTER_AREA)
            mask = cv2.warpPerspective(np.full_like(mk, 255), Hm, (Ww, Hh))
            shade = 0.55 + 0.4 * max(
                0.0, float(normal @ (cam_pos - centre)) / float(np.linalg.norm(cam_pos - centre))
            )
            val = (warped.astype(np.float32) * shade).astype(np.uint8)
            sel = mask > 127
            img[sel] = val[sel][:, None]

    def _draw_trees(
        self,
        img: NDArray,
        occl: NDArray,
        cam: PinholeCamera,
        R_CN: NDArray,
        t: NDArray,
        cam_pos: NDArray,
        subj_dist_m: float,
    ) -> None:
        tr = self.trees
        assert tr is not None
        base = np.column_stack([tr.pos_ne_m, np.zeros(len(tr.pos_ne_m))])
        d = np.linalg.norm(base[:, :2] - cam_pos[:2], axis=1)
        near = np.flatnonzero(d < subj_dist_m)
        near = near[np.argsort(-d[near])]
        ang = np.linspace(0, 2 * np.pi, 16, endpoint=False)
        for k in near:
            b = base[k]
            trunk = np.array([b, b + [0, 0, -tr.trunk_top_m]])
            px, front = _project(cam, R_CN, t, trunk)
            if not front.all():
                continue
            f = cam.fx_px * tr.trunk_w_m / float(np.linalg.norm(b - cam_pos))
            quad = np.array(
                [px[0] - [f / 2, 0], px[0] + [f / 2, 0], px[1] + [f / 2, 0], px[1] - [f / 2, 0]]
            )
            poly = np.round(quad).astype(np.int32)
            cv2.fillConvexPoly(img, poly, (30, 55, 85))
            cv2.fillConvexPoly(occl, poly, 255)
            c = b + [0, 0, -tr.canopy_z_m]
            sph = np.stack([np.cos(ang), np.sin(ang), np.zeros_like(ang)], 1)
            pts = np.concatenate(
                [
                    c + tr.canopy_r_m * sph,
                    c + tr.canopy_r_m * sph[:, [0, 2, 1]],
                    c + tr.canopy_r_m * sph[:, [2, 0, 1]],
                ]
            )
            px, front = _project(cam, R_CN, t, pts)
            if not front.all():
                continue
            hull = np.round(cv2.convexHull(px.astype(np.float32))).astype(np.int32)
            cv2.fillConvexPoly(img, hull, (35, 95, 45))
            cv2.fillConvexPoly(occl, hull, 255)


def render_eval_video(
    scenario: Scenario,
    seed: int,
    out_mp4: str | Path,
    start_s: float,
    end_s: float,
    markers: bool = True,
    trees: bool = False,
    stride: int = 1,
    video_hfov_deg: float | None = None,
) -> Path:
    """Run a closed-loop chase and write frames from ``start_s`` to ``end_s`` to an MP4.

    The companion chases with its default colour detector; frames (decorated with markers
    and trees) are written with ``cv2.VideoWriter`` (mp4v) and the truth sidecar beside
    it. Returns the truth path. ``stride`` > 1 writes every stride-th frame only.
    ``video_hfov_deg`` films the video through a second, zoomed camera on the same gimbal
    (the companion still chases with the scenario's camera).
    """
    fracs: list[float] = []

    def decorate(frame: Frame) -> Frame:
        img = frame.image.copy()
        fracs[:] = deco.apply(img)
        return replace(frame, image=img)

    loop = ClosedLoop(scenario, seed, frame_filter=decorate)
    sim = loop.sim
    last: list[FrameTruth] = []
    loop.bus.subscribe(T.TRUTH_FRAME, last.append)
    tree_set = Trees.grid(np.random.default_rng(seed + 1000)) if trees else None
    deco = Decorator(sim, markers, tree_set)
    zoom = None
    if video_hfov_deg is not None:
        zcam = PinholeCamera.from_hfov(
            scenario.camera.width_px, scenario.camera.height_px, video_hfov_deg
        )
        zoom = (
            Renderer(zcam, np.random.default_rng(seed + 2000), scenario.camera.noise_sigma),
            Decorator(sim, markers, tree_set, zcam),
        )
    out = Path(out_mp4)
    cfg = scenario.camera
    writer = cv2.VideoWriter(
        str(out), cv2.VideoWriter.fourcc(*"mp4v"), cfg.fps / stride, (cfg.width_px, cfg.height_px)
    )
    if not writer.isOpened():
        raise ConfigError(f"cannot write video {out}: cv2.VideoWriter (mp4v) did not open")
    records: list[dict[str, Any]] = []
    n = 0
    while sim.t_s < end_s - 1e-9:
        frame = loop.step()
        if frame is None:
            continue
        ft, img, frame_fracs = last[-1], frame.image, list(fracs)
        n += 1
        if sim.t_s >= start_s and n % stride == 0:
            if zoom is not None:
                img, pix = _zoom_view(sim, zoom[0])
                frame_fracs = zoom[1].apply(img)
                ft = replace(ft, actors=pix)
            writer.write(img)
            records.append(_truth_record(len(records), ft, sim, frame_fracs))
    writer.release()
    tpath = truth_path_for(out)
    write_truth(tpath, records)
    return tpath


def _zoom_view(sim: Simulation, renderer: Renderer) -> tuple[NDArray[np.uint8], tuple]:
    s, g = sim.vehicle.body.state, sim.vehicle.gimbal
    R_NC = R_NC_from_gimbal(s.yaw_rad + g.yaw_rad, g.pitch_rad, g.roll_rad)
    return renderer.render(s.pos_ned_m, R_NC, sim.world.actors)


def _truth_record(k: int, ft: FrameTruth, sim: Simulation, fracs: list[float]) -> dict[str, Any]:
    actors = []
    for a, w, f in zip(ft.actors, sim.world.actors, fracs, strict=True):
        c = [round(float(v), 3) for v in a.centre_px] if a.in_front else None
        actors.append(
            {
                "id": a.actor_id,
                "kind": w.cfg.motion,
                "is_subject": a.is_subject,
                "centre_px": c,
                "in_image": a.in_image,
                "box_xywh_px": [round(float(v), 2) for v in a.box_xywh_px],
                "visible_fraction": round(f, 3),
            }
        )
    return {
        "frame": k,
        "stamp_s": round(ft.stamp_s, 4),
        "width_px": ft.width_px,
        "height_px": ft.height_px,
        "actors": actors,
    }


@dataclass
class DetectRun:
    """What one pass of a detector over a source produced."""

    frames: int
    dropped: int
    errors: list[CameraError]
    metrics: dict[str, Any] | None


def detect_source(
    uri: str,
    detector: str,
    truth: list[dict[str, Any]] | None = None,
    out_path: str | Path | None = None,
    box: list[float] | None = None,
    max_frames: int | None = None,
    min_visible: float = 0.8,
    log: Any = None,
    **detector_kw: Any,
) -> DetectRun:
    """Run ``detector`` over the camera ``uri`` through the grabber; score it if ``truth``.

    Camera trouble is reported (one error line through ``log``, one Event) and ends the
    run; a detector that needs the operator's box is seeded from ``box`` or, failing
    that, from the truth box of the first frame where the subject is ≥ 90 % visible.
    """
    source = open_source(uri)
    bus = Bus()
    node = CameraNode(bus, Grabber(source), clock=time.monotonic, log=log, reopen_s=0.0)
    scorer = DetectionScorer(detector, min_visible=min_visible)
    out = open(out_path, "w") if out_path else None  # noqa: SIM115 - closed below
    det = None
    seeded = False
    frames = 0
    node.start()
    try:
        while max_frames is None or frames < max_frames:
            frame = node.poll(timeout_s=1.0)
            if frame is None:
                if node.grabber.error is not None or node.grabber.finished():
                    node.poll()  # report the error, if any, once
                    break
                continue
            rec = truth[frames] if truth is not None and frames < len(truth) else None
            if det is None:
                H, W = frame.image.shape[:2]
                det = make_detector(detector, width_px=W, height_px=H, **detector_kw)
            if not seeded:
                b = box or _truth_box(rec)
                if b is not None:
                    seeded = seed_detector(det, frame.image, np.asarray(b, float))
            t0 = time.perf_counter()
            ds = det.detect(frame)
            ms = (time.perf_counter() - t0) * 1e3
            frames += 1
            if out is not None:
                out.write(json.dumps(detection_record(ds)) + "\n")
            if rec is not None:
                scorer.add(rec, ds, ms)
    finally:
        node.stop()
        if out is not None:
            out.close()
    metrics = scorer.metrics().as_dict() if truth is not None else None
    return DetectRun(frames, node.grabber.dropped, node.reported, metrics)


def run_detect(args: argparse.Namespace) -> int:
    """The ``chasecam detect`` command."""
    truth = None
    if args.truth:
        try:
            truth = read_truth(args.truth)
        except TruthFileError as exc:
            raise ConfigError(str(exc)) from exc
    if args.max_frames is not None and args.max_frames < 1:
        raise ConfigError(f"--max-frames must be at least 1, got {args.max_frames}")
    try:
        run = detect_source(
            args.camera,
            args.detector,
            truth,
            args.out,
            args.box,
            args.max_frames,
            args.min_visible,
            hfov_deg=args.hfov_deg,
            marker_ids=args.marker_id,
            marker_size_m=args.marker_size_m,
        )
    except CameraError as exc:
        raise ConfigError(str(exc)) from exc
    print(
        f"chasecam detect: {run.frames} frames from {args.camera!r} with {args.detector}, "
        f"{run.dropped} dropped",
        file=sys.stderr,
    )
    if run.metrics is not None:
        print(json.dumps(run.metrics, indent=2))
        if args.json:
            Path(args.json).write_text(json.dumps(run.metrics, indent=2) + "\n")
    return 1 if run.errors and run.frames == 0 else 0


def _truth_box(rec: dict[str, Any] | None) -> list[float] | None:
    """The operator's box simulated from truth: the subject's box once it is well visible."""
    if rec is None:
        return None
    s = subject_of(rec)
    if s is None or visible_fraction(s) < 0.9:
        return None
    return list(s["box_xywh_px"])


def _box(text: str) -> list[float]:
    try:
        v = [float(x) for x in text.split(",")]
    except ValueError:
        v = []
    if len(v) != 4 or v[2] <= 0 or v[3] <= 0:
        raise argparse.ArgumentTypeError(f"--box wants x,y,w,h in pixels, got {text!r}")
    return v


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``detect`` subcommand."""
    p = sub.add_parser(
        "detect",
        help="run a detector over a camera, video file or stream",
        description="Run one detector over any camera source and write its detections as "
        "JSONL. With --truth (a video's .truth.jsonl sidecar) print precision, recall and "
        "localisation error of the subject.",
    )
    p.add_argument(
        "--camera",
        required=True,
        metavar="URI",
        help="v4l2:/dev/video0, 0, clip.mp4, rtsp://host/stream, or 'gst:PIPELINE ! appsink'",
    )
    p.add_argument(
        "--detector",
        default="colour",
        choices=sorted(DETECTORS),
        help="detector to run (default: colour)",
    )
    p.add_argument("--truth", metavar="FILE", help="truth sidecar JSONL to score against")
    p.add_argument("--out", metavar="FILE", help="write detections as JSONL to FILE")
    p.add_argument("--json", metavar="FILE", help="also write the scores as JSON to FILE")
    p.add_argument(
        "--box",
        type=_box,
        metavar="X,Y,W,H",
        help="operator's box around the subject in the first frame (seeds "
        "features and trackers; default: from --truth)",
    )
    p.add_argument(
        "--hfov-deg",
        type=float,
        default=70.0,
        help="camera horizontal field of view for marker range (default: 70)",
    )
    p.add_argument(
        "--marker-size-m",
        type=float,
        default=MARKER_SIZE_M,
        help=f"marker side, m (default: {MARKER_SIZE_M})",
    )
    p.add_argument(
        "--marker-id",
        type=int,
        action="append",
        help=f"subject's marker id (repeatable; default: {SUBJECT_MARKER_ID})",
    )
    p.add_argument(
        "--min-visible",
        type=float,
        default=0.8,
        help="visible fraction from which the subject counts for recall",
    )
    p.add_argument("--max-frames", type=int, default=None, help="stop after this many frames")
    p.set_defaults(func=run_detect)
