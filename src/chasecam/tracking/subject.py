"""Which track is the subject: the operator's choice, a first automatic choice, and
re-identification after an occlusion.

- The operator picks by track id, or by a pixel of the video: the track whose last
  detection's box holds the pixel (the smallest such box), else the one whose box
  centre is nearest, within ``PICK_RADIUS_PX``.
- Without a choice (``auto_subject``), the oldest confirmed track becomes the subject.
- The subject's **template**: its appearance (:mod:`chasecam.tracking.appearance`)
  learnt when it is chosen (the operator, or the automatic choice), then updated
  (running mean, ``appearance_rate``) only while its identity is certain: the subject's
  track was updated this step and no other track (confirmed or tentative) lies within
  the ``reid_gate_prob`` χ²₃ region of it (nobody it could have been confused with). The
  tracker's association scores the subject's track by the template, not by its running
  mean (which a look-alike passing close may have pulled).
- While the subject's track coasts (hidden behind a tree, missed by the detector), it
  survives ``subject_max_coast_s``. A track born after the subject was last seen that is
  confirmed, lies inside the ``reid_gate_prob`` χ²₃ region of the subject's predicted
  position *and* inside that of its velocity (prediction uncertainty + the new track's:
  a rider who was doing 10 m/s is not the one now coming the other way) and looks like
  the template (appearance distance ≤ ``reid_appearance_gate``, tighter than the
  association's gate: taking a look-alike's new track for the subject is the silent
  wrong chase) is the subject again: its estimate is fused
  into the subject's track by covariance intersection and it disappears, so the subject
  keeps its id. Among several candidates the smallest sum of the two Mahalanobis
  distances and the appearance cost wins.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from chasecam.tracking.appearance import blend, distance_matrix
from chasecam.tracking.config import TrackerConfig
from chasecam.tracking.fuse import ci_fuse_consider
from chasecam.uncertainty.distance import chi2_quantile

if TYPE_CHECKING:
    from chasecam.tracking.tracker import MultiTargetTracker

PICK_RADIUS_PX = 40.0


class SubjectKeeper:
    """Holds the subject's track id and keeps it across occlusions."""

    def __init__(self, cfg: TrackerConfig) -> None:
        self.cfg = cfg
        self.subject_id: int | None = None
        self.chosen_by = ""
        self.reid_d2 = float(chi2_quantile(cfg.reid_gate_prob, 3))
        self.template: np.ndarray | None = None  # (D,) the subject's appearance, or None

    def _learn(self, trk: MultiTargetTracker, row: int) -> None:
        """A new subject: its template is its track's appearance now."""
        a = trk.tracks.app[row]
        self.template = a.copy() if np.isfinite(a[0]) else None

    def association_rows(self, trk: MultiTargetTracker) -> np.ndarray:
        """The tracks' appearance rows for association: the subject's row is its template."""
        T = trk.tracks
        if self.template is None or self.subject_id is None or len(self.template) != T.app_dim:
            return T.app
        rows = np.flatnonzero(T.ids == self.subject_id)
        if not len(rows):
            return T.app
        app = T.app.copy()
        app[rows[0]] = self.template
        return app

    def _keep_template(self, trk: MultiTargetTracker, s: int) -> None:
        """Update the template from the subject's row ``s`` if its identity is certain."""
        T = trk.tracks
        a = T.app[s]
        if not np.isfinite(a[0]):
            return
        if self.template is None or len(self.template) != len(a):
            self.template = a.copy()
            return
        others = np.flatnonzero(np.arange(len(T)) != s)  # tentative ones too: someone is there
        if len(others):
            diff = T.x[others, :3] - T.x[s, :3]
            S = T.P[others, :3, :3] + T.P[s, :3, :3]
            d2 = np.einsum("ci,ci->c", diff, np.linalg.solve(S, diff[..., None])[..., 0])
            if (d2 <= self.reid_d2).any():
                return  # someone it could be confused with is close: learn nothing now
        self.template = blend(self.template[None], a[None], self.cfg.appearance_rate)[0]

    def select(
        self, trk: MultiTargetTracker, track_id: int | None, pixel_xy: tuple[float, float] | None
    ) -> tuple[int | None, str]:
        """Operator's choice; returns (id or None, what happened)."""
        T = trk.tracks
        if track_id is not None:
            if track_id in set(T.ids.tolist()):
                self.subject_id, self.chosen_by = int(track_id), "operator"
                self._learn(trk, int(np.flatnonzero(T.ids == track_id)[0]))
                return self.subject_id, f"subject is track {track_id}"
            live = ", ".join(str(i) for i in T.ids.tolist()) or "none"
            return None, f"no live track {track_id} (live tracks: {live}); subject unchanged"
        if pixel_xy is None:
            return None, "give a track id or a pixel"
        u, v = float(pixel_xy[0]), float(pixel_xy[1])
        rows = np.flatnonzero(T.updated & np.all(np.isfinite(T.det_box_px), axis=1))
        if not len(rows):
            return None, "no track was detected in the last frame; subject unchanged"
        b = T.det_box_px[rows]
        inside = (
            (b[:, 0] <= u) & (u <= b[:, 0] + b[:, 2]) & (b[:, 1] <= v) & (v <= b[:, 1] + b[:, 3])
        )
        if inside.any():
            cand = np.flatnonzero(inside)
            pick = rows[cand[np.argmin(b[cand, 2] * b[cand, 3])]]
        else:
            dist = np.hypot(b[:, 0] + b[:, 2] / 2 - u, b[:, 1] + b[:, 3] / 2 - v)
            if dist.min() > PICK_RADIUS_PX:
                return None, (
                    f"no track within {PICK_RADIUS_PX:.0f} px of ({u:.0f}, {v:.0f}); "
                    "subject unchanged"
                )
            pick = rows[int(np.argmin(dist))]
        self.subject_id, self.chosen_by = int(T.ids[pick]), "operator"
        self._learn(trk, int(pick))
        return self.subject_id, f"subject is track {self.subject_id} (picked at pixel)"

    def update(self, trk: MultiTargetTracker) -> int:
        """After a step: re-identify or choose the subject; returns re-identifications (0/1)."""
        T = trk.tracks
        if len(T) == 1 and self.subject_id is not None and T.ids[0] == self.subject_id:
            return 0  # the subject is the only track: nobody to re-identify it with
        rows = np.flatnonzero(T.ids == self.subject_id) if self.subject_id is not None else []
        if self.subject_id is not None and not len(rows):
            self.subject_id, self.chosen_by, self.template = None, "", None
        if self.subject_id is None:
            if self.cfg.auto_subject and T.confirmed.any():
                conf = np.flatnonzero(T.confirmed)
                row = int(conf[np.argmin(T.ids[conf])])
                self.subject_id = int(T.ids[row])
                self.chosen_by = "auto"
                self._learn(trk, row)
            return 0
        s = int(rows[0])
        if T.updated[s]:
            self._keep_template(trk, s)
            return 0
        cand = np.flatnonzero(T.confirmed & T.updated & (T.born_s > T.last_update_s[s]))
        if not len(cand):
            return 0
        d2 = _mahalanobis(T.x[cand, :3] - T.x[s, :3], T.P[cand, :3, :3] + T.P[s, :3, :3])
        # and how fast it goes: the velocity block, gated on its own (χ²₃ too)
        d2v = _mahalanobis(T.x[cand, 3:6] - T.x[s, 3:6], T.P[cand, 3:6, 3:6] + T.P[s, 3:6, 3:6])
        ref = T.app[s] if self.template is None else self.template
        h2 = distance_matrix(ref[None], T.app[cand])[0] if len(ref) == T.app_dim else 0 * d2
        ok = (d2 <= self.reid_d2) & (d2v <= self.reid_d2) & (h2 <= self.cfg.reid_appearance_gate)
        if not ok.any():
            return 0
        score = d2 + d2v + self.cfg.appearance_weight * h2
        j = int(cand[np.flatnonzero(ok)[np.argmin(score[ok])]])
        T.x[s], T.P[s], T.C[s] = ci_fuse_consider(T.x[s], T.P[s], T.C[s], T.x[j], T.P[j], T.C[j])
        for name in ("hist", "steps", "confirmed", "updated", "last_update_s", "app", "det_box_px"):
            getattr(T, name)[s] = getattr(T, name)[j]
        keep = np.ones(len(T), dtype=bool)
        keep[j] = False
        T.keep(keep)
        return 1


def _mahalanobis(diff: np.ndarray, S: np.ndarray) -> np.ndarray:
    """δᵀ S⁻¹ δ for each row: diff (C, k), S (C, k, k)."""
    return np.einsum("ci,ci->c", diff, np.linalg.solve(S, diff[..., None])[..., 0])
