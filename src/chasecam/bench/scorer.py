"""The scorer: metrics of a run computed only from the simulator's ground truth.

It reads the ``truth/*`` topics — the true subject's projection in every frame, the true
vehicle and subject positions, and the guided targets exactly as the vehicle decoded them
off the wire — never what the companion claims about itself.

- ``in_frame_pct``: share of scored frames in which the subject's true centre projects
  inside the image.
- ``framing_error_median``: median distance between that projection and the desired image
  point, divided by the image width, over frames where it is in front. The desired point
  is the centre, or with ``chase.framing: thirds`` the vertical third (at mid-height) on
  the side away from the subject's true motion across the line of sight (its true
  velocity low-passed over ``heading_tau_s``; the side changes once that exceeds
  ``thirds_switch_m_s`` the other way, and the point moves over ``thirds_move_s``).
- ``framing_error_p95``: the 95th percentile of the same distances.
- ``time_to_reacquire_s``: the longest time from a loss of the subject from the frame (its
  true centre out of the image, or under 30 % of it seen, for at least 0.3 s) until it
  is framed again; a loss the run ends in counts up to the end; NaN without losses
  (:mod:`chasecam.bench.losses`).
- ``standoff_error_rms_m``: RMS of (true horizontal vehicle–subject distance − the
  distance the shot asks for: the cone radius, ``shot_distance_m``, the orbit's radius or
  the offset's length; not scored for ``look``).
- ``shot_angle_error_rms_deg`` (behind, ahead, side): RMS of the true bearing from the
  subject to the vehicle minus (the subject's true smoothed heading + the shot's angle:
  180°, 0°, ±90°), the heading that of its true velocity low-passed over
  ``heading_tau_s``, held while slower than ``heading_min_speed_m_s``.
- ``orbit_radius_error_rms_m`` (orbit): RMS of the true horizontal distance minus the
  orbit's radius.
- ``fence_violations``: truth samples of the vehicle horizontally outside the fence (the
  circle, the inclusion polygon, or inside an exclusion zone, of the companion's config
  and of the flight controller's own fence), plus decoded targets outside it.
- ``altitude_violations``: truth samples of the vehicle above ``alt_max_m`` (any time) or
  more than 1 m below ``alt_min_m`` (once airborne, past the warm-up), plus decoded
  targets outside the band.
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
- ``wrong_subject_pct``, ``no_subject_pct``, ``time_to_correct_s``, ``time_to_find_s``,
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
from chasecam.planning.fence_shapes import config_shapes
from chasecam.planning.geofence import Geofence

from .losses import VISIBLE_MIN, find_losses, time_to_reacquire_s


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
    altitude_violations: int = 0
    framing_error_p95: float = math.nan
    time_to_reacquire_s: float = math.nan
    shot_angle_error_rms_deg: float = math.nan
    orbit_radius_error_rms_m: float = math.nan
    wrong_subject_pct: float = math.nan
    no_subject_pct: float = math.nan
    time_to_correct_s: float = math.nan
    subject_id_switches: int = 0
    time_to_find_s: float = math.nan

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
    truth_fence : Geofence, optional
        The fence itself (no margin): the companion's configured shapes and the flight
        controller's; default the configured shapes given in NE metres.
    """

    def __init__(
        self,
        bus: Bus,
        chase: ChaseConfig,
        envelope: EnvelopeConfig,
        target_height_m: float,
        warmup_s: float,
        ground_fn: Callable[[float, float], float] | None = None,
        truth_fence: Geofence | None = None,
    ) -> None:
        if truth_fence is None:
            truth_fence = Geofence(config_shapes(envelope, None)[0], 0.0)
        self.truth_fence = truth_fence
        self.ground_fn = ground_fn if envelope.alt_reference == "terrain" else None
        self.chase = chase
        self.env = envelope
        self.warmup_s = warmup_s
        self.r_des_m = (chase.altitude_m - target_height_m) / math.tan(
            math.radians(chase.elevation_deg)
        )
        self.r_shot_m = _shot_distance_m(chase, self.r_des_m)
        self.shot_rel_rad = _shot_angle_rad(chase)
        self.shot_err_deg: list[float] = []
        self.orbit_err: list[float] = []
        self._vel_f: np.ndarray | None = None  # the subject's true low-passed velocity (n, e)
        self._heading: float | None = None
        self._t_world: float | None = None
        self._third = 0.5  # the desired image point's x, fraction of the width
        self._third_target = 0.5
        self.frames = 0
        self.scored_frames = 0
        self.in_frame = 0
        self.framing: list[float] = []
        self._framed_t: list[float] = []  # scored frames' times, and whether each framed it
        self._framed: list[bool] = []
        self.standoff_err: list[float] = []
        self.fence_violations = 0
        self.altitude_violations = 0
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
        bus.subscribe(T.TRUTH_BEACON_SENT, self.identity.on_beacon_sent)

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
        self._framed_t.append(ft.stamp_s)
        self._framed.append(subj.in_image and subj.visible_fraction >= VISIBLE_MIN)
        if subj.in_front:
            u_des = self._third * ft.width_px
            err = (
                math.hypot(subj.centre_px[0] - u_des, subj.centre_px[1] - ft.height_px / 2)
                / ft.width_px
            )
            self.framing.append(err)

    def _alt(self, pos: np.ndarray) -> float:
        up = -float(pos[2])
        return up if self.ground_fn is None else up - self.ground_fn(pos[0], pos[1])

    def _outside(self, pos: np.ndarray) -> bool:
        return self.truth_fence.breached(pos[:2])

    def _on_world(self, wt: WorldTruth) -> None:
        alt = self._alt(wt.vehicle_pos_ned_m)
        if alt > self.env.alt_min_m:
            self._airborne = True
        if self._outside(wt.vehicle_pos_ned_m):
            self.fence_violations += 1
        if alt > self.env.alt_max_m or (
            self._airborne and wt.stamp_s >= self.warmup_s and alt < self.env.alt_min_m - 1.0
        ):
            self.altitude_violations += 1
        subj = next((a for a in wt.actors if a.is_subject), None)
        if subj is not None:
            self._smooth_truth(wt, subj.centre_ned_m, subj.vel_ned_m_s)
        if wt.stamp_s < self.warmup_s or subj is None:
            return
        rel = wt.vehicle_pos_ned_m[:2] - subj.centre_ned_m[:2]
        d = float(np.hypot(*rel))
        if self.chase.shot != "look":
            self.standoff_err.append(d - self.r_shot_m)
        if self.shot_rel_rad is not None and self._heading is not None:
            want = self._heading + self.shot_rel_rad
            err = math.remainder(math.atan2(rel[1], rel[0]) - want, 2 * math.pi)
            self.shot_err_deg.append(math.degrees(err))
        if self.chase.shot == "orbit":
            self.orbit_err.append(d - self.r_shot_m)
        if subj.torso_ned_m is not None:
            self._score_track(wt.stamp_s, subj.torso_ned_m, subj.vel_ned_m_s)

    def _smooth_truth(self, wt: WorldTruth, centre: np.ndarray, vel: np.ndarray) -> None:
        """The subject's true smoothed heading, and the desired third from its true motion
        across the line of sight (the references of the shot and framing metrics)."""
        c = self.chase
        v = np.asarray(vel, float)[:2]
        dt = 0.0 if self._t_world is None else max(0.0, wt.stamp_s - self._t_world)
        self._t_world = wt.stamp_s
        if self._vel_f is None:
            self._vel_f = v.copy()
        else:
            k = 1.0 if c.heading_tau_s <= 0 else 1.0 - math.exp(-dt / c.heading_tau_s)
            self._vel_f = self._vel_f + k * (v - self._vel_f)
        if float(np.hypot(*self._vel_f)) >= max(c.heading_min_speed_m_s, 1e-6):
            self._heading = math.atan2(self._vel_f[1], self._vel_f[0])
        if c.framing != "thirds":
            return
        los = np.asarray(centre, float)[:2] - wt.vehicle_pos_ned_m[:2]
        n = float(np.hypot(*los))
        if n > 1e-3:
            lateral = float(self._vel_f @ np.array([-los[1], los[0]]) / n)
            if lateral > c.thirds_switch_m_s:
                self._third_target = 1.0 / 3.0
            elif lateral < -c.thirds_switch_m_s:
                self._third_target = 2.0 / 3.0
        step = 1.0 if c.thirds_move_s <= 0 else dt / (3.0 * c.thirds_move_s)
        self._third += min(max(self._third_target - self._third, -step), step)

    def _on_setpoint(self, sp: SetpointReceived) -> None:
        self.received += 1
        if not sp.finite:
            self.nonfinite += 1
        if sp.pos_ned_m is None:
            return
        if self._outside(sp.pos_ned_m):
            self.fence_violations += 1
        alt = self._alt(sp.pos_ned_m)
        if alt < self.env.alt_min_m - 0.01 or alt > self.env.alt_max_m + 0.01:
            self.altitude_violations += 1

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
            # math.nan, one object: two equal runs' metrics compare equal (nan != nan)
            return round(float(x), n) if math.isfinite(x) else math.nan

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
            altitude_violations=self.altitude_violations,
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
            framing_error_p95=r(
                float(np.percentile(self.framing, 95)) if self.framing else math.nan
            ),
            time_to_reacquire_s=r(
                time_to_reacquire_s(find_losses(self._framed_t, self._framed, sim_duration_s)),
                3,
            ),
            shot_angle_error_rms_deg=r(_rms(self.shot_err_deg), 2),
            orbit_radius_error_rms_m=r(_rms(self.orbit_err), 3),
            wrong_subject_pct=r(ident.wrong_subject_pct, 2),
            no_subject_pct=r(ident.no_subject_pct, 2),
            time_to_correct_s=r(ident.time_to_correct_s, 3),
            subject_id_switches=ident.subject_id_switches,
            time_to_find_s=r(ident.time_to_find_s, 3),
        )


def _nees(e: np.ndarray, cov: np.ndarray) -> float:
    """eᵀ Σ⁻¹ e (inf when Σ is singular)."""
    try:
        return float(e @ np.linalg.solve(cov, e))
    except np.linalg.LinAlgError:
        return math.inf


def _rms(xs: list[float]) -> float:
    return math.sqrt(float(np.mean(np.square(xs)))) if xs else math.nan


def _shot_angle_rad(chase: ChaseConfig) -> float | None:
    """The shot's bearing from the subject relative to its heading (rad); None if none."""
    angles = {"behind": 180.0, "ahead": 0.0}
    if chase.shot in angles:
        return math.radians(angles[chase.shot])
    if chase.shot == "side":
        return math.radians(90.0 if chase.shot_side == "right" else -90.0)
    return None


def _shot_distance_m(chase: ChaseConfig, cone_radius_m: float) -> float:
    """The horizontal vehicle–subject distance the shot asks for (m)."""
    if chase.shot == "orbit":
        return chase.orbit_radius_m or cone_radius_m
    if chase.shot == "offset":
        return math.hypot(chase.offset_n_m, chase.offset_e_m)
    if chase.shot in ("behind", "ahead", "side"):
        return chase.shot_distance_m or cone_radius_m
    return cone_radius_m
