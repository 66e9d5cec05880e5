"""Losses of the subject from the frame, and the time until it is framed again.

A frame **frames** the subject when its true centre projects inside the image and at
least ``VISIBLE_MIN`` of its silhouette is seen (not cut by the image edge, not hidden by
a tree or a nearer actor: :class:`chasecam.msgs.truth.PixelTruth`). A **loss** is a
stretch of frames that do not, lasting at least ``MIN_LOSS_S``; it ends at the first
frame of a framed stretch lasting at least ``MIN_BACK_S`` (a glimpse between two canopies
does not end it), or at the last frames of the run. A loss still going when the run ends
is *unrecovered*: its time is counted up to the run's end (a lower bound).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

VISIBLE_MIN = 0.3  # share of the silhouette seen (bench/reacquire.py's vis_threshold)
MIN_LOSS_S = 0.3  # s; shorter unframed flickers are not losses
MIN_BACK_S = 0.3  # s; a framed stretch must last this long to end a loss


@dataclass(frozen=True)
class Loss:
    """One loss: from ``start_s`` to ``end_s`` (the run's end when not recovered)."""

    start_s: float
    end_s: float
    recovered: bool

    @property
    def duration_s(self) -> float:
        """Time from losing the subject to framing it again (s)."""
        return self.end_s - self.start_s


def find_losses(
    t_s: ArrayLike,
    framed: ArrayLike,
    end_s: float | None = None,
    min_loss_s: float = MIN_LOSS_S,
    min_back_s: float = MIN_BACK_S,
) -> list[Loss]:
    """The losses in a sequence of frames.

    Parameters
    ----------
    t_s : (N,) array
        Frame times (s), increasing.
    framed : (N,) bool array
        Whether each frame frames the subject.
    end_s : float, optional
        The run's end (s); default the last frame's time.
    """
    t = np.asarray(t_s, dtype=float)
    f = np.asarray(framed, dtype=bool)
    if t.shape != f.shape or t.ndim != 1:
        raise ValueError(f"t_s {t.shape} and framed {f.shape} must be equal 1-D shapes")
    if not len(t):
        return []
    end = float(t[-1]) if end_s is None else float(end_s)
    # runs of equal values: [start index, stop index)
    edges = np.flatnonzero(np.diff(f.astype(np.int8))) + 1
    starts = np.concatenate([[0], edges])
    stops = np.concatenate([edges, [len(f)]])
    out: list[Loss] = []
    lost_at: float | None = None
    for a, b in zip(starts, stops, strict=True):
        t0 = float(t[a])
        t1 = float(t[b]) if b < len(t) else end  # the next run's first frame
        if not f[a]:
            if lost_at is None:
                lost_at = t0
            continue
        if lost_at is None:
            continue
        if t1 - t0 >= min_back_s - 1e-9 or b == len(f):
            if t0 - lost_at >= min_loss_s - 1e-9:
                out.append(Loss(lost_at, t0, True))
            lost_at = None
    if lost_at is not None and end - lost_at >= min_loss_s - 1e-9:
        out.append(Loss(lost_at, end, False))
    return out


def time_to_reacquire_s(losses: list[Loss]) -> float:
    """The longest time from losing the subject to framing it again (s); NaN without
    losses (the worst, as ``time_to_correct_s`` is for identity)."""
    if not losses:
        return math.nan
    return max(x.duration_s for x in losses)
