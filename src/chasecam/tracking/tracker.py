"""The multi-target tracker: predict, associate, update, coast, delete, merge, birth.

The loop reads like the algorithm (Stone Soup's shape, numpy's speed). All live tracks
sit in one table of stacked arrays — states x (N, d), covariances P (N, d, d), ids,
M-of-N hit histories, appearance rows — so every stage is one pass over all tracks at
once, with no Python loop over tracks × observations: the passes are compiled loops
(:mod:`chasecam.tracking.kernels`, numba), in place on the table where they can be, since
at a few dozen tracks numpy's per-call overhead, not the arithmetic, would be the cost:

1. reject bad input: a stale set (time going backwards), observations with non-finite
   or singular covariance; cap the number of observations (nearest a track first);
2. predict every track to the set's time with the motion model (CV or CA);
3. associate (:mod:`chasecam.tracking.association`): χ² gate, Bhattacharyya + appearance
   cost, global assignment, confirmed tracks served before tentative ones (a track born
   of one observation its confirmed track's gate missed does not then take that
   track's next observations and leave a coasting duplicate), and size consistency (an
   observation whose box spans less than ``min_extent_ratio`` of the track's usual
   size, in metres at its range, does not update it);
4. update the assigned tracks (batched Kalman, Joseph form); the others coast (a missed
   detection is a value: their hit history records a 0);
5. confirm tentative tracks that reach M hits in the last N steps; delete tentative
   tracks that cannot, and confirmed tracks uncovered for longer than ``max_coast_s``
   (the subject: ``subject_max_coast_s``) or whose position σ exceeds
   ``max_pos_sigma_m``;
6. fuse a tentative track that duplicates an older one into it by covariance
   intersection (their errors may be correlated in unknown ways);
7. start tentative tracks from unassigned observations outside every confirmed track's
   exclusion region;
8. keep the subject (:class:`chasecam.tracking.subject.SubjectKeeper`): operator choice,
   automatic first choice, re-identification after occlusion.

Every step leaves a :class:`StepReport` saying what was dropped and why.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from chasecam.msgs import ObservationSet, Track, TrackSet
from chasecam.msgs.core import COMMON_SOURCES
from chasecam.tracking import kernels
from chasecam.tracking.appearance import PART_BINS, PART_COUNT, blend, descriptor_rows
from chasecam.tracking.association import Association, associate
from chasecam.tracking.config import TrackerConfig
from chasecam.tracking.frame_reset import reset_transform, transform_cov
from chasecam.tracking.fuse import ci_fuse_consider
from chasecam.tracking.kernels import FLOOR_M2
from chasecam.tracking.merge import merged_pairs, widened
from chasecam.tracking.models import CommonModeModel, common_mode_taus, initial_cov, make_model
from chasecam.tracking.projection import Projector
from chasecam.tracking.subject import SubjectKeeper
from chasecam.uncertainty.distance import chi2_quantile

FloatArray = NDArray[np.float64]
_NO_ROWS = np.zeros(0, dtype=np.intp)
_ONES_U64 = np.ones(16, dtype=np.uint64)  # one hit, one step: a new track's counters
_ONES_U64.setflags(write=False)
_FALSE = np.zeros(16, dtype=bool)
_FALSE.setflags(write=False)
_NO_C = np.zeros((0, 0, 0))  # C and L when the update has no common-mode terms
_NO_L = np.zeros((0, 3, 0))
# a track's extent follows its boxes' sizes over ~10 updates (a rider's shirt turns,
# a person comes out from behind a wall)
EXTENT_RATE = 0.1


@dataclass
class StepReport:
    """What one step did with its input (counts), for logs and the operator."""

    stamp_s: float
    observations_in: int = 0
    invalid: int = 0
    dropped_cap: int = 0
    stale: bool = False
    assigned: int = 0
    births: int = 0
    deleted: int = 0
    merged: int = 0
    reidentified: int = 0
    notes: list[str] = field(default_factory=list)


class TrackTable:
    """The live tracks as stacked arrays (row i is one track)."""

    def __init__(
        self, dim: int, app_dim: int = PART_COUNT * PART_BINS, n_common: int = len(COMMON_SOURCES)
    ) -> None:
        self.dim = dim
        self.app_dim = app_dim
        self.x = np.zeros((0, dim))
        self.P = np.zeros((0, dim, dim))
        self.ids = np.zeros(0, dtype=np.int64)
        self.hist = np.zeros(0, dtype=np.uint64)
        self.steps = np.zeros(0, dtype=np.int64)
        self.confirmed = np.zeros(0, dtype=bool)
        self.updated = np.zeros(0, dtype=bool)
        self.born_s = np.zeros(0)
        self.last_update_s = np.zeros(0)
        self.seen_s = np.zeros(0)  # last update by an associated observation (the camera)
        self.app = np.zeros((0, app_dim))
        self.det_box_px = np.full((0, 4), np.nan)
        # how large the object is, m: running mean of its boxes' longer side (NaN: unknown)
        self.extent_m = np.zeros(0)
        # cross-covariance of each track's error with the common-mode sources (kalman.py)
        self.C = np.zeros((0, dim, n_common))

    def __len__(self) -> int:
        return len(self.ids)

    _fields = (
        "x",
        "P",
        "ids",
        "hist",
        "steps",
        "confirmed",
        "updated",
        "born_s",
        "last_update_s",
        "seen_s",
        "app",
        "det_box_px",
        "extent_m",
        "C",
    )

    def keep(self, mask: NDArray[np.bool_]) -> None:
        """Keep the rows where ``mask`` is true."""
        self.take(mask.nonzero()[0])  # ``take`` of rows costs a third of boolean indexing

    def take(self, rows: NDArray[np.intp]) -> None:
        """Keep the rows ``rows`` (ascending), in that order."""
        for name in self._fields:
            setattr(self, name, getattr(self, name).take(rows, axis=0))

    def append(
        self,
        x: FloatArray,
        P: FloatArray,
        ids: NDArray[np.int64],
        t_s: float,
        app: FloatArray,
        box: FloatArray,
        C: FloatArray | None = None,
        extent_m: FloatArray | None = None,
    ) -> None:
        """Add new tentative tracks, one hit each (C: their cross-covariances, default 0;
        extent_m: their sizes, default unknown)."""
        k = len(ids)
        one, no, t = _ONES_U64[:k], _FALSE[:k], np.full(k, t_s)
        if k > len(one):
            one, no = np.ones(k, dtype=np.uint64), np.zeros(k, dtype=bool)
        cat = np.concatenate  # concatenate copies: the shared constant rows stay as they are
        self.x, self.P, self.ids = cat([self.x, x]), cat([self.P, P]), cat([self.ids, ids])
        self.hist = cat([self.hist, one])
        self.steps = cat([self.steps, one.view(np.int64)])
        self.confirmed, self.updated = cat([self.confirmed, no]), cat([self.updated, ~no])
        self.born_s, self.last_update_s = cat([self.born_s, t]), cat([self.last_update_s, t])
        self.seen_s = cat([self.seen_s, t])
        self.app, self.det_box_px = cat([self.app, app]), cat([self.det_box_px, box])
        self.extent_m = cat([self.extent_m, np.full(k, np.nan) if extent_m is None else extent_m])
        self.C = cat([self.C, np.zeros((k, *self.C.shape[1:])) if C is None else C])


class MultiTargetTracker:
    """Tracks everything the detector reports; keeps the subject's identity.

    Pure: state changes only through :meth:`step` / :meth:`step_arrays` and the
    operator's :meth:`select_subject`.

    Parameters
    ----------
    cfg : TrackerConfig, optional
    """

    def __init__(self, cfg: TrackerConfig | None = None) -> None:
        self.cfg = c = cfg or TrackerConfig()
        self.model = make_model(c.motion_model, c.accel_sigma_m_s2)
        self.common = CommonModeModel(
            common_mode_taus(
                c.vehicle_position_error_tau_s,
                c.camera_attitude_error_tau_s,
                c.target_height_error_tau_s,
            ),
            c.vehicle_position_error_smoothing_s,
            c.detection_error_white_share,
            c.detection_error_tau_s,
        )
        self.tracks = TrackTable(self.model.dim, n_common=self.common.m)
        # True while no observation with common-mode factors has reached the tracks since
        # the table was last empty: then every C is 0 and stays 0 (its terms are skipped)
        self.c_zero = True
        self.t_s: float | None = None
        self.next_id = 1
        self.gate_d2 = float(chi2_quantile(c.gate_prob, 3))
        self.birth_d2 = (
            float(chi2_quantile(c.birth_exclusion_prob, 3)) if c.birth_exclusion_prob else 0.0
        )
        self.merge_d2 = float(chi2_quantile(c.merge_prob, 3)) if c.merge_prob else 0.0
        self.window_mask = np.uint64((1 << c.confirm_window) - 1)
        self.max_pos_var = c.max_pos_sigma_m**2
        self.use_bhattacharyya = c.distance == "bhattacharyya"
        self.have_app = False  # set per step: does any observation carry a descriptor
        base = initial_cov(
            self.model.dim, np.zeros((3, 3)), c.init_vel_sigma_m_s, c.init_vert_vel_sigma_m_s
        )
        self.birth_cov = base
        self.subject = SubjectKeeper(c, self)
        self.k = kernels.compiled()
        self.last_report = StepReport(0.0)
        self.totals = StepReport(0.0)

    # ----------------------------------------------------------------- public API
    def step(self, obs: ObservationSet) -> TrackSet:
        """Process one frame's observations; return every live track at the set's time."""
        m = len(obs.observations)
        z = np.array([o.pos_ned_m for o in obs.observations]).reshape(m, 3)
        R = np.array([o.cov_ned_m2 for o in obs.observations]).reshape(m, 3, 3)
        dets = [o.detection for o in obs.observations]
        descs = [d.descriptor if d is not None and d.descriptor.size else None for d in dets]
        boxes = np.array(
            [d.box_xywh_px if d is not None else np.full(4, np.nan) for d in dets]
        ).reshape(m, 4)
        ext = np.array([o.extent_m for o in obs.observations], dtype=np.float64)
        nc = len(COMMON_SOURCES)
        zero = np.zeros((3, nc))
        L = (
            np.array(
                [o.common_ned_m if o.common_ned_m is not None else zero for o in obs.observations]
            ).reshape(m, 3, nc)
            if any(o.common_ned_m is not None for o in obs.observations)
            else None
        )
        self.step_arrays(obs.stamp_s, z, R, descs, boxes, L, ext)
        return self.track_set()

    def step_arrays(
        self,
        t_s: float,
        z_m: FloatArray,
        R_m2: FloatArray,
        descriptors: list[FloatArray | None] | FloatArray | None = None,
        boxes_px: FloatArray | None = None,
        common_m: FloatArray | None = None,
        extent_m: FloatArray | None = None,
    ) -> StepReport:
        """The core step on raw arrays: z (M, 3) NED positions, m; R (M, 3, 3), m².

        ``descriptors`` (M entries, each (D,) or None; or an (M, D) array, NaN rows for
        none), ``boxes_px`` (M, 4), ``common_m`` (M, 3, len(COMMON_SOURCES)), the
        common-mode factors L of the observations (R includes L Lᵀ), and ``extent_m``
        (M,), each box's size at its range (m, NaN: unknown), are optional.
        Never raises on bad values: they are dropped and counted in the returned report.
        """
        c, T = self.cfg, self.tracks
        rep = StepReport(float(t_s), observations_in=len(z_m))
        self.last_report = rep
        if not math.isfinite(t_s):
            rep.stale = True
            rep.notes.append("non-finite time stamp: set ignored")
            return self._finish(rep)
        if self.t_s is not None and t_s < self.t_s:
            rep.stale = True
            rep.notes.append(f"time went backwards ({t_s:.3f} < {self.t_s:.3f} s): set ignored")
            return self._finish(rep)
        if not len(T):
            self.c_zero = True
        z, R, app, box, L = self._clean_input(
            z_m, R_m2, descriptors, boxes_px, common_m, extent_m, rep
        )
        # 2. predict
        dt = 0.0 if self.t_s is None else t_s - self.t_s
        self.t_s = float(t_s)
        if len(T) and dt > 0.0:  # in place, compiled (the model's predict, row by row)
            F, Q = self.model.transition(dt)
            self.k.predict(T.x, T.P, F, Q)
            if not self.c_zero:
                self.k.predict_cross(T.C, F, self.common.phi(dt))
        if not len(T) and not len(z):  # nothing tracked, nothing seen: only the subject
            rep.reidentified = self.subject.update(self)
            return self._finish(rep)
        z, R, app, box, L = self._cap(z, R, app, box, L, rep)
        L = self._lift(L, R)  # after the cap: per observation, so only the kept ones
        if L is not None and len(L):
            self.c_zero = False  # (while it was True every C was 0: predicting them was moot)
        # 3. associate
        a = associate(
            T.x,
            T.P,
            z,
            R,
            self.gate_d2,
            self.use_bhattacharyya,
            self.subject.association_rows(self),
            app if self.have_app else None,
            c.appearance_weight,
            c.appearance_gate,
            None if T.confirmed.all() else ~T.confirmed,
            T.extent_m,
            box[:, 4],
            c.min_extent_ratio,
        )
        rep.assigned = len(a.track_idx)
        free = self._unclaimed(a, len(z))  # before deletions renumber the rows
        # 4. update and coast
        T.updated = self._update(a, z, R, app, box, L, float(t_s))
        # 5. confirm and delete
        self._delete(rep)
        # 6. merge duplicates of older tracks
        self._merge_tentative(rep)
        # 7. births
        self._birth(z, R, app, box, L, free, rep)
        # 8. the subject
        rep.reidentified = self.subject.update(self)
        return self._finish(rep)

    def select_subject(
        self,
        track_id: int | None = None,
        pixel_xy: tuple[float, float] | None = None,
        box_xywh_px: tuple[float, float, float, float] | None = None,
        project: Projector | None = None,
    ) -> tuple[int | None, str]:
        """The operator's choice of subject: by track id, or by a tap or a box on the last
        frame (``project``: the tracks' projection into it; see
        :meth:`chasecam.tracking.subject.SubjectKeeper.select`).

        Returns (chosen id or None, message saying what happened).
        """
        return self.subject.select(self, track_id, pixel_xy, box_xywh_px, project)

    def observe(
        self,
        track_id: int,
        z_m: FloatArray,
        R_m2: FloatArray,
        floor_m2: FloatArray | None = None,
    ) -> bool:
        """Update one track with an observation of its position at the tracker's time.

        For a sensor that knows whose position it measures (the subject's phone in the
        fused mode): no association, no birth. z (3,) NED m, R (3, 3) m²; its error is
        independent of the camera's common-mode sources. ``floor_m2`` (3, 3): the part
        of R that every such observation shares (the phone's offset, not yet known
        better): however many of them are fused, the track's position covariance is
        kept at least that (its positive excess is added back). The track counts as
        updated (status, coasting limit) but not as seen (``seen_s``: re-identification
        still merges a track the camera starts on the subject after losing it). False
        if no live track has that id or z, R are bad.
        """
        T = self.tracks
        rows = np.flatnonzero(T.ids == track_id)
        z = np.asarray(z_m, float).reshape(1, 3)
        R = np.asarray(R_m2, float).reshape(1, 3, 3)
        R = 0.5 * (R + R.transpose(0, 2, 1))
        if not len(rows) or not (np.all(np.isfinite(z)) and np.all(np.isfinite(R))):
            return False
        if np.any(np.linalg.eigvalsh(R[0]) <= 0.0):
            return False
        ti, oi = rows[:1].astype(np.intp), np.zeros(1, dtype=np.intp)
        if not self.cfg.common_mode:
            self.k.update_rows(T.x, T.P, _NO_C, ti, oi, z, R, _NO_L, False, 0.0)
        elif self.c_zero:
            self.k.update_rows(T.x, T.P, _NO_C, ti, oi, z, R, _NO_L, False, FLOOR_M2)
        else:
            Lz = np.zeros((1, 3, T.C.shape[2]))
            self.k.update_rows(T.x, T.P, T.C, ti, oi, z, R, Lz, True, FLOOR_M2)
        if floor_m2 is not None:
            r = int(ti[0])
            w, V = np.linalg.eigh(np.asarray(floor_m2, float) - T.P[r, :3, :3])
            if w[-1] > 0.0:  # P_pos ⪰ floor: add the positive part of the deficit
                T.P[r, :3, :3] += (V * np.maximum(w, 0.0)) @ V.T
        if not (T.updated[ti[0]] and T.last_update_s[ti[0]] == self.t_s):
            T.det_box_px[ti] = np.nan  # no detection updated it in this step: no box
        T.updated[ti] = True
        if self.t_s is not None:
            T.last_update_s[ti] = self.t_s
        return True

    def shift(
        self,
        delta_ned_m: FloatArray,
        from_ned_m: FloatArray | None = None,
        vel_ned_m_s: FloatArray | None = None,
    ) -> None:
        """The navigation frame moved by ``delta_ned_m`` (NED, m; an EKF position reset):
        move every track to where the camera's next observation of it will be.

        With the vehicle's position before the step (``from_ned_m``, old frame) and its
        velocity, a track below the vehicle keeps its height and its bearing from the
        camera (:func:`chasecam.tracking.frame_reset.reset_transform`: a vertical step
        slides ground intersections along their rays); without, every track translates
        by the step. Covariances (and common-mode cross-covariances) go through the
        map's Jacobian.
        """
        T = self.tracks
        if not len(T):
            return
        T.x, J = reset_transform(T.x, delta_ned_m, from_ned_m, vel_ned_m_s)
        T.P = transform_cov(J, T.P)
        if not self.c_zero:
            T.C = J @ T.C

    def track_set(self) -> TrackSet:
        """Every live track as messages (6-state part of the estimate)."""
        T = self.tracks
        t = self.t_s if self.t_s is not None else 0.0
        sid = self.subject.subject_id
        ids = T.ids.tolist()
        conf = T.confirmed.tolist()
        status = [
            "tentative" if not c else "confirmed" if u else "coasting"
            for c, u in zip(conf, T.updated.tolist(), strict=True)
        ]
        subj = [i == sid and c for i, c in zip(ids, conf, strict=True)]
        # the box of the detection that updated the track in this step (none if coasting)
        fresh = T.updated & (T.last_update_s == t)
        boxes = np.where(fresh[:, None], T.det_box_px, np.nan)
        return TrackSet(t, Track.many(t, ids, T.x[:, :6], T.P[:, :6, :6], status, subj, boxes))

    # ---------------------------------------------------------------- internals
    def _finish(self, rep: StepReport) -> StepReport:
        tot = self.totals
        tot.observations_in += rep.observations_in
        tot.invalid += rep.invalid
        tot.dropped_cap += rep.dropped_cap
        tot.assigned += rep.assigned
        tot.births += rep.births
        tot.deleted += rep.deleted
        tot.merged += rep.merged
        tot.reidentified += rep.reidentified
        tot.stale = tot.stale or rep.stale
        return rep

    def _clean_input(
        self,
        z_m: FloatArray,
        R_m2: FloatArray,
        descriptors: list[FloatArray | None] | FloatArray | None,
        boxes_px: FloatArray | None,
        common_m: FloatArray | None,
        extent_m: FloatArray | None,
        rep: StepReport,
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray | None]:
        """The usable observations as arrays (z, R, app, box, L); L None: no common-mode
        factors (with ``common_mode`` off, or none given). Every R is exactly symmetric.
        ``box`` is (M, 5): the box (x, y, w, h px) and its extent (m, NaN: unknown)."""
        z = np.ascontiguousarray(z_m, dtype=np.float64).reshape(-1, 3)
        R = np.ascontiguousarray(R_m2, dtype=np.float64).reshape(-1, 3, 3)
        m = len(z)
        nc = len(COMMON_SOURCES)
        if len(R) != m:
            rep.invalid += m
            rep.notes.append(f"{m} positions but {len(R)} covariances: set ignored")
            m = 0
            z, R = z[:0], R[:0]
        T = self.tracks
        if not len(T):  # an empty table takes the descriptors' length (the detector's)
            dim = _descriptor_dim(descriptors)
            if dim and dim != T.app_dim:
                T.app_dim, T.app = dim, np.zeros((0, dim))
        app = descriptor_rows(descriptors, m, T.app_dim)
        self.have_app = (
            not math.isnan(app[0, 0]) if m == 1 else bool(m) and not np.isnan(app[:, 0]).all()
        )
        box = np.full((m, 5), np.nan)
        if boxes_px is not None and len(boxes_px) == m:
            box[:, :4] = np.asarray(boxes_px, dtype=np.float64).reshape(-1, 4)
        if extent_m is not None and len(extent_m) == m:
            box[:, 4] = np.asarray(extent_m, dtype=np.float64).reshape(-1)
        L = None
        if self.cfg.common_mode and common_m is not None and len(common_m) == m:
            L = np.ascontiguousarray(common_m, dtype=np.float64).reshape(m, 3, nc)
        # finite, symmetric to round-off and PD; Rs = (R + Rᵀ)/2 (compiled, one pass)
        Rs = np.empty_like(R)
        ok, bad = self.k.check_observations(z, R, _NO_L if L is None else L, L is not None, Rs)
        if bad:
            rep.invalid += bad
            rep.notes.append(
                f"{bad} observations with non-finite values or a singular covariance dropped"
            )
            z, Rs, app, box = z[ok], Rs[ok], app[ok], box[ok]
            L = None if L is None else L[ok]
        return z, Rs, app, box, L

    def _lift(self, L: FloatArray | None, R: FloatArray) -> FloatArray | None:
        """The factors L on the carried sources (:meth:`CommonModeModel.lift`)."""
        return self.common.lift(L, R) if self.cfg.common_mode and len(R) else L

    def _cap(
        self,
        z: FloatArray,
        R: FloatArray,
        app: FloatArray,
        box: FloatArray,
        L: FloatArray | None,
        rep: StepReport,
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray | None]:
        cap = self.cfg.max_observations
        if len(z) <= cap:
            return z, R, app, box, L
        T = self.tracks
        if len(T):
            # squared distance to the nearest predicted track: (N, M) with N ≤ max_tracks
            diff = T.x[:, None, :3] - z[None, :, :]
            key = np.min(np.einsum("nmk,nmk->nm", diff, diff), axis=0)
        else:
            key = np.trace(R, axis1=1, axis2=2)  # most precise first
        keep = np.sort(np.argpartition(key, cap - 1)[:cap])
        rep.dropped_cap = len(z) - cap
        rep.notes.append(
            f"{len(z)} observations exceed the cap of {cap}: kept the {cap} nearest a track"
        )
        return z[keep], R[keep], app[keep], box[keep], None if L is None else L[keep]

    def _update(
        self,
        a: Association,
        z: FloatArray,
        R: FloatArray,
        app: FloatArray,
        box: FloatArray,
        L: FloatArray | None,
        t_s: float,
    ) -> NDArray[np.bool_]:
        """Kalman-update the assigned tracks; returns which rows were updated (hit).

        With ``common_mode`` on, the update is the consider (Schmidt) form that also
        carries each track's cross-covariance with the observations' common-mode sources
        (:func:`chasecam.tracking.kalman.consider_update_batch`; the floored Kalman update
        when neither has any: the same numbers), in place on the assigned rows
        (:func:`chasecam.tracking.kernels_table.update_rows`).
        """
        T = self.tracks
        n = len(T)
        hit = np.zeros(n, dtype=bool)
        ti, oi = a.track_idx, a.obs_idx
        if not len(ti):
            return hit
        hit[ti] = True
        R_use = R
        if len(ti) < n:  # a merged blob needs a track that got nothing
            own, other, obs = merged_pairs(T, a, hit, z, self.cfg.merge_radius_m)
            if self.cfg.merged_blob == "widen":
                R_use = widened(T, R, own, other, obs)
            elif len(obs):  # hold: neither track takes the blob; both are seen
                held = np.isin(oi, obs)
                seen = np.concatenate([ti[held], other])
                T.last_update_s[seen] = t_s
                T.seen_s[seen] = t_s
                T.det_box_px[seen] = np.nan  # the blob is both's: neither has a box of its own
                hit[seen] = True
                ti, oi = ti[~held], oi[~held]
                if not len(ti):
                    return hit
        # the rows of the table updated in place (compiled; kalman.py's batched forms)
        if not self.cfg.common_mode:
            self.k.update_rows(T.x, T.P, _NO_C, ti, oi, z, R_use, _NO_L, False, 0.0)
        elif L is None and self.c_zero:  # C = 0 stays 0: the floored Kalman update
            self.k.update_rows(T.x, T.P, _NO_C, ti, oi, z, R_use, _NO_L, False, FLOOR_M2)
        else:
            Lz = np.zeros((len(z), 3, T.C.shape[2])) if L is None else L
            self.k.update_rows(T.x, T.P, T.C, ti, oi, z, R_use, Lz, True, FLOOR_M2)
        if self.have_app:
            T.app[ti] = blend(T.app.take(ti, 0), app.take(oi, 0), self.cfg.appearance_rate)
        seen = box.take(oi, 0)
        T.det_box_px[ti] = seen[:, :4]
        ext, now = T.extent_m[ti], seen[:, 4]
        T.extent_m[ti] = np.where(
            np.isnan(ext), now, np.where(np.isnan(now), ext, ext + EXTENT_RATE * (now - ext))
        )
        T.last_update_s[ti] = t_s
        T.seen_s[ti] = t_s
        return hit

    def _delete(self, rep: StepReport) -> None:
        """Hit histories, confirmation (M of N) and deletion (:func:`kernels.bookkeep`)."""
        T, c = self.tracks, self.cfg
        sid = self.subject.subject_id
        rows, broken = self.k.bookkeep(
            T.updated,
            T.hist,
            T.steps,
            T.confirmed,
            T.last_update_s,
            T.ids,
            T.x,
            T.P,
            self.t_s,
            -1 if sid is None else sid,
            c.max_coast_s,
            c.subject_max_coast_s,
            self.max_pos_var,
            self.window_mask,
            c.confirm_hits,
            c.confirm_window,
        )
        if broken:
            rep.notes.append(f"{broken} tracks went non-finite: deleted")
        if len(rows) < len(T):
            rep.deleted += len(T) - len(rows)
            T.take(rows)

    def _merge_tentative(self, rep: StepReport) -> None:
        T = self.tracks
        if len(T) < 2 or self.merge_d2 <= 0.0 or T.confirmed.all():  # needs a young and an old
            return
        young, old = self.k.merge_pairs(T.x, T.P, T.confirmed, T.updated, T.steps, self.merge_d2)
        if not len(young):
            return
        drop = np.zeros(len(T), dtype=bool)
        for yi, oi in zip(young.tolist(), old.tolist(), strict=True):
            T.x[oi], T.P[oi], T.C[oi] = ci_fuse_consider(
                T.x[oi], T.P[oi], T.C[oi], T.x[yi], T.P[yi], T.C[yi]
            )
            drop[yi] = True
        rep.merged += int(drop.sum())
        T.keep(~drop)

    def _unclaimed(self, a: Association, m: int) -> NDArray[np.intp]:
        """Observations nobody took, outside every confirmed track's exclusion region."""
        if len(a.obs_idx) == m:
            return _NO_ROWS
        return self.k.unclaimed(
            m, a.obs_idx, a.pair_t, a.pair_o, a.pair_d2, self.tracks.confirmed, self.birth_d2
        )

    def _birth(
        self,
        z: FloatArray,
        R: FloatArray,
        app: FloatArray,
        box: FloatArray,
        L: FloatArray | None,
        idx: NDArray[np.intp],
        rep: StepReport,
    ) -> None:
        """Tentative tracks from the unclaimed observations ``idx``, up to ``max_tracks``."""
        T, c = self.tracks, self.cfg
        if not len(idx):
            return
        room = max(0, c.max_tracks - len(T))
        if len(idx) > room:
            rep.notes.append(
                f"track limit {c.max_tracks} reached: {len(idx) - room} births refused"
            )
            idx = idx[:room]
        if not len(idx):
            return
        k = len(idx)
        # x̂ = z = x + L β + v, so the error e = x − x̂ has E[e βᵀ] = −L in position
        x, P, C = self.k.birth_rows(
            z, R, _NO_L if L is None else L, L is not None, idx, self.birth_cov, T.C.shape[2]
        )
        ids = np.arange(self.next_id, self.next_id + k, dtype=np.int64)
        self.next_id += k
        born = box.take(idx, 0)
        T.append(x, P, ids, self.t_s or 0.0, app.take(idx, 0), born[:, :4], C, born[:, 4])
        rep.births += k


def _descriptor_dim(descriptors: list[FloatArray | None] | FloatArray | None) -> int:
    """Length of the descriptors (0: none)."""
    if descriptors is None:
        return 0
    if isinstance(descriptors, np.ndarray):
        return int(descriptors.shape[1]) if descriptors.ndim == 2 else 0
    return next((int(d.size) for d in descriptors if d is not None and d.size), 0)
