"""The companion computer's pipeline, wired onto a bus (DESIGN §1).

camera → perception → localisation → tracking → supervisor/planning → link. Each stage
core is pure; the small node functions here move its inputs and outputs over the bus.
The companion knows only what arrives over MAVLink and from the camera — and what its
user gave it in files (the camera calibration, a terrain map).

Three inputs beyond the camera (docs/scenarios-faults.md):

- Terrain map (``terrain_file``): the localiser intersects bearings with it, the planner
  flies the chase altitude above the terrain under the vantage, the envelope keeps every
  setpoint ``alt_min_m`` above it.
- Beacon (the subject's phone, ``sensors/beacon``): each fix becomes an observation; it
  is gated against the subject track's prediction (χ², ``beacon_gate_prob``) or, with no
  recent track, against the last accepted fix (``beacon_speed_max_m_s``), so a glitch is
  refused; an accepted fix updates the subject's track when the camera does not see it.
- EKF resets: a vehicle position step beyond its velocity by more than
  ``position_jump_m`` is the EKF resetting onto a glitched (or recovered) GPS; the
  supervisor's held positions and the pose buffer move with the frame, the tracks to
  where the camera will next see them (a height step slides ground tracks along their
  rays: ``chasecam.tracking.frame_reset``).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.stats import chi2

from chasecam.bus import Bus, Scheduler
from chasecam.clock import Clock
from chasecam.control import Supervisor
from chasecam.geometry import PinholeCamera
from chasecam.link import MavLinkCore
from chasecam.localisation import GroundConfig, GroundLocaliser, NoObservation, PoseBuffer
from chasecam.localisation.sensors import beacon_observation
from chasecam.localisation.terrain_map import TerrainMap
from chasecam.msgs import (
    BeaconFix,
    CommandResult,
    DetectionSet,
    Event,
    Frame,
    Observation,
    ObservationSet,
    TrackSet,
    VehicleState,
)
from chasecam.msgs import topics as T
from chasecam.perception import ColourBlobDetector, Detector
from chasecam.planning import ChaseConfig, Envelope, EnvelopeConfig
from chasecam.schema import param
from chasecam.tracking import MultiTargetTracker, TrackerConfig

LINK_PERIOD_S = 0.05
TRACK_MAX_AGE_S = 5.0  # gate a beacon fix against the subject's track only this long


@dataclass(frozen=True)
class CompanionConfig:
    """The companion's own inputs: terrain map, the subject's beacon, EKF resets."""

    terrain_file: str = param(
        "",
        doc="Terrain map (.npz: height_amsl_m, origin_lat_deg, origin_lon_deg, spacing_m); "
        "'world': the simulator surveys the scenario's terrain into one first; empty: flat "
        "ground at home's height.",
    )
    terrain_sigma_m: float = param(
        0.5, unit="m", lo=0.0, hi=50.0, doc="One-sigma height error of the terrain map."
    )
    terrain_spacing_m: float = param(
        5.0, unit="m", lo=0.5, hi=100.0, doc="Grid step of a map surveyed from the world."
    )
    beacon_sysid: int = param(
        0, lo=-1, hi=255, doc="MAVLink system id of the subject's phone; 0 any other; -1 none."
    )
    beacon_h_acc_m: float = param(
        5.0, unit="m", lo=0.1, hi=1000.0, doc="Accuracy assumed for fixes that carry none."
    )
    beacon_gate_prob: float = param(
        0.999, lo=0.5, hi=0.999999, doc="χ² gate of a fix against the subject's prediction."
    )
    beacon_speed_max_m_s: float = param(
        20.0,
        unit="m/s",
        lo=0.5,
        hi=100.0,
        doc="With no recent track, a fix farther from the last good one than this speed "
        "allows (plus 3σ) is refused.",
    )
    split_merged_blobs: bool = param(
        True,
        doc="Cut a colour blob that looks like several people into one detection each "
        "(perception/blobsplit.py; look-alikes in a crowd). Off for a subject wearing a "
        "marker on the shirt: the marker's hole makes the splitter cut the subject itself "
        "(run, seed 1, 40 s: the column rule fired on 125 of 994 blobs, the notch rule on 106).",
    )
    position_jump_m: float = param(
        5.0,
        unit="m",
        lo=0.5,
        hi=1000.0,
        doc="A vehicle position step this far beyond its velocity is an EKF reset.",
    )


class Companion:
    """Everything that runs on the companion computer.

    Parameters
    ----------
    bus, clock : Bus, Clock
        The pipeline's bus and time source.
    camera : PinholeCamera
        The calibrated camera model (intrinsics and distortion).
    chase, envelope, ground, tracker : configs
        Stage configurations.
    detector : Detector, optional
        Defaults to the red colour-blob detector.
    config : CompanionConfig, optional
        Terrain map, beacon and reset handling; ``terrain_file`` must be a real path here
        (the simulator resolves ``world`` before).
    """

    def __init__(
        self,
        bus: Bus,
        clock: Clock,
        camera: PinholeCamera,
        chase: ChaseConfig,
        envelope: EnvelopeConfig,
        ground: GroundConfig,
        tracker: TrackerConfig,
        detector: Detector | None = None,
        config: CompanionConfig | None = None,
    ) -> None:
        self.bus = bus
        self.clock = clock
        self.cfg = cfg = config or CompanionConfig()
        self.scheduler = Scheduler()
        self.link = MavLinkCore(
            bus, clock, beacon_sysid=cfg.beacon_sysid, beacon_h_acc_m=cfg.beacon_h_acc_m
        )
        self.poses = PoseBuffer()
        self.detector: Detector = detector or ColourBlobDetector(
            split_merged=cfg.split_merged_blobs
        )
        self.terrain_map: TerrainMap | None = None
        if cfg.terrain_file:
            self.terrain_map = TerrainMap.load(Path(cfg.terrain_file))
            self.localiser = GroundLocaliser(
                camera, ground, self.terrain_map.terrain(cfg.terrain_sigma_m)
            )
            ground_fn = self.terrain_map.height_at
        else:
            self.localiser = GroundLocaliser(camera, ground)
            ground_fn = None
        self.tracker = MultiTargetTracker(tracker)
        self.supervisor = Supervisor(chase, Envelope(envelope, ground_fn), ground_fn)
        self._prev_vehicle: VehicleState | None = None
        self.position_resets: list[tuple[float, np.ndarray]] = []
        self._beacon_d2 = float(chi2.ppf(cfg.beacon_gate_prob, 3))
        self._beacon_pending: list[Observation] = []
        self._beacon_last: Observation | None = None
        self.beacon_accepted = 0
        self.beacon_rejected = 0
        self.beacon_fused = 0
        self.pipeline_ms: list[float] = []
        self.events: list[Event] = []
        bus.subscribe(T.VEHICLE_STATE, self._on_vehicle)
        bus.subscribe(T.GIMBAL_STATE, self.poses.add_gimbal)
        bus.subscribe(T.FRAME, self._on_frame)
        bus.subscribe(T.TRACKS, lambda ts: self.supervisor.on_tracks(ts, clock.now_s()))
        bus.subscribe(T.COMMAND_RESULT, self._on_command_result)
        bus.subscribe(T.EVENT, self.events.append)
        bus.subscribe(T.BEACON, self._on_beacon)
        self.scheduler.every(LINK_PERIOD_S, self.link.tick, name="link")
        self.scheduler.every(1.0 / chase.setpoint_hz, self._control, name="control")

    def _on_vehicle(self, s: VehicleState) -> None:
        if self.terrain_map is not None and not self.terrain_map.has_home and self.link.home:
            self.terrain_map.set_home(*self.link.home)
        self._check_reset(s)
        self.poses.add_vehicle(s)
        self.supervisor.on_vehicle(s, self.clock.now_s())

    def _check_reset(self, s: VehicleState) -> None:
        """Detect an EKF position reset: a step the reported velocity does not explain."""
        prev = self._prev_vehicle
        if prev is not None and s.pos_stamp_s == prev.pos_stamp_s:
            return
        self._prev_vehicle = s
        if prev is None:
            return
        dt = s.pos_stamp_s - prev.pos_stamp_s
        if not 0.0 < dt <= 0.5:  # after a radio gap the motion is unknown
            return
        jump = s.pos_ned_m - (prev.pos_ned_m + 0.5 * (prev.vel_ned_m_s + s.vel_ned_m_s) * dt)
        if math.hypot(jump[0], jump[1]) <= self.cfg.position_jump_m:
            return
        before = s.pos_ned_m - jump  # where the old frame had the vehicle at this sample
        self.poses.shift(jump)
        self.tracker.shift(jump, before, s.vel_ned_m_s)
        self.supervisor.shift(jump, before, s.vel_ned_m_s)
        self.position_resets.append((s.stamp_s, jump.copy()))
        self.bus.publish(
            T.EVENT,
            Event(
                s.stamp_s,
                "position_reset",
                f"vehicle position jumped {math.hypot(jump[0], jump[1]):.1f} m (EKF reset): "
                "tracks moved with it",
                "warning",
            ),
        )

    def _on_beacon(self, fix: BeaconFix) -> None:
        home = self.link.home
        if home is None:
            return
        o = beacon_observation(fix, home)
        if isinstance(o, NoObservation):
            self.beacon_rejected += 1
            self.bus.publish(T.EVENT, Event(fix.stamp_s, "beacon_rejected", o.reason, "warning"))
            return
        why = self._beacon_gate(o)
        if why:
            self.beacon_rejected += 1
            self.bus.publish(T.EVENT, Event(fix.stamp_s, "beacon_rejected", why, "warning"))
            return
        self.beacon_accepted += 1
        checked = self._beacon_last is not None or self.supervisor.subject is not None
        self._beacon_last = o
        self._beacon_pending.append(o)
        if checked:  # the very first fix, checked against nothing, is not flown to
            self.supervisor.on_beacon_fix(o.pos_ned_m, self.clock.now_s())

    def _beacon_gate(self, o: Observation) -> str:
        """Why the fix ``o`` is refused ('' if accepted)."""
        trk = self.supervisor.subject
        if trk is not None and o.stamp_s - trk.stamp_s <= TRACK_MAX_AGE_S:
            dt = max(0.0, o.stamp_s - trk.stamp_s)
            P = trk.cov
            cov = P[:3, :3] + dt * (P[:3, 3:] + P[3:, :3]) + dt * dt * P[3:, 3:]
            e = o.pos_ned_m - (trk.pos_ned_m + dt * trk.vel_ned_m_s)
            d2 = float(e @ np.linalg.solve(cov + o.cov_ned_m2, e))
            if d2 > self._beacon_d2:
                return (
                    f"beacon fix {np.linalg.norm(e[:2]):.0f} m from the subject's track "
                    f"(d² {d2:.0f} > {self._beacon_d2:.1f})"
                )
            return ""
        last = self._beacon_last
        if last is not None:
            dt = max(0.0, o.stamp_s - last.stamp_s)
            d = float(np.hypot(*(o.pos_ned_m[:2] - last.pos_ned_m[:2])))
            sig = math.sqrt(o.cov_ned_m2[0, 0] + last.cov_ned_m2[0, 0])
            if d > self.cfg.beacon_speed_max_m_s * dt + 3.0 * sig:
                return f"beacon fix jumped {d:.0f} m in {dt:.1f} s"
        return ""

    def _on_command_result(self, r: CommandResult) -> None:
        self.supervisor.on_command_result(r)
        if not r.accepted:
            self.bus.publish(T.EVENT, Event(r.stamp_s, "command", f"{r.kind}: {r.text}", "warning"))

    def _on_frame(self, frame: Frame) -> None:
        t0 = time.perf_counter()  # wall time only measures the pipeline's cost
        dets: DetectionSet = self.detector.detect(frame)
        self.bus.publish(T.DETECTIONS, dets)
        pose = self.poses.at(frame.stamp_s)
        if pose is None:
            obs = ObservationSet(frame.stamp_s, (), ("no pose yet",) if dets.detections else ())
        else:
            good, bad = self.localiser.localise(dets.detections, pose)
            obs = ObservationSet(frame.stamp_s, tuple(good), tuple(b.reason for b in bad))
        beacon = self._beacon_for_tracker(obs)
        if beacon:
            obs = ObservationSet(obs.stamp_s, obs.observations + tuple(beacon), obs.rejected)
        self.bus.publish(T.OBSERVATIONS, obs)
        tracks: TrackSet = self.tracker.step(obs)
        if beacon:
            subj = tracks.subject()
            if subj is not None and subj.status == "confirmed":
                self.beacon_fused += 1
                self.supervisor.on_beacon(self.clock.now_s())
        self.bus.publish(T.TRACKS, tracks)
        self.pipeline_ms.append((time.perf_counter() - t0) * 1e3)

    def _beacon_for_tracker(self, obs: ObservationSet) -> list[Observation]:
        """Accepted beacon fixes to fuse now: only while the camera does not see anything
        (vision is the better measurement; the fix is the subject's identity)."""
        if not self._beacon_pending:
            return []
        pending, self._beacon_pending = self._beacon_pending, []
        if obs.observations:
            return []
        return [
            Observation(obs.stamp_s, o.pos_ned_m, o.cov_ned_m2, o.source)
            for o in pending[-1:]
            if obs.stamp_s - o.stamp_s < 2.0
        ]

    def select_subject(
        self, track_id: int | None = None, pixel_xy: tuple[float, float] | None = None
    ) -> int | None:
        """The operator chooses the subject by track id or by a pixel of the last frame.

        Returns the chosen track id, or None (the reason goes out as an Event).
        """
        chosen, text = self.tracker.select_subject(track_id, pixel_xy)
        self.bus.publish(
            T.EVENT,
            Event(
                self.clock.now_s(), "operator", text, "info" if chosen is not None else "warning"
            ),
        )
        return chosen

    def _control(self, now_s: float) -> None:
        for msg in self.supervisor.tick(now_s):
            topic = {
                "Setpoint": T.SETPOINT,
                "GimbalCommand": T.GIMBAL_COMMAND,
                "CommandRequest": T.COMMAND_REQUEST,
                "SupervisorState": T.SUPERVISOR,
                "Event": T.EVENT,
            }[type(msg).__name__]
            self.bus.publish(topic, msg)  # type: ignore[arg-type]
