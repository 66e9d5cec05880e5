"""Identity metrics: is the track being chased the true subject, by the truth's identity.

Every track gets an identity from the simulator's truth: the actor whose pixels its
detections were. In each frame, a track updated by a detection carries that detection's
box (:attr:`chasecam.msgs.Track.box_xywh_px`); the box is given to the actor of the
frame's truth (:class:`chasecam.msgs.truth.FrameTruth`) that holds the largest share of
it, weighted by the share of the actor that is seen (``visible_fraction``: a nearer actor
hides a farther one), if that share is at least ``MIN_SHARE`` (the detection lies on the
actor); else the detection was of no actor (clutter, identity −1). A track takes the
identity of its latest box; a coasting track (no box this frame) keeps its last identity,
and a track that never had a box (born of a beacon fix) has none. No world distance is
used: a common-mode error (the vehicle's position, the camera's attitude) that moves
every estimate together cannot make a wrong track look right.

Scored frames are the frames after the warm-up in which the true subject exists (the
scorer's); in each, the chased track is the TrackSet's ``is_subject`` track:

- ``wrong_subject_pct``: share of scored frames in which there is a chased track and its
  identity is not the true subject (another actor, clutter, or none known);
- ``no_subject_pct``: share of scored frames with no chased track (nothing chosen yet,
  the subject lost, or the group of an ambiguous choice framed instead); the rest,
  100 − wrong − none, is the share chased right;
- ``time_to_correct_s``: for each switch onto a wrong identity (a scored frame chasing a
  wrong identity with no frame chasing the subject since the last such; frames chasing
  nothing in between do not end the episode), the time until the chased track is the subject
  again (to the end of the run if it never is); the worst of them, NaN if no switch;
- ``subject_id_switches``: the number of those switches onto a wrong identity, plus one
  if the subject was never chased in any scored frame (a subject never tracked is a
  failure, not zero switches);
- ``time_to_find_s``: from the first fix the subject's phone sent
  (:class:`chasecam.msgs.truth.BeaconSent`), or from the run's start when it has no
  phone, to the first frame (warm-up included) in which the chased track is the subject;
  to the last frame if it never is.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from chasecam.msgs import TrackSet
from chasecam.msgs.truth import BeaconSent, FrameTruth

MIN_SHARE = 0.5  # share of a detection's box inside the actor's box for it to be the actor's
CLUTTER = -1


def box_identity(box_xywh_px: np.ndarray, ft: FrameTruth) -> int:
    """The actor id whose pixels the detection box ``box_xywh_px`` holds, or ``CLUTTER``."""
    x, y, w, h = (float(v) for v in box_xywh_px)
    area = w * h
    if not area > 0.0:
        return CLUTTER
    best, best_score = CLUTTER, 0.0
    for a in ft.actors:
        ax, ay, aw, ah = (float(v) for v in a.box_xywh_px)
        if aw <= 0.0 or ah <= 0.0 or a.visible_fraction <= 0.0:
            continue
        iw = min(x + w, ax + aw) - max(x, ax)
        ih = min(y + h, ay + ah) - max(y, ay)
        if iw <= 0.0 or ih <= 0.0:
            continue
        share = iw * ih / area
        score = share * a.visible_fraction
        if share >= MIN_SHARE and score > best_score:
            best, best_score = a.actor_id, score
    return best


@dataclass(frozen=True)
class IdentityResult:
    """The identity metrics of a run (see the module docstring)."""

    wrong_subject_pct: float
    no_subject_pct: float
    time_to_correct_s: float
    subject_id_switches: int
    time_to_find_s: float = math.nan


class IdentityScorer:
    """Accumulates the identity metrics: feed it every FrameTruth, then that frame's
    TrackSet (the order in which the lockstep run publishes them)."""

    def __init__(self, warmup_s: float) -> None:
        self.warmup_s = warmup_s
        self.identity: dict[int, int] = {}  # track id → actor id (or CLUTTER)
        self._ft: FrameTruth | None = None
        self.scored = 0
        self.wrong = 0
        self.none = 0
        self.right = 0
        self.switches = 0
        self.correct_times: list[float] = []
        self._wrong_since: float | None = None  # start of the current wrong chase
        self._was_wrong = False
        self.last_s = 0.0
        self.first_fix_s: float | None = None  # the phone's first fix, if it has one
        self.found_s: float | None = None  # the first frame chasing the subject
        self.end_s = 0.0  # the last judged frame

    def on_beacon_sent(self, sent: BeaconSent) -> None:
        """The subject's phone sent a fix (the first starts the time to find)."""
        if self.first_fix_s is None:
            self.first_fix_s = sent.stamp_s

    def on_frame(self, ft: FrameTruth) -> None:
        """The truth of the frame whose TrackSet comes next."""
        self._ft = ft

    def on_tracks(self, ts: TrackSet) -> None:
        """One frame's tracks: learn identities from their boxes, score the chase."""
        ft = self._ft
        if ft is None or abs(ft.stamp_s - ts.stamp_s) > 1e-6:
            return  # tracks of no rendered frame (nothing to judge them by)
        self._ft = None
        for t in ts.tracks:
            if t.box_xywh_px is not None:
                self.identity[t.track_id] = box_identity(t.box_xywh_px, ft)
        subj = next((a for a in ft.actors if a.is_subject), None)
        if subj is None:
            return
        self.end_s = ft.stamp_s
        if self.found_s is None:
            chased0 = ts.subject()
            if chased0 is not None and self.identity.get(chased0.track_id) == subj.actor_id:
                self.found_s = ft.stamp_s
        if ft.stamp_s < self.warmup_s:
            return
        self.scored += 1
        self.last_s = ft.stamp_s
        chased = ts.subject()
        if chased is None:
            self.none += 1  # a wrong chase interrupted by none is still one episode
            return
        if self.identity.get(chased.track_id) == subj.actor_id:
            self.right += 1
            if self._wrong_since is not None:
                self.correct_times.append(ft.stamp_s - self._wrong_since)
                self._wrong_since = None
            self._was_wrong = False
            return
        self.wrong += 1
        if not self._was_wrong:
            self.switches += 1
            if self._wrong_since is None:
                self._wrong_since = ft.stamp_s
        self._was_wrong = True

    def result(self) -> IdentityResult:
        """The metrics so far (an uncorrected wrong chase counts until the last frame)."""
        n = self.scored
        times = list(self.correct_times)
        if self._wrong_since is not None:
            times.append(self.last_s - self._wrong_since)
        return IdentityResult(
            wrong_subject_pct=100.0 * self.wrong / n if n else math.nan,
            no_subject_pct=100.0 * self.none / n if n else math.nan,
            time_to_correct_s=max(times) if times else math.nan,
            subject_id_switches=self.switches + (1 if self.right == 0 else 0),
            time_to_find_s=self._time_to_find_s(),
        )

    def _time_to_find_s(self) -> float:
        start = 0.0 if self.first_fix_s is None else self.first_fix_s
        end = self.end_s if self.found_s is None else self.found_s
        return max(0.0, end - start)
