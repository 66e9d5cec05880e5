"""The companion computer's pipeline, wired onto a bus (DESIGN §1).

camera → perception → localisation → tracking → supervisor/planning → link. Each stage
core is pure; the small node functions here move its inputs and outputs over the bus.
The companion knows only what arrives over MAVLink and from the camera.
"""

from __future__ import annotations

import time

from chasecam.bus import Bus, Scheduler
from chasecam.clock import Clock
from chasecam.control import Supervisor
from chasecam.geometry import PinholeCamera
from chasecam.link import MavLinkCore
from chasecam.localisation import GroundConfig, GroundLocaliser, PoseBuffer
from chasecam.msgs import (
    CommandResult,
    DetectionSet,
    Event,
    Frame,
    ObservationSet,
    TrackSet,
    VehicleState,
)
from chasecam.msgs import topics as T
from chasecam.perception import ColourBlobDetector, Detector
from chasecam.planning import ChaseConfig, Envelope, EnvelopeConfig
from chasecam.tracking import MultiTargetTracker, TrackerConfig

LINK_PERIOD_S = 0.05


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
    ) -> None:
        self.bus = bus
        self.clock = clock
        self.scheduler = Scheduler()
        self.link = MavLinkCore(bus, clock)
        self.poses = PoseBuffer()
        self.detector: Detector = detector or ColourBlobDetector()
        self.localiser = GroundLocaliser(camera, ground)
        self.tracker = MultiTargetTracker(tracker)
        self.supervisor = Supervisor(chase, Envelope(envelope))
        self.pipeline_ms: list[float] = []
        self.events: list[Event] = []
        bus.subscribe(T.VEHICLE_STATE, self._on_vehicle)
        bus.subscribe(T.GIMBAL_STATE, self.poses.add_gimbal)
        bus.subscribe(T.FRAME, self._on_frame)
        bus.subscribe(T.TRACKS, lambda ts: self.supervisor.on_tracks(ts, clock.now_s()))
        bus.subscribe(T.COMMAND_RESULT, self._on_command_result)
        bus.subscribe(T.EVENT, self.events.append)
        self.scheduler.every(LINK_PERIOD_S, self.link.tick, name="link")
        self.scheduler.every(1.0 / chase.setpoint_hz, self._control, name="control")

    def _on_vehicle(self, s: VehicleState) -> None:
        self.poses.add_vehicle(s)
        self.supervisor.on_vehicle(s, self.clock.now_s())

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
        self.bus.publish(T.OBSERVATIONS, obs)
        tracks: TrackSet = self.tracker.step(obs)
        self.bus.publish(T.TRACKS, tracks)
        self.pipeline_ms.append((time.perf_counter() - t0) * 1e3)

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
