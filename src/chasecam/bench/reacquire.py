"""Re-acquisition of the subject after occlusions, against simulator truth.

An **occlusion** is a stretch of steps in which the subject's true visible fraction
(the share of its silhouette inside the image and not hidden by a tree or a nearer
actor, :class:`chasecam.msgs.truth.PixelTruth`) is below ``vis_threshold``, lasting at
least ``min_len_s``; visible gaps shorter than ``merge_gap_s`` do not end it (a canopy's
edge flickering). It counts only if, in the visible stretch before it, the track flagged
as the subject was matched to the subject (within ``max_dist_m`` horizontally): that
track's id is the identity to keep. It is **re-acquired** if within ``within_s`` of the
subject becoming visible again, a step has the *same* id flagged as the subject, updated
by an observation that step, and matched to the subject. Occlusions that the run ends
during, or less than ``within_s`` after, are censored (not counted).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .mot import Hypotheses
from .recorder import RecordedStep


@dataclass
class Occlusion:
    """One occlusion of the subject: when, how long, and the outcome."""

    start_s: float
    end_s: float
    id_before: int
    reacquired: bool
    delay_s: float  # from visible again to re-acquired (nan: not re-acquired)
    id_after: int | None  # the flagged subject id at the first matched step after


@dataclass
class ReacquireResult:
    """All counted occlusions of a run and the censored/untracked ones."""

    occlusions: list[Occlusion] = field(default_factory=list)
    censored: int = 0
    untracked_before: int = 0

    @property
    def n(self) -> int:
        """Counted occlusions."""
        return len(self.occlusions)

    @property
    def reacquired(self) -> int:
        """Occlusions after which the subject came back with the same id."""
        return sum(o.reacquired for o in self.occlusions)


def _subject_tracked(s: RecordedStep, h: Hypotheses, max_d2: float) -> tuple[bool, bool]:
    """(flagged subject track matched to the subject, and updated this step)."""
    if h.subject_id is None:
        return False, False
    k = np.flatnonzero(s.truth_ids == s.subject_id)
    j = np.flatnonzero(h.ids == h.subject_id)
    if not len(k) or not len(j):
        return False, False
    d = s.truth_pos_m[k[0], :2] - h.state[j[0], :2]
    ok = bool(d @ d <= max_d2)
    upd = True if h.updated is None else bool(h.updated[j[0]])
    return ok, ok and upd


def reacquisitions(
    steps: list[RecordedStep],
    hyps: list[Hypotheses],
    vis_threshold: float = 0.3,
    min_len_s: float = 0.3,
    merge_gap_s: float = 0.2,
    within_s: float = 2.0,
    max_dist_m: float = 2.0,
    start_s: float = 0.0,
) -> ReacquireResult:
    """Find the subject's occlusions in a run and whether each ended with the same id."""
    if len(steps) != len(hyps):
        raise ValueError(f"{len(steps)} recorded steps but {len(hyps)} hypothesis sets")
    t = np.array([s.stamp_s for s in steps])
    vis = np.zeros(len(steps))
    for i, s in enumerate(steps):
        k = np.flatnonzero(s.truth_ids == s.subject_id)
        vis[i] = s.visible_fraction()[k[0]] if len(k) else 0.0
    hidden = vis < vis_threshold
    # runs of hidden steps, with short visible gaps merged: [(first, last)] step indices
    runs: list[list[int]] = []
    for i in np.flatnonzero(hidden):
        if runs and t[i] - t[runs[-1][1]] <= merge_gap_s + 1e-9:
            runs[-1][1] = int(i)
        else:
            runs.append([int(i), int(i)])
    max_d2 = max_dist_m**2
    res = ReacquireResult()
    prev_end = -1
    for a, b in runs:
        if t[a] < start_s or t[b] - t[a] < min_len_s - 1e-9:
            prev_end = b
            continue
        id_before = None
        for i in range(a - 1, prev_end, -1):  # the visible stretch before
            if _subject_tracked(steps[i], hyps[i], max_d2)[0]:
                id_before = hyps[i].subject_id
                break
        prev_end = b
        if b + 1 >= len(steps) or t[-1] < t[b + 1] + within_s:
            res.censored += 1
            continue
        if id_before is None:
            res.untracked_before += 1
            continue
        back = t[b + 1]
        got, delay, id_after = False, float("nan"), None
        for i in range(b + 1, len(steps)):
            if t[i] > back + within_s + 1e-9:
                break
            matched, updated = _subject_tracked(steps[i], hyps[i], max_d2)
            if matched and id_after is None:
                id_after = hyps[i].subject_id
            if updated and hyps[i].subject_id == id_before:
                got, delay = True, float(t[i] - back)
                break
        res.occlusions.append(
            Occlusion(float(t[a]), float(back), int(id_before), got, delay, id_after)
        )
    return res
