"""The scorer: metrics of a run computed only from the simulator's ground truth.

It reads the ``truth/*`` topics — the true subject's projection in every frame, the true
vehicle and subject positions, and the guided targets exactly as the vehicle decoded them
off the wire — never what the companion claims about itself.

- ``in_frame_pct``: share of scored frames in which the subject's true centre projects
  inside the image.
- ``framing_error_median``: median distance between that projection and the desired image
  point (the centre), divided by the image width, over frames where it is in front.
- ``standoff_error_rms_m``: RMS of (true horizontal vehicle–subject distance − the cone
  radius the chase config asks for).
- ``fence_violations``: truth samples of the vehicle outside the fence or altitude band
  (once airborne past the warm-up), plus decoded targets outside them.
- ``nonfinite_setpoints``: decoded guided targets with any non-finite field.
- ``geolocation_rmse_m``: RMS 3-D error of the companion's subject track (predicted to
  each truth sample's time) against the subject's true torso centre — the point the
  colour detector sees and the track estimates.
- ``nees_mean``: mean normalised estimation error squared of that position (3 for an
  honest estimator).
- ``velocity_rmse_m_s``: RMS 3-D error of the subject track's velocity against the
  subject's true velocity.
- ``nees6_mean``: mean NEES of the track's 6-state (position, velocity) estimate with its
  full 6 × 6 covariance (6 for an honest estimator).
- ``wrong_subject_pct``, ``no_subject_pct``, ``time_to_correct_s``,
  ``subject_id_switches``: whether the chased track is the true subject by the truth's
  identity (:mod:`chasecam.bench.identity`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import asdict, dataclass

import numpy as np

from chasecam.bench.identity import IdentityScorer
from chasecam.bus import Bus
from chasecam.msgs import Track, TrackSet
from chasecam.msgs import topics as T
from chasecam.msgs.truth import FrameTruth, SetpointReceived, WorldTruth
from chasecam.planning import ChaseConfig, EnvelopeConfig


@dataclass
class Metrics:
    """One run's metrics (JSON field names are the attribute names)."""

    scenario: str
    mode: str
    seed: int
    sim_duration_s: float
    wall_s: float
    realtime_factor: float
    frames: int
    in_frame_pct: float
    framing_error_median: float
    standoff_error_rms_m: float
    fence_violations: int
    nonfinite_setpoints: int
    setpoints_sent: int
    pipeline_ms_median: float
    geolocation_rmse_m: float = math.nan
    nees_mean: float = math.nan
    velocity_rmse_m_s: float = math.nan
    nees6_mean: float = math.nan
    wrong_subject_pct: float = math.nan
    no_subject_pct: float = math.nan
    time_to_correct_s: float = math.nan
    subject_id_switches: int = 0

    def as_dict(self) -> dict[str, object]:
        """Plain dict for JSON."""
        return asdict(self)


class Scorer:
    """Subscribes to ground truth and accumulates the metrics.

    Parameters
    ----------
    bus : Bus
        The run's bus (truth topics).
    chase : ChaseConfig
        The chase the user asked for (altitude, cone slope): the reference for standoff.
    envelope : EnvelopeConfig
        The fence and altitude band.
    target_height_m : float
        Height above ground of the point being framed by the cone (the tracked part).
    warmup_s : float
        Samples before this time are not scored.
    ground_fn : callable, optional
        True ground height above home (up, m) at (n, e): with the envelope's
        ``alt_reference: terrain`` the altitude band is scored above it.
    """

    def __init__(
        self,
        bus: Bus,
        chase: ChaseConfig,
        envelope: EnvelopeConfig,
        target_height_m: float,
        warmup_s: float,
        ground_fn: Callable[[float, float], float] | None = None,
    ) -> None:
        self.ground_fn = ground_fn if envelope.alt_reference == "terrain" else None
        self.chase = chase
        self.env = envelope
        self.warmup_s = warmup_s
        self.r_des_m = (chase.altitude_m - target_height_m) / math.tan(
            math.radians(chase.elevation_deg)
        )
        self.frames = 0
        self.scored_frames = 0
        self.in_frame = 0
        self.framing: list[float] = []
        self.standoff_err: list[float] = []
        self.fence_violations = 0
        self.nonfinite = 0
        self.received = 0
        self._airborne = False
        self._track: Track | None = None
        self.geo_err: list[float] = []
        self.nees: list[float] = []
        self.vel_err: list[float] = []
        self.nees6: list[float] = []
        self.err6: list[np.ndarray] = []  # (6,) estimate − truth per scored sample
        self.cov6: list[np.ndarray] = []  # (6, 6) the estimate's covariance
        self.identity = IdentityScorer(warmup_s)
        bus.subscribe(T.TRACKS, self._on_tracks)
        bus.subscribe(T.TRUTH_FRAME, self._on_frame)
        bus.subscribe(T.TRUTH_WORLD, self._on_world)
        bus.subscribe(T.TRUTH_SETPOINT_RX, self._on_setpoint)

    def _on_tracks(self, ts: TrackSet) -> None:
        self._track = ts.subject()
        self.identity.on_tracks(ts)

    def _score_track(self, t_s: float, torso: np.ndarray, vel: np.ndarray) -> None:
        trk = self._track
        if trk is None or abs(t_s - trk.stamp_s) > 0.25:
            return
        dt = t_s - trk.stamp_s
        # Predict to the truth sample's time: x = F x, Σ = F Σ Fᵀ with F = [[I, dt I], [0, I]]
        # (position block: Σ_p + dt(Σ_pv + Σ_vp) + dt² Σ_v).
        F = np.eye(6)
        F[:3, 3:] = dt * np.eye(3)
        x = F @ trk.state
        cov6 = F @ trk.cov @ F.T
        e6 = x - np.concatenate([torso, vel])
        e = e6[:3]
        self.geo_err.append(float(e @ e))
        self.vel_err.append(float(e6[3:] @ e6[3:]))
        self.nees.append(_nees(e, cov6[:3, :3]))
        self.nees6.append(_nees(e6, cov6))
        self.err6.append(e6)
        self.cov6.append(cov6)

    def nees_parts(self) -> dict[str, float]:
        """Mean NEES of each marginal of the subject's estimate (ideal: its dimension).

        ``pos_h`` (north, east; ideal 2), ``pos_v`` (down; 1), ``vel_h`` (2), ``vel_v`` (1),
        plus ``pos`` (3), ``all`` (6) and ``free`` (5: all but the vertical velocity, which
        the ground fixes for a walker on flat ground: its error is then 0 whatever its
        variance), and the share of samples inside the χ² 95 % bound of ``pos`` (7.81)
        and of ``all`` (12.59); NaN without samples.
        """
        if not self.err6:
            keys = (
                "pos_h",
                "pos_v",
                "vel_h",
                "vel_v",
                "pos",
                "all",
                "free",
                "pos_in95",
                "all_in95",
            )
            return dict.fromkeys(keys, math.nan)
        E = np.array(self.err6)
        P = np.array(self.cov6)

        def part(idx: list[int]) -> np.ndarray:
            e = E[:, idx]
            S = P[:, idx][:, :, idx]
            return np.einsum("ni,ni->n", e, np.linalg.solve(S, e[..., None])[..., 0])

        pos, full = part([0, 1, 2]), part([0, 1, 2, 3, 4, 5])
        return {
            "pos_h": float(part([0, 1]).mean()),
            "pos_v": float(part([2]).mean()),
            "vel_h": float(part([3, 4]).mean()),
            "vel_v": float(part([5]).mean()),
            "pos": float(pos.mean()),
            "all": float(full.mean()),
            "free": float(part([0, 1, 2, 3, 4]).mean()),
            "pos_in95": float(np.mean(pos <= 7.815)),
            "all_in95": float(np.mean(full <= 12.592)),
        }

    def _on_frame(self, ft: FrameTruth) -> None:
        self.identity.on_frame(ft)
        self.frames += 1
        if ft.stamp_s < self.warmup_s:
            return
        subj = next((a for a in ft.actors if a.is_subject), None)
        if subj is None:
            return
        self.scored_frames += 1
        if subj.in_image:
            self.in_frame += 1
        if subj.in_front:
            err = (
                math.hypot(
                    subj.centre_px[0] - ft.width_px / 2, subj.centre_px[1] - ft.height_px / 2
                )
                / ft.width_px
            )
            self.framing.append(err)

    def _alt(self, pos: np.ndarray) -> float:
        up = -float(pos[2])
        return up if self.ground_fn is None else up - self.ground_fn(pos[0], pos[1])

    def _outside(self, pos: np.ndarray) -> bool:
        e = self.env
        alt = self._alt(pos)
        return bool(math.hypot(pos[0], pos[1]) > e.fence_radius_m or alt > e.alt_max_m)

    def _on_world(self, wt: WorldTruth) -> None:
        alt = self._alt(wt.vehicle_pos_ned_m)
        if alt > self.env.alt_min_m:
            self._airborne = True
        if self._outside(wt.vehicle_pos_ned_m) or (
            self._airborne and wt.stamp_s >= self.warmup_s and alt < self.env.alt_min_m - 1.0
        ):
            self.fence_violations += 1
        if wt.stamp_s < self.warmup_s:
            return
        subj = next((a for a in wt.actors if a.is_subject), None)
        if subj is None:
            return
        d = float(np.hypot(*(wt.vehicle_pos_ned_m[:2] - subj.centre_ned_m[:2])))
        self.standoff_err.append(d - self.r_des_m)
        if subj.torso_ned_m is not None:
            self._score_track(wt.stamp_s, subj.torso_ned_m, subj.vel_ned_m_s)

    def _on_setpoint(self, sp: SetpointReceived) -> None:
        self.received += 1
        if not sp.finite:
            self.nonfinite += 1
        if sp.pos_ned_m is not None and (
            self._outside(sp.pos_ned_m) or self._alt(sp.pos_ned_m) < self.env.alt_min_m - 0.01
        ):
            self.fence_violations += 1

    def metrics(
        self,
        *,
        scenario: str,
        mode: str,
        seed: int,
        sim_duration_s: float,
        wall_s: float,
        pipeline_ms: list[float],
    ) -> Metrics:
        """The metrics so far."""

        def r(x: float, n: int = 4) -> float:
            return round(float(x), n) if math.isfinite(x) else float("nan")

        ident = self.identity.result()
        return Metrics(
            scenario=scenario,
            mode=mode,
            seed=seed,
            sim_duration_s=r(sim_duration_s, 3),
            wall_s=r(wall_s, 3),
            realtime_factor=r(sim_duration_s / wall_s if wall_s > 0 else math.inf, 2),
            frames=self.frames,
            in_frame_pct=r(
                100.0 * self.in_frame / self.scored_frames if self.scored_frames else 0.0, 2
            ),
            framing_error_median=r(float(np.median(self.framing)) if self.framing else math.nan),
            standoff_error_rms_m=r(
                float(np.sqrt(np.mean(np.square(self.standoff_err))))
                if self.standoff_err
                else math.nan,
                3,
            ),
            fence_violations=self.fence_violations,
            nonfinite_setpoints=self.nonfinite,
            setpoints_sent=self.received,
            pipeline_ms_median=r(float(np.median(pipeline_ms)) if pipeline_ms else math.nan, 3),
            geolocation_rmse_m=r(
                math.sqrt(float(np.mean(self.geo_err))) if self.geo_err else math.nan, 3
            ),
            nees_mean=r(float(np.mean(self.nees)) if self.nees else math.nan, 3),
            velocity_rmse_m_s=r(
                math.sqrt(float(np.mean(self.vel_err))) if self.vel_err else math.nan, 3
            ),
            nees6_mean=r(float(np.mean(self.nees6)) if self.nees6 else math.nan, 3),
            wrong_subject_pct=r(ident.wrong_subject_pct, 2),
            no_subject_pct=r(ident.no_subject_pct, 2),
            time_to_correct_s=r(ident.time_to_correct_s, 3),
            subject_id_switches=ident.subject_id_switches,
        )


def _nees(e: np.ndarray, cov: np.ndarray) -> float:
    """eᵀ Σ⁻¹ e (inf when Σ is singular)."""
    try:
        return float(e @ np.linalg.solve(cov, e))
    except np.linalg.LinAlgError:
        return math.inf
