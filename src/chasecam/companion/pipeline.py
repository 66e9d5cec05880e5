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
  Every fix is also tested against every track by the identity witness
  (:mod:`chasecam.tracking.witness`, ``companion.phone.witness``), which switches the
  subject to the track the phone supports, with hysteresis, said out loud. In the
  ``fused`` mode every fix enters the subject's track, also while the camera sees it,
  corrected for the phone's offset and latency (learnt while the camera sees the
  subject) and gated (:mod:`chasecam.tracking.beacon_fusion`).
- EKF resets: a vehicle position step beyond its velocity by more than
  ``position_jump_m`` is the EKF resetting onto a glitched (or recovered) GPS; the
  supervisor's held positions and the pose buffer move with the frame, the tracks to
  where the camera will next see them (a height step slides ground tracks along their
  rays: ``chasecam.tracking.frame_reset``).
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from chasecam.bus import Bus, Scheduler
from chasecam.clock import Clock
from chasecam.companion.config import CompanionConfig, DeploymentConfig
from chasecam.control import Supervisor
from chasecam.control.follow_modes import BeaconFollow, FcFollow
from chasecam.fleet import FleetLink
from chasecam.geometry import PinholeCamera
from chasecam.link import MavLinkCore
from chasecam.localisation import GroundLocaliser, NoObservation, PoseBuffer, peer_triangulate
from chasecam.localisation.beacon_gate import BeaconGate
from chasecam.localisation.pose_buffer import CameraPose
from chasecam.localisation.reset_detect import ResetDetector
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
    SupervisorState,
    TrackSet,
    VehicleState,
)
from chasecam.msgs import topics as T
from chasecam.msgs.fleet import PeerState
from chasecam.perception import ColourBlobDetector, Detector
from chasecam.perception.registry import make_detector
from chasecam.planning import ChaseConfig, Envelope
from chasecam.planning.separation import Separation, SeparationConfig
from chasecam.schema import ConfigError
from chasecam.tracking import MultiTargetTracker
from chasecam.tracking.beacon_fusion import BeaconFuser
from chasecam.tracking.phone import ArrivalAges
from chasecam.tracking.projection import projector
from chasecam.tracking.witness import PhoneWitness

LINK_PERIOD_S = 0.05


def matched_chase(config: DeploymentConfig) -> ChaseConfig:
    """The chase config, with a fixed camera's cone elevation set to its boresight's
    depression (the subject is then framed where the camera looks)."""
    chase, mount = config.chase, config.mount
    if mount.kind != "fixed":
        return chase
    elev = min(80.0, max(10.0, -mount.pitch_deg))
    return dataclasses.replace(chase, elevation_deg=elev)


def make_companion_detector(cfg: CompanionConfig, camera: PinholeCamera) -> Detector:
    """The configured detector (``default``: red blobs with merged-blob splitting)."""
    if cfg.detector == "default":
        return ColourBlobDetector(split_merged=cfg.split_merged_blobs)
    return make_detector(
        cfg.detector,
        hfov_deg=math.degrees(2.0 * math.atan(camera.width_px / (2.0 * camera.fx_px))),
        width_px=camera.width_px,
        height_px=camera.height_px,
        marker_ids=list(cfg.marker_ids),
        marker_size_m=cfg.marker_size_m,
    )


def _ray_ab(camera: PinholeCamera, u_frac: float, v_frac: float) -> tuple[float, float]:
    """The camera ray (a, b, 1) through the image point at (u, v) fractions of the image
    (distortion removed): where the supervisor's framing puts the subject."""
    r = camera.pixel_to_ray(np.array([[u_frac * camera.width_px, v_frac * camera.height_px]]))[0]
    return float(r[0] / r[2]), float(r[1] / r[2])


class Companion:
    """Everything that runs on the companion computer.

    Parameters
    ----------
    bus, clock : Bus, Clock
        The pipeline's bus and time source.
    camera : PinholeCamera
        The calibrated camera model (intrinsics and distortion).
    config : DeploymentConfig
        Every section: link, mount, consent, the stages' configs and the companion's own
        (terrain map, beacon, reset handling, detector); ``companion.terrain_file`` must
        be a real path here (the simulator resolves ``world`` before).
    detector : Detector, optional
        Overrides ``config.companion.detector``.
    signing_key : bytes, optional
        MAVLink2 signing key (the live runner reads it from the configured file).
    fleet_open : callable, optional
        Opens the fleet's session (a lockstep simulation's in-process hub); default Zenoh.
    """

    def __init__(
        self,
        bus: Bus,
        clock: Clock,
        camera: PinholeCamera,
        config: DeploymentConfig,
        detector: Detector | None = None,
        signing_key: bytes | None = None,
        fleet_open: Callable[[Any], Any] | None = None,
    ) -> None:
        self.bus = bus
        self.clock = clock
        self.config = config
        self.cfg = cfg = config.companion
        if cfg.mode not in ("vision", "beacon", "fc-follow", "fused"):
            raise ConfigError(
                f"companion.mode {cfg.mode!r} is not built yet (issue #16); use vision or fused"
            )
        if cfg.mode in ("beacon", "fc-follow") and cfg.beacon_sysid < 0:
            raise ConfigError(
                f"companion.mode {cfg.mode} follows the subject's phone, but "
                "companion.beacon_sysid is -1 (no phone): set it to the phone's system id "
                "(0: any other system)"
            )
        ground, tracker, mount = config.ground, config.tracker, config.mount
        chase = matched_chase(config)
        conn = config.connection
        self.scheduler = Scheduler()
        self.link = MavLinkCore(
            bus,
            clock,
            target_sysid=conn.vehicle_sysid,
            beacon_sysid=cfg.beacon_sysid,
            beacon_h_acc_m=cfg.beacon_h_acc_m,
            timesync=conn.timesync,
            allowed=config.consent.commands(),
            signing_key=signing_key,
        )
        self.link.gimbal_protocol = "none" if mount.kind == "fixed" else mount.gimbal_protocol
        fixed = None
        if mount.kind == "fixed":
            fixed = tuple(math.radians(a) for a in (mount.roll_deg, mount.pitch_deg, mount.yaw_deg))
        self.poses = PoseBuffer(fixed, np.asarray(mount.lever_arm_frd_m, float))  # type: ignore[arg-type]
        self.detector: Detector = detector or make_companion_detector(cfg, camera)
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
        self.tracker.subject.image_centre_px = (camera.width_px / 2, camera.height_px / 2)
        self.supervisor = Supervisor(
            chase, Envelope(config.envelope, ground_fn), ground_fn, config.consent
        )
        self.supervisor.camera_watch = cfg.mode == "vision"
        self.supervisor.camera_ray = lambda u, v: _ray_ab(camera, u, v)
        self.link.fence.enabled = config.envelope.fc_fence != "ignore"
        self.supervisor.envelope.fc_expected = self.link.fence.enabled
        bus.subscribe(T.FC_FENCE, self.supervisor.envelope.set_fc_fence)
        if cfg.mode == "beacon":
            self.supervisor.follow_mode = BeaconFollow(chase, ground_fn)
        elif cfg.mode == "fc-follow":
            self.supervisor.follow_mode = FcFollow(
                chase, config.consent.mode_changes, cfg.beacon_sysid, ground_fn
            )
        self.reset_detector = ResetDetector(cfg.position_jump_m)
        self.position_resets: list[tuple[float, np.ndarray]] = []
        self.beacon_gate = BeaconGate(cfg.beacon_gate_prob, cfg.beacon_speed_max_m_s)
        self._beacon_checked = False  # whether any fix was accepted before
        self._beacon_pending: list[Observation] = []
        self.witness = (
            PhoneWitness(cfg.phone, cfg.beacon_speed_max_m_s) if cfg.phone.witness else None
        )
        self.fuser = BeaconFuser(cfg.phone) if cfg.mode == "fused" else None
        self._arrival = ArrivalAges()
        self._fuse_pending: list[tuple[Observation, float]] = []  # (fix, extra age s)
        self._subject_vision_s = -math.inf  # when the camera last updated the subject's track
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
        if conn.statustext:
            bus.subscribe(T.SUPERVISOR, self._say)
        self.scheduler.every(LINK_PERIOD_S, self.link.tick, name="link")
        self.fleet: FleetLink | None = None
        self._peer_subjects: dict[str, PeerState] = {}
        self.peer_fused = 0
        self.triangulated = 0
        self.camera = camera
        if config.fleet.enabled:
            name = config.fleet.vehicle or f"sys{conn.vehicle_sysid or 1}"
            # In lockstep (``fleet_open`` given) the fleet's clock is the simulated one.
            self.fleet = FleetLink(
                bus,
                clock,
                config.fleet,
                name,
                lambda: self.link.home,
                epoch_fn=clock.now_s if fleet_open else time.time,
                open_session=fleet_open,
            )
            bus.subscribe(T.FLEET_PEER, self._on_peer)
            self.separation = Separation(
                SeparationConfig(
                    min_separation_m=config.fleet.min_separation_m,
                    stale_s=config.fleet.stale_s,
                    spread_deg=config.fleet.spread_deg,
                ),
                name,
            )
            bus.subscribe(T.FLEET_PEER, self.separation.on_peer)
            self.supervisor.keep_apart = self.separation
            self.scheduler.every(LINK_PERIOD_S, self.fleet.tick, name="fleet")
        self.scheduler.every(1.0 / chase.setpoint_hz, self._control, name="control")

    def _say(self, st: SupervisorState) -> None:
        """Every state change to the ground station: 'chasecam: following track 3'."""
        sev = (
            "warning"
            if st.state in ("YIELD", "LOST", "CAMERA_LOST", "WAIT_LINK", "ENDED")
            else "info"
        )
        self.link.send_statustext(f"chasecam: {st.reason}", sev)

    def _on_vehicle(self, s: VehicleState) -> None:
        if self.terrain_map is not None and not self.terrain_map.has_home and self.link.home:
            self.terrain_map.set_home(*self.link.home)
        if self.supervisor.envelope.home is None and self.link.home:
            self.supervisor.envelope.set_home(*self.link.home)
        self._check_reset(s)
        self.poses.add_vehicle(s)
        self.supervisor.on_vehicle(s, self.clock.now_s())

    def _check_reset(self, s: VehicleState) -> None:
        """Move the pose buffer, tracks and supervisor with an EKF position reset."""
        jump = self.reset_detector.step(s)
        if jump is None:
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
            self._refuse(fix.stamp_s, o.reason)
            return
        extra = self._arrival.extra_s(fix.stamp_s, fix.device_time_s)
        glitch = self._witness(fix, o, extra)
        if self.fuser is not None and self.supervisor.subject is not None:
            if glitch:  # fits no track and jumped
                self._refuse(fix.stamp_s, glitch)
                return
            # the subject's track takes it at the next frame, through the fuser's gate
            self.beacon_accepted += 1
            self._beacon_checked = True
            self._fuse_pending.append((o, extra))
            self.beacon_gate.last = o
            self.supervisor.on_beacon_fix(o.pos_ned_m, self.clock.now_s())
            return
        fm = self.supervisor.follow_mode
        if fm is not None:  # the follow-me baselines take every fix, as AP_Follow does
            vel = None if fix.vel_ned_m_s is None else np.asarray(fix.vel_ned_m_s, float)
            fm.on_fix(o.pos_ned_m, vel, fix.heading_rad, self.clock.now_s())
        why = self.beacon_gate.check(o, self.supervisor.subject)
        if why:
            self._refuse(fix.stamp_s, why)
            return
        self.beacon_accepted += 1
        checked = self._beacon_checked or self.supervisor.subject is not None
        self._beacon_checked = True
        self._beacon_pending.append(o)
        if checked:  # the very first fix, checked against nothing, is not flown to
            self.supervisor.on_beacon_fix(o.pos_ned_m, self.clock.now_s())

    def _on_peer(self, p: PeerState) -> None:
        if p.subject is not None and p.sees_subject:
            self._peer_subjects[p.vehicle] = p
        else:
            self._peer_subjects.pop(p.vehicle, None)

    def _triangulate_with_peers(self, obs: ObservationSet, pose: CameraPose) -> ObservationSet:
        """Replace the subject's ground observation by its triangulation with the
        freshest peer's bearing (localisation/peer_triangulate.py), when one meets ours."""
        sights = [p.sighting for p in self._peer_subjects.values() if p.sighting is not None]
        if not sights or not obs.observations:
            return obs
        peer = max(sights, key=lambda s: s.stamp_s)
        T_ = self.tracker.tracks
        sid = self.tracker.subject.subject_id
        rows = np.flatnonzero(T_.ids == sid) if sid is not None else []
        if len(rows):
            vel, vel_cov = T_.x[rows[0], 3:], T_.P[rows[0], 3:, 3:]
        else:  # no subject track yet: a walker's or rider's speed, unknown direction
            vel, vel_cov = np.zeros(3), np.diag([9.0, 9.0, 0.25])
        hit = peer_triangulate.with_peer(obs.observations, pose, self.camera, peer, vel, vel_cov)
        if hit is None:
            return obs
        i, tri = hit
        self.triangulated += 1
        new = obs.observations[:i] + (tri,) + obs.observations[i + 1 :]
        return ObservationSet(obs.stamp_s, new, obs.rejected)

    def _share_sighting(self, obs: ObservationSet, pose: CameraPose | None) -> None:
        """Hand the fleet link this camera's bearing to the subject, if it saw it now."""
        if self.fleet is None:
            return
        self.fleet.sighting = None
        T_ = self.tracker.tracks
        sid = self.tracker.subject.subject_id
        if pose is None or sid is None:
            return
        rows = np.flatnonzero((T_.ids == sid) & T_.updated)
        if not len(rows):
            return
        box = T_.det_box_px[rows[0]]
        for o in obs.observations:
            d = o.detection
            if d is not None and np.allclose(d.box_xywh_px, box):
                self.fleet.sighting = peer_triangulate.sighting(pose, d, self.camera)
                return

    def _peers_for_tracker(self, obs: ObservationSet) -> list[Observation]:
        """A fleet peer's estimate of the subject, while this camera sees nothing: the
        peer's track predicted to this frame's time (constant velocity), its position
        covariance grown by the prediction. Only fresh ones (``fleet.stale_s``)."""
        if obs.observations or not self._peer_subjects or self.fleet is None:
            return []
        out = []
        for name, p in list(self._peer_subjects.items()):
            tr = p.subject
            dt = obs.stamp_s - tr.stamp_s  # type: ignore[union-attr]
            if not 0.0 <= dt <= self.fleet.cfg.stale_s:
                self._peer_subjects.pop(name, None)
                continue
            F = np.eye(6)
            F[:3, 3:] = dt * np.eye(3)
            x, P = F @ tr.state, F @ tr.cov @ F.T  # type: ignore[union-attr]
            out.append(
                Observation(obs.stamp_s, x[:3], 0.5 * (P[:3, :3] + P[:3, :3].T), f"peer:{name}")
            )
        return out[:1]

    def _refuse(self, stamp_s: float, why: str) -> None:
        self.beacon_rejected += 1
        self.bus.publish(T.EVENT, Event(stamp_s, "beacon_rejected", why, "warning"))

    def _witness(self, fix: BeaconFix, o: Observation, extra_s: float) -> str:
        """The phone as identity witness (:mod:`chasecam.tracking.witness`): test the fix
        against every track, switch the subject when the phone says so (announced by the
        keeper: Event 'subject' and STATUSTEXT).
        Returns why the fix is a glitch ('' if it is not)."""
        if self.witness is None:
            return ""
        tab, keeper = self.tracker.tracks, self.tracker.subject
        t_tracks = self.tracker.t_s if self.tracker.t_s is not None else fix.stamp_s
        v = self.witness.on_fix(
            fix.stamp_s,
            o.pos_ned_m[:2],
            fix.h_acc_m,
            (tab.ids, tab.x, tab.P, tab.confirmed, t_tracks),
            keeper.subject_id,
            keeper.chosen_by,
            extra_s,
            None if fix.vel_ned_m_s is None else np.asarray(fix.vel_ned_m_s[:2], float),
        )
        if not v.accepted:
            return v.reason
        keeper.heard_phone(fix.stamp_s)  # the phone speaks: a lost subject waits for it
        if v.switch_to is not None:  # said out loud with the next tracks (_say_subject)
            keeper.switch_to(v.switch_to, "phone", v.text)
        return ""

    def _on_command_result(self, r: CommandResult) -> None:
        self.supervisor.on_command_result(r)
        if not r.accepted:
            self.bus.publish(T.EVENT, Event(r.stamp_s, "command", f"{r.kind}: {r.text}", "warning"))

    def _on_frame(self, frame: Frame) -> None:
        t0 = time.perf_counter()  # wall time only measures the pipeline's cost
        self.supervisor.on_frame(self.clock.now_s())
        rtt = self.link.link_rtt_s
        self.supervisor.output_delay_s = 0.5 * rtt if rtt is not None else 0.0
        dets: DetectionSet = self.detector.detect(frame)
        self.bus.publish(T.DETECTIONS, dets)
        pose = self.poses.at(frame.stamp_s)
        if pose is None:
            obs = ObservationSet(frame.stamp_s, (), ("no pose yet",) if dets.detections else ())
        else:
            good, bad = self.localiser.localise(dets.detections, pose)
            obs = ObservationSet(frame.stamp_s, tuple(good), tuple(b.reason for b in bad))
            if self._peer_subjects:
                obs = self._triangulate_with_peers(obs, pose)
        beacon = self._beacon_for_tracker(obs)
        peers = self._peers_for_tracker(obs) if not beacon else []
        if peers:
            self.peer_fused += 1
            obs = ObservationSet(obs.stamp_s, obs.observations + tuple(peers), obs.rejected)
        if beacon:
            obs = ObservationSet(obs.stamp_s, obs.observations + tuple(beacon), obs.rejected)
        self.bus.publish(T.OBSERVATIONS, obs)
        tracks: TrackSet = self.tracker.step(obs)
        if self.fuser is not None:
            tracks = self._fuse_beacon(tracks)
        self._share_sighting(obs, pose)
        if beacon:
            subj = tracks.subject()
            if subj is not None and subj.status == "confirmed":
                self.beacon_fused += 1
                self.supervisor.on_beacon(self.clock.now_s())
        self._say_subject(tracks)
        self.bus.publish(T.TRACKS, tracks)
        self.pipeline_ms.append((time.perf_counter() - t0) * 1e3)

    def _say_subject(self, tracks: TrackSet) -> None:
        """Who the subject is and why, out loud (Event, STATUSTEXT); the supervisor gets
        the choice's reason and any ambiguous candidates (it frames their group)."""
        keeper = self.tracker.subject
        for t, tid, _by, why in keeper.take_announcements():
            text = why if tid is None else f"following track {tid} ({why})"
            self.bus.publish(T.EVENT, Event(t, "subject", text, "info" if tid else "warning"))
            if self.config.connection.statustext:
                self.link.send_statustext(f"chasecam: {text}", "info" if tid else "warning")
        policy = keeper.chosen_by.startswith("policy:")
        self.supervisor.subject_why = keeper.reason if policy else ""
        amb = set(keeper.ambiguous)
        self.supervisor.candidates = tuple(t for t in tracks.tracks if t.track_id in amb)

    def _beacon_for_tracker(self, obs: ObservationSet) -> list[Observation]:
        """Accepted beacon fixes to fuse now: only while the camera does not see anything
        (vision is the better measurement; the fix is the subject's identity)."""
        if not self._beacon_pending or self.fuser is not None:
            self._beacon_pending = []
            return []
        pending, self._beacon_pending = self._beacon_pending, []
        if obs.observations:
            return []
        return [
            Observation(obs.stamp_s, o.pos_ned_m, o.cov_ned_m2, o.source)
            for o in pending[-1:]
            if obs.stamp_s - o.stamp_s < 2.0
        ]

    def _fuse_beacon(self, tracks: TrackSet) -> TrackSet:
        """Fused mode: the pending fixes enter the subject's track (corrected for the
        phone's offset and latency, :mod:`chasecam.tracking.beacon_fusion`), also while the
        camera sees it. Returns the tracks as they are after."""
        pending, self._fuse_pending = self._fuse_pending, []
        fuser, tab = self.fuser, self.tracker.tracks
        sid = self.tracker.subject.subject_id
        rows = np.flatnonzero(tab.ids == sid) if sid is not None else []
        if fuser is None or sid is None or not len(rows):
            return tracks
        r = int(rows[0])
        if fuser.track_id != sid:  # a new subject: the phone's error as it looked on it
            fuser.start(sid, self.witness.filter_of(sid) if self.witness else None)
            self._subject_vision_s = -math.inf
        if tab.updated[r]:  # by the camera (no fix has entered this step yet)
            self._subject_vision_s = tracks.stamp_s
        fused = False
        recent = tracks.stamp_s - self._subject_vision_s <= self.cfg.phone.vision_recent_s
        for o, extra in pending:
            ff = fuser.fix(
                tracks.stamp_s,
                o.pos_ned_m,
                o.cov_ned_m2,
                o.stamp_s,
                extra,
                tab.x[r],
                tab.P[r],
                recent,
            )
            if ff.z_m is None or ff.R_m2 is None:
                self._refuse(o.stamp_s, ff.reason)
                continue
            if self.tracker.observe(sid, ff.z_m, ff.R_m2, ff.floor_m2):
                fused = True
                self.beacon_fused += 1
        if not fused:
            return tracks
        self.supervisor.on_beacon(self.clock.now_s())
        return self.tracker.track_set()

    def select_subject(
        self,
        track_id: int | None = None,
        pixel_xy: tuple[float, float] | None = None,
        box_xywh_px: tuple[float, float, float, float] | None = None,
    ) -> int | None:
        """The operator chooses the subject by track id, or by a tap or a box on the last
        frame (the tracks projected through the camera's pose at that frame).

        Returns the chosen track id, or None (the reason goes out as an Event).
        """
        t = self.tracker.t_s
        pose = self.poses.at(t) if t is not None else None
        project = projector(self.localiser.camera, pose) if pose is not None else None
        chosen, text = self.tracker.select_subject(track_id, pixel_xy, box_xywh_px, project)
        self.bus.publish(
            T.EVENT,
            Event(
                self.clock.now_s(), "operator", text, "info" if chosen is not None else "warning"
            ),
        )
        return chosen

    def _control(self, now_s: float) -> None:
        self.supervisor.fc_shaping = self.link.fc_params.shaping()
        self.publish(self.supervisor.tick(now_s))

    def publish(self, msgs: list) -> None:  # type: ignore[type-arg]
        """Publish the supervisor's outputs, each on its topic."""
        for msg in msgs:
            topic = {
                "Setpoint": T.SETPOINT,
                "GimbalCommand": T.GIMBAL_COMMAND,
                "CommandRequest": T.COMMAND_REQUEST,
                "SupervisorState": T.SUPERVISOR,
                "Event": T.EVENT,
            }[type(msg).__name__]
            self.bus.publish(topic, msg)  # type: ignore[arg-type]
