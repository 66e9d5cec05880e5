"""Multi-object tracking metrics against simulator truth (py-motmetrics), and the helpers
that produce them: the operator's click on the subject, the hypotheses of a run, OSPA.

Ground-truth objects of a frame are the actors whose centre is in the image; hypotheses
are the tracker's confirmed tracks (tentative ones are not reported; see
:class:`RunCapture` for coasting ones). A
hypothesis matches an object within ``max_dist_m`` (2 m) horizontally (NE plane), the
standard CLEAR-MOT matching of :class:`motmetrics.MOTAccumulator`. Besides MOTA, IDF1
and ID switches, the subject gets its own numbers: its ID switches (motmetrics events
of the subject's object), the share of its frames in which the track flagged
``is_subject`` is matched to it, and the NEES and velocity error of that track's
6-state estimate against the true centre and velocity (a subject seen but never matched
by the flagged track counts one switch: never tracked is a failure, not zero switches).
``detection_recall`` is the share
of truth object-frames with an observation within ``max_dist_m``: the MOTA a tracker
could reach if it reported exactly the right observations (its ceiling from detection).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import motmetrics as mm
import numpy as np
from numpy.typing import NDArray
from scipy.optimize import linear_sum_assignment

from chasecam.bus import Bus
from chasecam.msgs import TrackSet
from chasecam.msgs import topics as T
from chasecam.msgs.truth import FrameTruth
from chasecam.sim.config import ActorConfig
from chasecam.uncertainty import nees

from .recorder import RecordedStep

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class Hypotheses:
    """One step's reported tracks: ids (H,), states (H, 6), covariances (H, 6, 6).

    ``updated`` (H,) says which were associated with an observation this step (None:
    unknown, taken as all).
    """

    ids: NDArray[np.int64]
    state: FloatArray
    cov: FloatArray
    subject_id: int | None
    updated: NDArray[np.bool_] | None = None

    @staticmethod
    def from_track_set(ts: TrackSet, keep_ids: set[int] | None = None) -> Hypotheses:
        """The non-tentative tracks of ``ts`` (only those in ``keep_ids`` if given)."""
        tr = [
            t
            for t in ts.tracks
            if t.status != "tentative" and (keep_ids is None or t.track_id in keep_ids)
        ]
        subj = next((t.track_id for t in tr if t.is_subject), None)
        return Hypotheses(
            np.array([t.track_id for t in tr], dtype=np.int64),
            np.array([t.state for t in tr]).reshape(-1, 6),
            np.array([t.cov for t in tr]).reshape(-1, 6, 6),
            subj,
            np.array([t.status == "confirmed" for t in tr], dtype=bool),
        )


@dataclass(frozen=True)
class MotResult:
    """Metrics of one run (see module docstring)."""

    frames: int
    mota: float
    idf1: float
    id_switches: int
    subject_id_switches: int
    subject_frames: int
    subject_flag_correct_pct: float
    subject_distinct_ids: int
    subject_nees_mean: float
    subject_vel_rmse_m_s: float
    subject_pos_rmse_m: float
    detection_recall: float


def evaluate(
    steps: list[RecordedStep],
    hyps: list[Hypotheses],
    max_dist_m: float = 2.0,
    truth_up_offset_m: float = 0.0,
    start_s: float = 0.0,
) -> MotResult:
    """MOT metrics of ``hyps`` (one per step) against the steps' truth.

    ``truth_up_offset_m`` raises the true point for the subject's NEES and RMSE: the
    colour detector sees the shirt, whose centre is 0.155 × height above the body centre
    the truth reports (0.27 m for a 1.75 m person). Steps before ``start_s`` (take-off
    and acquisition, the scorer's warm-up) are not scored.
    """
    if len(steps) != len(hyps):
        raise ValueError(f"{len(steps)} recorded steps but {len(hyps)} hypothesis sets")
    acc = mm.MOTAccumulator(auto_id=True)
    subj_hits = subj_frames = 0
    nees_vals: list[float] = []
    vel_err: list[float] = []
    pos_err: list[float] = []
    flagged_ids: list[int] = []
    n_gt = n_gt_seen = 0
    for s, h in zip(steps, hyps, strict=True):
        if s.stamp_s < start_s:
            continue
        vis = s.truth_visible
        gt_ids, gt_pos = s.truth_ids[vis], s.truth_pos_m[vis]
        d = _sq_dist_ne(gt_pos, h.state[:, :3], max_dist_m**2)
        acc.update(gt_ids.tolist(), h.ids.tolist(), d)
        n_gt += len(gt_ids)
        n_gt_seen += int(np.isfinite(_sq_dist_ne(gt_pos, s.z_m, max_dist_m**2)).any(axis=1).sum())
        if s.subject_id not in gt_ids.tolist():
            continue
        subj_frames += 1
        if h.subject_id is None:
            continue
        flagged_ids.append(h.subject_id)
        k = int(np.flatnonzero(gt_ids == s.subject_id)[0])
        j = int(np.flatnonzero(h.ids == h.subject_id)[0])
        if np.isfinite(d[k, j]):
            subj_hits += 1
            ti = int(np.flatnonzero(s.truth_ids == s.subject_id)[0])
            truth6 = np.concatenate([s.truth_pos_m[ti], s.truth_vel_m_s[ti]])
            truth6[2] -= truth_up_offset_m
            nees_vals.append(float(nees(h.state[[j]], h.cov[[j]], truth6[None])[0]))
            vel_err.append(float(np.sum((h.state[j, 3:] - truth6[3:]) ** 2)))
            pos_err.append(float(np.sum((h.state[j, :3] - truth6[:3]) ** 2)))
    mh = mm.metrics.create()
    summ = mh.compute(acc, metrics=["mota", "idf1", "num_switches", "num_frames"], name="run")
    ev = acc.mot_events
    subj_id = steps[0].subject_id if steps else -1
    subj_sw = int(((ev["Type"] == "SWITCH") & (ev["OId"] == subj_id)).sum())
    if subj_frames and not subj_hits:
        subj_sw += 1  # the subject was never tracked: a failure, not zero switches
    return MotResult(
        frames=int(summ["num_frames"].iloc[0]),
        mota=float(summ["mota"].iloc[0]),
        idf1=float(summ["idf1"].iloc[0]),
        id_switches=int(summ["num_switches"].iloc[0]),
        subject_id_switches=subj_sw,
        subject_frames=subj_frames,
        subject_flag_correct_pct=100.0 * subj_hits / subj_frames if subj_frames else 0.0,
        subject_distinct_ids=len(set(flagged_ids)),
        subject_nees_mean=float(np.mean(nees_vals)) if nees_vals else float("nan"),
        subject_vel_rmse_m_s=float(np.sqrt(np.mean(vel_err))) if vel_err else float("nan"),
        subject_pos_rmse_m=float(np.sqrt(np.mean(pos_err))) if pos_err else float("nan"),
        detection_recall=n_gt_seen / n_gt if n_gt else float("nan"),
    )


def _sq_dist_ne(gt: FloatArray, hyp: FloatArray, max_d2: float) -> FloatArray:
    """Squared NE distances (K, H), NaN beyond ``max_d2`` (motmetrics' "no match")."""
    d = gt[:, None, :2] - hyp[None, :, :2]
    d2 = np.einsum("khi,khi->kh", d, d)
    return np.where(d2 <= max_d2, d2, np.nan)


def ospa(truth_m: FloatArray, est_m: FloatArray, cutoff_m: float = 5.0, p: float = 2.0) -> float:
    """OSPA distance (Schuhmacher et al. 2008) between two point sets (K, 3) and (H, 3), m."""
    k, h = len(truth_m), len(est_m)
    if k == 0 and h == 0:
        return 0.0
    if k == 0 or h == 0:
        return cutoff_m
    d = np.linalg.norm(truth_m[:, None, :] - est_m[None, :, :], axis=2)
    dc = np.minimum(d, cutoff_m) ** p
    r, c = linear_sum_assignment(dc)
    n = max(k, h)
    return float(((dc[r, c].sum() + cutoff_m**p * abs(k - h)) / n) ** (1.0 / p))


class RunCapture:
    """Subscribes to a closed-loop run's bus: records steps and the tracks of each step.

    With ``select`` given (the app's ``Companion.select_subject``), it also plays the
    operator: at the first frame with a confirmed track while the subject is in the
    image, it clicks on the subject's true pixel, repeating until a track is chosen.

    With ``tracker`` given (the companion's :class:`MultiTargetTracker`), the scored
    hypotheses are the tracks updated within the last ``report_coast_s``: a track
    coasting longer is a prediction of an object nobody sees (often one that left the
    image), not a report of one. ``hyps_all`` keeps every confirmed and coasting track.
    """

    def __init__(
        self,
        bus: Bus,
        select: Callable[..., int | None] | None = None,
        tracker: Any = None,
        report_coast_s: float = 0.5,
    ) -> None:
        from .recorder import Recorder

        self.recorder = Recorder(bus)
        self.hyps: list[Hypotheses] = []
        self.hyps_all: list[Hypotheses] = []
        self.tracker = tracker
        self.report_coast_s = report_coast_s
        self.select = select
        self.chosen: int | None = None
        self._frame: FrameTruth | None = None
        bus.subscribe(T.TRUTH_FRAME, self._on_frame)
        bus.subscribe(T.TRACKS, self._on_tracks)

    def _on_frame(self, f: FrameTruth) -> None:
        self._frame = f

    def _on_tracks(self, ts: TrackSet) -> None:
        if len(self.hyps) < len(self.recorder.steps):
            keep = None
            if self.tracker is not None:
                T = self.tracker.tracks
                recent = (ts.stamp_s - T.last_update_s) <= self.report_coast_s
                keep = set(T.ids[recent].tolist())
            self.hyps.append(Hypotheses.from_track_set(ts, keep))
            self.hyps_all.append(Hypotheses.from_track_set(ts))
        if self.select is None or self.chosen is not None or self._frame is None:
            return
        if not any(t.status == "confirmed" for t in ts.tracks):
            return
        subj = next((a for a in self._frame.actors if a.is_subject and a.in_image), None)
        if subj is not None:
            self.chosen = self.select(pixel_xy=(float(subj.centre_px[0]), float(subj.centre_px[1])))

    def result(
        self, max_dist_m: float = 2.0, truth_up_offset_m: float = 0.0, start_s: float = 0.0
    ) -> MotResult:
        """MOT metrics of the captured run (arguments as :func:`evaluate`)."""
        n = min(len(self.hyps), len(self.recorder.steps))
        return evaluate(
            self.recorder.steps[:n], self.hyps[:n], max_dist_m, truth_up_offset_m, start_s
        )

    def result_all(
        self, max_dist_m: float = 2.0, truth_up_offset_m: float = 0.0, start_s: float = 0.0
    ) -> MotResult:
        """As :meth:`result`, scoring every confirmed and coasting track."""
        n = min(len(self.hyps_all), len(self.recorder.steps))
        return evaluate(
            self.recorder.steps[:n], self.hyps_all[:n], max_dist_m, truth_up_offset_m, start_s
        )


def crossing_lookalikes(
    subject: ActorConfig,
    cross_times_s: tuple[float, ...],
    rng: np.random.Generator,
    shirt: str = "red",
) -> list[ActorConfig]:
    """Straight-walking look-alikes that cross the subject's nominal path at the given times.

    The subject's nominal path is its start point and initial heading at its speed; each
    look-alike walks across it at a random angle of 60–120° to it, at 1.0–2.0 m/s,
    arriving at the crossing point at its time.
    """
    h = np.radians(subject.heading_deg)
    d_subj = np.array([np.cos(h), np.sin(h)])
    start = np.array([subject.start_n_m, subject.start_e_m])
    out = []
    for tc in cross_times_s:
        p = start + subject.speed_m_s * tc * d_subj
        ang = h + np.radians(rng.uniform(60, 120)) * rng.choice([-1.0, 1.0])
        v = float(rng.uniform(1.0, 2.0))
        s0 = p - v * tc * np.array([np.cos(ang), np.sin(ang)])
        out.append(
            ActorConfig(
                speed_m_s=v,
                turn_interval_s=600.0,
                turn_max_deg=0.0,
                start_n_m=float(s0[0]),
                start_e_m=float(s0[1]),
                heading_deg=float(np.degrees(ang)),
                shirt=shirt,
                trousers=subject.trousers,
                roam_radius_m=5000.0,
                is_subject=False,
            )
        )
    return out
