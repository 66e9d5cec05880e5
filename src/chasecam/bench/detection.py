"""Scoring detections of the subject against a video's ground-truth sidecar.

Truth format (``clip.truth.jsonl`` beside ``clip.mp4``), one line per video frame, in
file order::

    {"frame": k, "stamp_s": t, "width_px": W, "height_px": H,
     "actors": [{"id": 1, "kind": "walker", "is_subject": true,
                 "centre_px": [u, v] or null, "in_image": true,
                 "box_xywh_px": [x, y, w, h], "visible_fraction": 0.93}, ...]}

The k-th frame read from the video is scored against the k-th line (frames are matched by
position in the file, so the numbering convention of ``frame`` does not matter).

Per frame, a detector's *claim* of the subject is its first detection (detectors list
their best candidate first). The claim is correct when its centre lies inside the
subject's true box (grown by ``box_margin_px``).

- precision = correct claims / claims
- recall = correct claims / frames where the subject is at least ``min_visible`` visible
  (``recall_visible``; also ``recall_any`` over frames where any of it is visible)
- localisation error = |claim centre − true centre_px| over correct claims (px)
- NEES = mean of eᵀ Σ⁻¹ e over correct claims (2 for an honest 2-D covariance)

Metrics come only from the truth file and the detections, never from the detector's own
opinion of itself.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterator
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from chasecam.msgs import Detection, DetectionSet


class TruthFileError(ValueError):
    """A truth sidecar is missing or malformed; the message names the file and line."""


def truth_path_for(video: str | Path) -> Path:
    """The sidecar path for ``video``: ``clip.mp4`` → ``clip.truth.jsonl``."""
    p = Path(video)
    return p.with_name(p.stem + ".truth.jsonl")


def read_truth(path: str | Path) -> list[dict[str, Any]]:
    """Read and check a truth sidecar.

    Raises
    ------
    TruthFileError
        If the file does not exist, a line is not JSON, or a required key is missing.
    """
    p = Path(path)
    if not p.is_file():
        raise TruthFileError(f"truth file {p} does not exist")
    out = []
    with p.open() as fh:
        for i, line in enumerate(fh, 1):
            if not line.strip():
                continue
            try:
                rec = json.loads(line)
            except json.JSONDecodeError as exc:
                raise TruthFileError(f"{p}:{i}: not JSON: {exc}") from exc
            for key in ("frame", "actors"):
                if key not in rec:
                    raise TruthFileError(f"{p}:{i}: missing key {key!r}")
            for a in rec["actors"]:
                for key in ("id", "is_subject", "in_image", "box_xywh_px"):
                    if key not in a:
                        raise TruthFileError(f"{p}:{i}: actor missing key {key!r}")
            out.append(rec)
    return out


def write_truth(path: str | Path, records: list[dict[str, Any]]) -> None:
    """Write truth records as JSONL (one per frame, in video order)."""
    with Path(path).open("w") as fh:
        for r in records:
            fh.write(json.dumps(r, separators=(",", ":")) + "\n")


def detection_record(ds: DetectionSet) -> dict[str, Any]:
    """A DetectionSet as a JSON-able dict (the ``chasecam detect --out`` line format)."""

    def one(d: Detection) -> dict[str, Any]:
        return {
            "centre_px": [round(float(v), 3) for v in d.centre_px],
            "cov_px2": [[round(float(v), 4) for v in row] for row in d.cov_px2],
            "box_xywh_px": [round(float(v), 2) for v in d.box_xywh_px],
            "score": round(float(d.score), 4),
            "detector": d.detector,
            "descriptor": [round(float(v), 4) for v in d.descriptor],
        }

    return {
        "frame": ds.frame_seq,
        "stamp_s": round(ds.stamp_s, 4),
        "detections": [one(d) for d in ds.detections],
    }


def subject_of(rec: dict[str, Any]) -> dict[str, Any] | None:
    """The subject's actor entry of a truth record, if any."""
    return next((a for a in rec["actors"] if a["is_subject"]), None)


def visible_fraction(actor: dict[str, Any]) -> float:
    """The actor's visible fraction (0 when not in the image; 1 if the file lacks it)."""
    box = actor["box_xywh_px"]
    if not actor["in_image"] and (box[2] <= 0 or box[3] <= 0):
        return 0.0
    v = actor.get("visible_fraction")
    return float(v) if v is not None else (1.0 if actor["in_image"] else 0.0)


@dataclass
class DetectionMetrics:
    """One detector's scores on one video (JSON names = attributes)."""

    detector: str
    frames: int = 0
    claims: int = 0
    correct: int = 0
    visible_frames: int = 0
    visible_correct: int = 0
    any_visible_frames: int = 0
    any_visible_correct: int = 0
    precision: float = math.nan
    recall_visible: float = math.nan
    recall_any: float = math.nan
    loc_err_median_px: float = math.nan
    loc_err_rms_px: float = math.nan
    nees: float = math.nan
    nees_median: float = math.nan
    ms_per_frame: float = math.nan

    def as_dict(self) -> dict[str, Any]:
        """Plain dict for JSON."""
        return asdict(self)


@dataclass
class DetectionScorer:
    """Accumulates per-frame scores of one detector against truth records.

    Parameters
    ----------
    detector : str
        Name for the report.
    min_visible : float
        Visible fraction from which the subject counts for ``recall_visible``.
    box_margin_px : float
        Slack around the true box for a correct claim, px.
    """

    detector: str
    min_visible: float = 0.8
    box_margin_px: float = 2.0
    _m: DetectionMetrics = field(init=False)
    _err: list[float] = field(init=False, default_factory=list)
    _nees: list[float] = field(init=False, default_factory=list)
    _ms: list[float] = field(init=False, default_factory=list)

    def __post_init__(self) -> None:
        self._m = DetectionMetrics(self.detector)

    def add(
        self, truth: dict[str, Any], dets: DetectionSet, cost_ms: float | None = None
    ) -> bool | None:
        """Score one frame; returns whether the claim was correct (None: no claim)."""
        m = self._m
        m.frames += 1
        if cost_ms is not None:
            self._ms.append(cost_ms)
        subj = subject_of(truth)
        vis = visible_fraction(subj) if subj is not None else 0.0
        if vis >= self.min_visible:
            m.visible_frames += 1
        if vis > 0:
            m.any_visible_frames += 1
        if not dets.detections:
            return None
        m.claims += 1
        claim = dets.detections[0]
        ok = False
        if subj is not None and vis > 0:
            x, y, w, h = subj["box_xywh_px"]
            u, v = claim.centre_px
            g = self.box_margin_px
            ok = bool(x - g <= u <= x + w + g and y - g <= v <= y + h + g)
        if not ok:
            return False
        m.correct += 1
        m.any_visible_correct += 1
        if vis >= self.min_visible:
            m.visible_correct += 1
        c = subj.get("centre_px") if subj else None
        if c is not None:
            e = claim.centre_px - np.asarray(c, float)
            self._err.append(float(np.hypot(*e)))
            try:
                self._nees.append(float(e @ np.linalg.solve(claim.cov_px2, e)))
            except np.linalg.LinAlgError:
                self._nees.append(math.inf)
        return True

    def metrics(self) -> DetectionMetrics:
        """The scores so far."""
        m = self._m

        def ratio(a: int, b: int) -> float:
            return round(a / b, 4) if b else math.nan

        m.precision = ratio(m.correct, m.claims)
        m.recall_visible = ratio(m.visible_correct, m.visible_frames)
        m.recall_any = ratio(m.any_visible_correct, m.any_visible_frames)
        if self._err:
            err = np.array(self._err)
            m.loc_err_median_px = round(float(np.median(err)), 3)
            m.loc_err_rms_px = round(float(np.sqrt(np.mean(err**2))), 3)
            m.nees = round(float(np.mean(self._nees)), 3)
            m.nees_median = round(float(np.median(self._nees)), 3)
        if self._ms:
            m.ms_per_frame = round(float(np.mean(self._ms)), 4)
        return m


def iter_jsonl(path: str | Path) -> Iterator[dict[str, Any]]:
    """Records of a JSONL file."""
    with Path(path).open() as fh:
        for line in fh:
            if line.strip():
                yield json.loads(line)
