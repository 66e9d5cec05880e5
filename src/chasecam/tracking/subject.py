"""Which track is the subject: the operator's choice, a first automatic choice, and
re-identification after an occlusion.

- The operator picks by track id, by a tap on the video or by a box dragged round the
  subject: only a track that is at the tap (its detection's box holds it, or its
  position projects there within its uncertainty); with none, the tap waits for the
  next detection there (:meth:`SubjectKeeper.select`).
- Without a choice (``auto_subject``), ``subject_policy`` chooses, always saying so
  (an announcement with its reason): ``oldest`` (the oldest confirmed track), ``centre``
  (the confirmed track detected nearest the image centre; candidates within
  ``subject_tie_px`` of the nearest fit equally, and then no subject is chosen: the
  keeper lists them in ``ambiguous``, says "subject ambiguous: N candidates" and the
  supervisor frames the group until one is clearly nearest), ``phone`` (nobody until
  the phone's witness calls :meth:`SubjectKeeper.switch_to`).
- The subject's **template**: its appearance (:mod:`chasecam.tracking.appearance`)
  learnt when it is chosen (by any route: the operator, a policy, the phone), then
  updated (running mean, ``appearance_rate``) only while its identity is certain: the
  subject's track was updated this step and no other track (confirmed or tentative)
  lies within the ``reid_gate_prob`` χ²₃ region of it (nobody it could have been
  confused with). The tracker's association scores the subject's track by the
  template, not by its running mean (which a look-alike passing close may have pulled).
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

from chasecam.tracking.appearance import blend, distance_matrix
from chasecam.tracking.config import TrackerConfig
from chasecam.tracking.fuse import ci_fuse_consider
from chasecam.uncertainty.distance import chi2_quantile

if TYPE_CHECKING:
    from chasecam.tracking.projection import Projector
    from chasecam.tracking.tracker import MultiTargetTracker, TrackTable

TAP_SIGMA_PX = 10.0  # a finger's tap on the video, 1 σ (the companion's assumption)
TAP_GATE_PROB = 0.99  # the χ²₂ region of a tap round a track's projected position
PENDING_S = 3.0  # a tap that found no track waits this long for a detection there
PHONE_WAIT_S = 5.0  # a subject lost while the phone spoke this recently waits for it
_TAP_D2 = float(chi2_quantile(TAP_GATE_PROB, 2))


class _Tap:
    """An operator's tap (or box) and the tracks at it."""

    def __init__(
        self,
        pixel_xy: tuple[float, float] | None,
        box_xywh_px: tuple[float, float, float, float] | None,
        expires_s: float,
    ) -> None:
        self.box = None if box_xywh_px is None else np.asarray(box_xywh_px, dtype=np.float64)
        if self.box is not None:
            x, y, w, h = self.box
            self.uv = np.array([x + w / 2, y + h / 2])
            self.what = "box"
        else:
            assert pixel_xy is not None
            self.uv = np.asarray(pixel_xy, dtype=np.float64)
            self.what = "tap"
        self.where = f"({self.uv[0]:.0f}, {self.uv[1]:.0f})"
        self.expires_s = expires_s

    def pick(self, T: TrackTable, t_s: float, project: Projector | None) -> int | None:
        """The row of the track at the tap (see :meth:`SubjectKeeper.select`), or None."""
        if not len(T):
            return None
        u, v = self.uv
        fresh = T.updated & (T.last_update_s == t_s) & np.all(np.isfinite(T.det_box_px), axis=1)
        b = T.det_box_px
        if self.box is not None:  # the box holds the track's detection or its projection
            x, y, w, h = self.box
            c = b[:, :2] + b[:, 2:] / 2
            dist = np.hypot(c[:, 0] - u, c[:, 1] - v)
            ok = fresh & (x <= c[:, 0]) & (c[:, 0] <= x + w) & (y <= c[:, 1]) & (c[:, 1] <= y + h)
            if project is not None:
                px, _, front = project(T.x[:, :3], T.P[:, :3, :3])
                inside = front & (x <= px[:, 0]) & (px[:, 0] <= x + w)
                inside &= (y <= px[:, 1]) & (px[:, 1] <= y + h)
                pd = np.hypot(px[:, 0] - u, px[:, 1] - v)
                dist = np.where(ok, dist, pd)
                ok |= inside
            if not ok.any():
                return None
            rows = np.flatnonzero(ok)
            return int(rows[np.argmin(dist[rows])])
        m = TAP_SIGMA_PX
        held = fresh & (b[:, 0] - m <= u) & (u <= b[:, 0] + b[:, 2] + m)
        held &= (b[:, 1] - m <= v) & (v <= b[:, 1] + b[:, 3] + m)
        if held.any():
            rows = np.flatnonzero(held)
            return int(rows[np.argmin(b[rows, 2] * b[rows, 3])])
        if project is None:
            return None
        px, S, front = project(T.x[:, :3], T.P[:, :3, :3])
        d = np.array([u, v]) - px
        S = S + TAP_SIGMA_PX**2 * np.eye(2)
        d2 = np.einsum("ni,ni->n", d, np.linalg.solve(S, d[..., None])[..., 0])
        ok = front & (d2 <= _TAP_D2)
        if not ok.any():
            return None
        rows = np.flatnonzero(ok)
        return int(rows[np.argmin(d2[rows])])


class SubjectKeeper:
    """Holds the subject's track id and keeps it across occlusions."""

    def __init__(self, cfg: TrackerConfig, tracker: MultiTargetTracker | None = None) -> None:
        self.cfg = cfg
        self.trk = tracker  # the tracker whose table holds the tracks (set by the tracker)
        self.subject_id: int | None = None
        self.chosen_by = ""
        self.reason = ""
        self.announcements: list[tuple[float, int | None, str, str]] = []
        self.pending: _Tap | None = None  # a tap that found no track yet
        self.ambiguous: list[int] = []  # candidates that fit equally (no subject then)
        self.image_centre_px: tuple[float, float] | None = None  # for the centre policy
        self._waiting_said = ""
        self.reid_d2 = float(chi2_quantile(cfg.reid_gate_prob, 3))
        self.template: np.ndarray | None = None  # (D,) the subject's appearance, or None
        # the subject's phone: when its witness last heard a fix (heard_phone)
        self.phone_heard_s: float | None = None
        self._lost = False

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
        if track_id is not None:
            self.ambiguous = []
            self._lost = False
            self._waiting_said = ""
        if track_id != self.subject_id:  # a new subject: learn its template (or forget it)
            self.template = None
            if track_id is not None and self.trk is not None:
                rows = np.flatnonzero(self.trk.tracks.ids == track_id)
                if len(rows):
                    self._learn(self.trk, int(rows[0]))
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
        self,
        trk: MultiTargetTracker,
        track_id: int | None,
        pixel_xy: tuple[float, float] | None,
        box_xywh_px: tuple[float, float, float, float] | None = None,
        project: Projector | None = None,
    ) -> tuple[int | None, str]:
        """Operator's choice by track id, by a tap (``pixel_xy``) or by a box dragged
        round the subject (``box_xywh_px``); returns (id or None, what happened).

        A tap takes only a track that is at the tap: one whose detection in the last
        frame has a box holding the tap (widened by ``TAP_SIGMA_PX``), or whose
        position projects (``project``, :func:`chasecam.tracking.projection.projector`)
        within the χ²₂ ``TAP_GATE_PROB`` region of the tap, the projected uncertainty
        plus the tap's own; the smallest box, then the smallest distance, wins. A box
        takes the track whose last box's centre, or projected position, lies inside it,
        nearest its centre. With no such track the tap is remembered (a pending
        selection): the next detection at the tap starts the subject's track; it
        expires after ``PENDING_S``.
        """
        T = trk.tracks
        if track_id is not None:
            if self.switch_to(int(track_id), "operator", f"track {track_id} chosen by id", trk):
                self.pending = None
                return self.subject_id, f"subject is track {track_id}"
            live = ", ".join(str(i) for i in T.ids.tolist()) or "none"
            return None, f"no live track {track_id} (live tracks: {live}); subject unchanged"
        if pixel_xy is None and box_xywh_px is None:
            return None, "give a track id, a pixel or a box"
        t = trk.t_s if trk.t_s is not None else 0.0
        tap = _Tap(pixel_xy, box_xywh_px, t + PENDING_S)
        pick = tap.pick(T, t, project)
        if pick is not None:
            self.pending = None
            self._set(int(T.ids[pick]), "operator", f"{tap.what} by the operator")
            return self.subject_id, f"subject is track {self.subject_id} ({tap.what})"
        self.pending = tap
        return None, (
            f"no track at the {tap.what} {tap.where}: the subject's track will start from "
            f"the next detection there (for {PENDING_S:.0f} s); subject unchanged"
        )

    def _resolve_pending(self, trk: MultiTargetTracker) -> None:
        """A pending tap takes the first track detected at it, or expires."""
        tap, t = self.pending, trk.t_s
        if tap is None or t is None:
            return
        pick = tap.pick(trk.tracks, t, None)  # only a detection's box: a track seen there
        if pick is not None:
            self.pending = None
            self._set(
                int(trk.tracks.ids[pick]), "operator", f"{tap.what} by the operator (track started)"
            )
        elif t > tap.expires_s:
            self.pending = None
            self.announcements.append(
                (t, None, "", f"{tap.what} at {tap.where} expired: nothing detected there")
            )

    def _choose(self, trk: MultiTargetTracker) -> None:
        """The subject policy's choice (``cfg.subject_policy``), or an ambiguity said."""
        T, pol = trk.tracks, self.cfg.subject_policy
        if pol == "oldest":
            if T.confirmed.any():
                conf = np.flatnonzero(T.confirmed)
                self._set(int(T.ids[conf[np.argmin(T.ids[conf])]]), "auto", "oldest track")
            return
        if pol == "phone":  # the phone's witness chooses through switch_to
            self._say_waiting("waiting for the phone's fixes to pick the subject")
            return
        # centre: the confirmed track detected nearest the image centre
        fresh = T.confirmed & T.updated & (T.last_update_s == trk.t_s)
        fresh &= np.all(np.isfinite(T.det_box_px), axis=1)
        rows = np.flatnonzero(fresh)
        if not len(rows) or self.image_centre_px is None:  # nobody seen now: keep the live
            live = set(T.ids.tolist())
            keep = [i for i in self.ambiguous if i in live]
            self._set_ambiguous(keep if len(keep) > 1 else [], trk)
            return
        b = T.det_box_px[rows]
        c = b[:, :2] + b[:, 2:] / 2
        d = np.hypot(c[:, 0] - self.image_centre_px[0], c[:, 1] - self.image_centre_px[1])
        tied = rows[d <= d.min() + self.cfg.subject_tie_px]
        if len(tied) == 1:
            self._set_ambiguous([], trk)
            self._set(int(T.ids[tied[0]]), "policy:centre", "nearest the centre at engage")
            return
        self._set_ambiguous(sorted(int(i) for i in T.ids[tied]), trk)

    def _set_ambiguous(self, ids: list[int], trk: MultiTargetTracker) -> None:
        """The candidates that fit equally (none: not ambiguous); a change is announced."""
        if ids == self.ambiguous:
            return
        said = len(ids) != len(self.ambiguous)  # a new count is said, a new member is not
        self.ambiguous = ids
        if ids and said:
            t = trk.t_s if trk.t_s is not None else 0.0
            listed = ", ".join(str(i) for i in ids)
            self.announcements.append(
                (
                    t,
                    None,
                    "policy:" + self.cfg.subject_policy,
                    f"subject ambiguous: {len(ids)} candidates (tracks {listed}): "
                    "framing the group",
                )
            )

    def _say_waiting(self, text: str) -> None:
        if self._waiting_said != text:
            self._waiting_said = text
            t = self.trk.t_s if self.trk is not None and self.trk.t_s is not None else 0.0
            self.announcements.append((t, None, "policy:" + self.cfg.subject_policy, text))

    def update(self, trk: MultiTargetTracker) -> int:
        """After a step: re-identify or choose the subject; returns re-identifications (0/1)."""
        T = trk.tracks
        if self.pending is not None:
            self._resolve_pending(trk)
        if len(T) == 1 and self.subject_id is not None and T.ids[0] == self.subject_id:
            return 0  # the subject is the only track: nobody to re-identify it with
        rows = np.flatnonzero(T.ids == self.subject_id) if self.subject_id is not None else []
        if self.subject_id is not None and not len(rows):
            self._set(None, "", f"track {self.subject_id} lost")
            self._lost = True
        if self.subject_id is None:
            if not (self.cfg.auto_subject and self.pending is None):
                return 0
            if self._lost and self._phone_speaks(trk):
                # the policy's guess took a crossing look-alike (ski-crossing seed 5, fused:
                # 1.3 s until the witness put it right); the phone tells within a few fixes
                self._say_waiting("subject lost: waiting for the phone's fixes to find it again")
            else:
                self._choose(trk)
            return 0
        s = int(rows[0])
        if T.updated[s]:
            self._keep_template(trk, s)
            return 0
        cand = np.flatnonzero(T.confirmed & T.updated & (T.born_s > T.seen_s[s]))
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
        for name in (
            "hist",
            "steps",
            "confirmed",
            "updated",
            "last_update_s",
            "seen_s",
            "app",
            "det_box_px",
            "extent_m",
        ):
            getattr(T, name)[s] = getattr(T, name)[j]
        keep = np.ones(len(T), dtype=bool)
        keep[j] = False
        T.keep(keep)
        return 1

    def heard_phone(self, stamp_s: float) -> None:
        """The phone's witness heard a fix stamped ``stamp_s``: for ``PHONE_WAIT_S`` after
        it, a lost subject waits for the phone to find it again instead of being guessed."""
        self.phone_heard_s = stamp_s

    def _phone_speaks(self, trk: MultiTargetTracker) -> bool:
        """The phone's witness heard a fix within ``PHONE_WAIT_S`` of the tracker's time."""
        t, heard = trk.t_s, self.phone_heard_s
        return t is not None and heard is not None and t - heard <= PHONE_WAIT_S


def _mahalanobis(diff: np.ndarray, S: np.ndarray) -> np.ndarray:
    """δᵀ S⁻¹ δ for each row: diff (C, k), S (C, k, k)."""
    return np.einsum("ci,ci->c", diff, np.linalg.solve(S, diff[..., None])[..., 0])
