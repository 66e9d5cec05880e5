"""The per-frame ground-truth sidecar: one JSON line per rendered frame.

``chasecam render --out FILE.mp4`` always writes ``FILE.truth.jsonl`` beside the video;
detector evaluations read it back with :func:`read_truth`. The format is fixed (other
tools depend on it); each line is one frame::

    {"frame": 12, "stamp_s": 0.4, "width_px": 640, "height_px": 480,
     "actors": [{"id": 1, "kind": "walker", "is_subject": true,
                 "centre_px": [321.5, 240.2], "in_image": true,
                 "box_xywh_px": [300.0, 200.0, 40.0, 90.0], "visible_fraction": 0.93}]}

``frame`` is the frame sequence number (gaps mean dropped frames), ``stamp_s`` the exposure
time on the simulated clock, s. ``centre_px`` is the projection of the actor's true centre
in (distorted) image pixels, or ``null`` when the centre is behind the camera.
``box_xywh_px`` is the projected extent clipped to the image (zero size when outside it);
``visible_fraction`` the share of the actor's silhouette that is seen (0–1).
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterator
from pathlib import Path
from typing import IO, Any

import numpy as np

from chasecam.msgs.truth import FrameTruth, PixelTruth


def sidecar_path(video_path: str | Path) -> Path:
    """``FILE.mp4`` → ``FILE.truth.jsonl`` (the sidecar beside a rendered video)."""
    p = Path(video_path)
    return p.with_name(p.stem + ".truth.jsonl")


def frame_to_dict(ft: FrameTruth) -> dict[str, Any]:
    """One frame's truth as the JSON-ready dict of the sidecar format."""
    actors = []
    for a in ft.actors:
        c = a.centre_px
        centre = (
            [round(float(c[0]), 3), round(float(c[1]), 3)]
            if a.in_front and math.isfinite(float(c[0])) and math.isfinite(float(c[1]))
            else None
        )
        actors.append(
            {
                "id": int(a.actor_id),
                "kind": a.kind,
                "is_subject": bool(a.is_subject),
                "centre_px": centre,
                "in_image": bool(a.in_image),
                "box_xywh_px": [round(float(v), 3) for v in a.box_xywh_px],
                "visible_fraction": round(float(a.visible_fraction), 4),
            }
        )
    return {
        "frame": int(ft.frame_seq),
        "stamp_s": round(float(ft.stamp_s), 6),
        "width_px": int(ft.width_px),
        "height_px": int(ft.height_px),
        "actors": actors,
    }


def frame_from_dict(d: dict[str, Any], where: str = "truth") -> FrameTruth:
    """Parse one sidecar line's dict; ValueError naming the missing or bad key."""
    try:
        actors = []
        for a in d["actors"]:
            c = a["centre_px"]
            in_front = c is not None
            centre = np.array(c if in_front else [math.nan, math.nan], dtype=float)
            actors.append(
                PixelTruth(
                    int(a["id"]),
                    bool(a["is_subject"]),
                    centre,
                    in_front,
                    bool(a["in_image"]),
                    np.array(a["box_xywh_px"], float),
                    float(a["visible_fraction"]),
                    str(a["kind"]),
                )
            )
        return FrameTruth(
            float(d["stamp_s"]),
            int(d["frame"]),
            int(d["width_px"]),
            int(d["height_px"]),
            tuple(actors),
        )
    except KeyError as exc:
        raise ValueError(f"{where}: missing key {exc.args[0]!r}") from exc
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{where}: malformed frame truth: {exc}") from exc


class TruthWriter:
    """Writes frames to a ``.truth.jsonl`` file, one line each (use as a context manager)."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self._f: IO[str] = self.path.open("w", encoding="utf-8")

    def write(self, ft: FrameTruth) -> None:
        """Append one frame."""
        self._f.write(json.dumps(frame_to_dict(ft), separators=(", ", ": ")) + "\n")

    def close(self) -> None:
        """Flush and close the file."""
        self._f.close()

    def __enter__(self) -> TruthWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def iter_truth(path: str | Path) -> Iterator[FrameTruth]:
    """Frames of a ``.truth.jsonl`` file in order; ValueError naming the file and line."""
    p = Path(path)
    with p.open(encoding="utf-8") as f:
        for n, line in enumerate(f, start=1):
            if not line.strip():
                continue
            try:
                d = json.loads(line)
            except json.JSONDecodeError as exc:
                raise ValueError(f"{p}:{n}: not JSON: {exc}") from exc
            yield frame_from_dict(d, f"{p}:{n}")


def read_truth(path: str | Path) -> list[FrameTruth]:
    """All frames of a ``.truth.jsonl`` file."""
    return list(iter_truth(path))
