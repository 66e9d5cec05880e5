"""Which track is the subject: the operator's choice, a first automatic choice, and
re-identification after an occlusion.

- The operator picks by track id, or by a pixel of the video: the track whose last
  detection's box holds the pixel (the smallest such box), else the one whose box
  centre is nearest, within ``PICK_RADIUS_PX``.
- Without a choice (``auto_subject``), the oldest confirmed track becomes the subject.
- While the subject's track coasts (hidden behind a tree, missed by the detector), it
  survives ``subject_max_coast_s``. A track born after the subject was last seen that is
  confirmed, lies inside the ``reid_gate_prob`` χ²₃ region of the subject's predicted
  position (prediction uncertainty + the new track's) and looks the same (appearance
  H² ≤ gate) is the subject again: its estimate is fused into the subject's track by
  covariance intersection and it disappears, so the subject keeps its id. Among several
  candidates the smallest Mahalanobis distance plus appearance cost wins.

The hooks for other deciders of identity (the phone's witness, a policy):

- :meth:`SubjectKeeper.candidates` lists the live confirmed tracks (ids, oldest first)
  that could be the subject;
- :meth:`SubjectKeeper.switch_to` makes a live track the subject, recording who chose
  (``chosen_by``: "operator", "phone", "policy:centre", ...) and why (``reason``, one
  line fit for a STATUSTEXT); it returns False and changes nothing if the track is not
  live. Every change of subject (by any route) is queued in ``announcements`` as
  (time s, track id or None, chosen_by, reason) for the companion to say out loud;
  :meth:`SubjectKeeper.take_announcements` drains the queue.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from chasecam.tracking.appearance import hellinger_sq_matrix
from chasecam.tracking.config import TrackerConfig
from chasecam.tracking.fuse import ci_fuse_consider
from chasecam.uncertainty.distance import chi2_quantile

if TYPE_CHECKING:
    from chasecam.tracking.tracker import MultiTargetTracker

PICK_RADIUS_PX = 40.0


class SubjectKeeper:
    """Holds the subject's track id and keeps it across occlusions."""

    def __init__(self, cfg: TrackerConfig, tracker: MultiTargetTracker | None = None) -> None:
        self.cfg = cfg
        self.trk = tracker  # the tracker whose table holds the tracks (set by the tracker)
        self.subject_id: int | None = None
        self.chosen_by = ""
        self.reason = ""
        self.announcements: list[tuple[float, int | None, str, str]] = []
        self.reid_d2 = float(chi2_quantile(cfg.reid_gate_prob, 3))

    # ------------------------------------------------------------ hooks for deciders
    def _table(self, trk: MultiTargetTracker | None) -> MultiTargetTracker:
        t = trk if trk is not None else self.trk
        if t is None:
            raise RuntimeError("SubjectKeeper has no tracker: pass one")
        return t

    def candidates(self, trk: MultiTargetTracker | None = None) -> list[int]:
        """Live confirmed tracks that could be the subject: ids, oldest first."""
        T = self._table(trk).tracks
        return sorted(int(i) for i in T.ids[T.confirmed])

    def _set(self, track_id: int | None, chosen_by: str, reason: str) -> None:
        changed = track_id != self.subject_id or chosen_by != self.chosen_by
        self.subject_id = track_id
        self.chosen_by = chosen_by if track_id is not None else ""
        self.reason = reason if track_id is not None else ""
        if changed:
            t = self.trk.t_s if self.trk is not None and self.trk.t_s is not None else 0.0
            self.announcements.append((float(t), track_id, chosen_by, reason))

    def switch_to(
        self,
        track_id: int,
        chosen_by: str,
        reason: str,
        trk: MultiTargetTracker | None = None,
    ) -> bool:
        """Make live track ``track_id`` the subject; ``chosen_by`` and ``reason`` are kept
        (``self.chosen_by``, ``self.reason``) and announced. False (nothing changes) if no
        live track has that id."""
        T = self._table(trk).tracks
        if int(track_id) not in set(T.ids.tolist()):
            return False
        self._set(int(track_id), chosen_by, reason)
        return True

    def take_announcements(self) -> list[tuple[float, int | None, str, str]]:
        """The queued changes of subject, oldest first; the queue is emptied."""
        out, self.announcements = self.announcements, []
        return out

    def select(
        self, trk: MultiTargetTracker, track_id: int | None, pixel_xy: tuple[float, float] | None
    ) -> tuple[int | None, str]:
        """Operator's choice; returns (id or None, what happened)."""
        T = trk.tracks
        if track_id is not None:
            if self.switch_to(int(track_id), "operator", f"track {track_id} chosen by id", trk):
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
        self._set(int(T.ids[pick]), "operator", "tapped by the operator")
        return self.subject_id, f"subject is track {self.subject_id} (picked at pixel)"

    def update(self, trk: MultiTargetTracker) -> int:
        """After a step: re-identify or choose the subject; returns re-identifications (0/1)."""
        T = trk.tracks
        if len(T) == 1 and self.subject_id is not None and T.ids[0] == self.subject_id:
            return 0  # the subject is the only track: nobody to re-identify it with
        rows = np.flatnonzero(T.ids == self.subject_id) if self.subject_id is not None else []
        if self.subject_id is not None and not len(rows):
            self._set(None, "", f"track {self.subject_id} lost")
        if self.subject_id is None:
            if self.cfg.auto_subject and T.confirmed.any():
                conf = np.flatnonzero(T.confirmed)
                self._set(int(T.ids[conf[np.argmin(T.ids[conf])]]), "auto", "oldest track")
            return 0
        s = int(rows[0])
        if T.updated[s]:
            return 0
        cand = np.flatnonzero(T.confirmed & T.updated & (T.born_s > T.last_update_s[s]))
        if not len(cand):
            return 0
        diff = T.x[cand, :3] - T.x[s, :3]
        S = T.P[cand, :3, :3] + T.P[s, :3, :3]
        d2 = np.einsum("ci,ci->c", diff, np.linalg.solve(S, diff[..., None])[..., 0])
        h2 = hellinger_sq_matrix(T.app[[s]], T.app[cand])[0]
        ok = (d2 <= self.reid_d2) & (h2 <= self.cfg.appearance_gate)
        if not ok.any():
            return 0
        score = d2 + self.cfg.appearance_weight * h2
        j = int(cand[np.flatnonzero(ok)[np.argmin(score[ok])]])
        T.x[s], T.P[s], T.C[s] = ci_fuse_consider(T.x[s], T.P[s], T.C[s], T.x[j], T.P[j], T.C[j])
        for name in ("hist", "steps", "confirmed", "updated", "last_update_s", "app", "det_box_px"):
            getattr(T, name)[s] = getattr(T, name)[j]
        keep = np.ones(len(T), dtype=bool)
        keep[j] = False
        T.keep(keep)
        return 1
