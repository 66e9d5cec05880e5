"""``chasecam render``: write what the drone's camera sees in a scenario to a video.

The drone is flown by the real closed loop (the simulated vehicle and world stepped in
lockstep with the companion pipeline, as ``chasecam sim`` does); every rendered frame goes
to ``FILE.mp4`` (with truth boxes drawn if ``--truth``) and its ground truth to the sidecar
``FILE.truth.jsonl`` (format: :mod:`chasecam.sim.truth_io`). With ``--out FILE.png`` one
still frame (at ``--still`` seconds) is written instead, with its one-line sidecar.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys
from collections.abc import Iterator
from pathlib import Path

import cv2
import numpy as np

from chasecam.app.run_sim import ClosedLoop
from chasecam.app.scenario import Scenario
from chasecam.msgs import Frame
from chasecam.msgs import topics as T
from chasecam.msgs.truth import FrameTruth
from chasecam.schema import ConfigError
from chasecam.sim.lockstep import Simulation

SUBJECT_BGR = (0, 255, 0)
OTHER_BGR = (0, 220, 255)


def draw_truth(img: np.ndarray, ft: FrameTruth) -> np.ndarray:
    """A copy of ``img`` with each visible actor's truth box, centre and label drawn."""
    out = img.copy()
    for a in ft.actors:
        if a.box_xywh_px[2] <= 0 or a.visible_fraction <= 0:
            continue
        x, y, w, h = (float(v) for v in a.box_xywh_px)
        col = SUBJECT_BGR if a.is_subject else OTHER_BGR
        cv2.rectangle(out, (int(x), int(y)), (int(math.ceil(x + w)), int(math.ceil(y + h))), col, 1)
        if a.in_image:
            cv2.drawMarker(
                out,
                (int(round(a.centre_px[0])), int(round(a.centre_px[1]))),
                col,
                cv2.MARKER_CROSS,
                8,
                1,
            )
        cv2.putText(
            out,
            f"{a.actor_id} {a.kind} {a.visible_fraction:.2f}",
            (int(x), max(10, int(y) - 3)),
            cv2.FONT_HERSHEY_PLAIN,
            0.8,
            col,
            1,
        )
    return out


def closed_loop(
    scenario: Scenario, seed: int, duration_s: float
) -> tuple[Simulation, Iterator[tuple[Frame, FrameTruth]]]:
    """The simulation, and an iterator over its rendered frames and their truth.

    The drone is flown by the companion pipeline in lockstep, exactly as ``chasecam sim``
    runs it (each physics step: world and vehicle, vehicle bytes to the companion, a due
    frame through the pipeline, the companion's periodic tasks, its bytes back).
    """
    loop = ClosedLoop(scenario, seed)
    last: list[FrameTruth] = []
    loop.bus.subscribe(T.TRUTH_FRAME, last.append)

    def frames() -> Iterator[tuple[Frame, FrameTruth]]:
        while loop.sim.t_s < duration_s - 1e-9:
            frame = loop.step()
            loop.bus.raise_errors()
            if frame is not None:
                yield frame, last.pop()

    return loop.sim, frames()


def _cmd_render(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from chasecam.app.scenario import load_scenario
    from chasecam.sim.truth_io import TruthWriter, sidecar_path

    scenario = load_scenario(args.scenario)
    if args.sdd_dir:
        if not Path(args.sdd_dir).is_dir():
            raise ConfigError(f"--sdd-dir {args.sdd_dir}: no such folder")
        sdd = dataclasses.replace(scenario.world.sdd, data_dir=args.sdd_dir)
        scenario = dataclasses.replace(scenario, world=dataclasses.replace(scenario.world, sdd=sdd))
    seed = scenario.seed if args.seed is None else args.seed
    duration = scenario.duration_s if args.duration is None else args.duration
    if not (math.isfinite(duration) and duration > 0):
        raise ConfigError(f"--duration must be a positive number of seconds, got {duration}")
    out = Path(args.out)
    still = out.suffix.lower() == ".png"
    if out.suffix.lower() not in (".mp4", ".avi", ".png"):
        raise ConfigError(f"--out {out}: give a .mp4 (or .avi) video or a .png still")
    if not out.parent.exists():
        raise ConfigError(f"--out {out}: folder {out.parent} does not exist")
    still_s = duration / 2 if args.still is None else args.still
    if still:
        duration = min(duration, still_s + 1.0)

    sim, loop = closed_loop(scenario, seed, duration)
    cam = sim.camera
    writer = None
    if not still:
        fourcc = cv2.VideoWriter_fourcc(*("mp4v" if out.suffix.lower() == ".mp4" else "MJPG"))
        writer = cv2.VideoWriter(
            str(out), fourcc, scenario.camera.fps, (cam.width_px, cam.height_px)
        )
        if not writer.isOpened():
            raise ConfigError(f"--out {out}: OpenCV cannot write this video format here")
    truth = TruthWriter(sidecar_path(out))
    frames = 0
    bar = tqdm(
        total=round(duration),
        unit="sim s",
        disable=args.quiet,
        file=sys.stderr,
        desc=f"render {scenario.name}",
    )
    shown = 0
    try:
        for frame, ft in loop:
            img = draw_truth(frame.image, ft) if args.truth else frame.image
            if still:
                if frame.stamp_s >= still_s:
                    cv2.imwrite(str(out), img)
                    truth.write(ft)
                    frames = 1
                    break
            else:
                assert writer is not None
                writer.write(img)
                truth.write(ft)
                frames += 1
            if int(sim.t_s) > shown:
                bar.update(int(sim.t_s) - shown)
                shown = int(sim.t_s)
    finally:
        bar.close()
        truth.close()
        if writer is not None:
            writer.release()
    if not args.quiet:
        what = "still" if still else f"{frames} frames ({sim.frames_dropped} dropped)"
        print(f"wrote {out}: {what}; truth in {sidecar_path(out)}")
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``render`` subcommand."""
    p = subparsers.add_parser(
        "render",
        help="write the simulated camera's view of a scenario to a video",
        description="Fly a scenario with the real closed loop and write what the drone's "
        "camera sees to FILE.mp4 (or one still to FILE.png), with the per-frame ground truth "
        "in FILE.truth.jsonl beside it.",
    )
    p.add_argument(
        "--scenario",
        default="walk",
        help="scenario name (see 'chasecam scenarios') or YAML path (default: walk)",
    )
    p.add_argument(
        "--out", required=True, metavar="FILE", help="output video (.mp4, .avi) or still (.png)"
    )
    p.add_argument(
        "--truth",
        action="store_true",
        help="draw the truth boxes, centres and visible fractions on the frames",
    )
    p.add_argument("--seed", type=int, default=None, help="random seed (default: scenario's)")
    p.add_argument(
        "--duration",
        type=float,
        default=None,
        metavar="SECONDS",
        help="simulated seconds to render (default: the scenario's duration_s)",
    )
    p.add_argument(
        "--still",
        type=float,
        default=None,
        metavar="SECONDS",
        help="with a .png output: the time of the still (default: mid-scenario)",
    )
    p.add_argument(
        "--sdd-dir",
        default=None,
        metavar="DIR",
        help="Stanford Drone Dataset folder for the sdd-* scenarios (default: the "
        "scenario's world.sdd.data_dir, else ../shared/data/sdd beside the repo)",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar or summary")
    p.set_defaults(func=_cmd_render)
