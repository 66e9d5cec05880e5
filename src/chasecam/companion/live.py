"""The live runner behind ``chasecam fly``: the pipeline on a real drone, in real time.

One loop on the main thread moves bytes between the flight controller's transport and
the link, hands each new camera frame (from the grabber thread: the newest, with its
capture time) to the pipeline, and runs the periodic tasks on the :class:`RealClock`.
The control task is pulled forward to the frame just processed, so a setpoint leaves
within the frame's processing time of its capture, not up to a control period later.

Stopping (:meth:`LiveRunner.stop`, on SIGINT/SIGTERM): chasecam stops commanding at
once; if it was flying the vehicle it sends one last target — hold where you are —
and leaves the vehicle in its current mode. A process that dies without that leaves
the vehicle to its guided timeout: our targets carry a velocity, so they expire, and only
a share of it (``chase.feedforward_share``; the rest is a position lead), so the vehicle
runs on past the last target by that share of the subject's speed × GUID_TIMEOUT.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from chasecam.bus import Bus
from chasecam.clock import RealClock
from chasecam.companion.config import DeploymentConfig
from chasecam.companion.operator import CommandQueue, Operator
from chasecam.companion.pipeline import Companion
from chasecam.companion.settings import as_data
from chasecam.geometry import PinholeCamera
from chasecam.geometry.camera_io import load_camera
from chasecam.link.transport import Transport, load_signing_key, parse_connection
from chasecam.msgs import Event, Setpoint, SupervisorState
from chasecam.msgs import topics as T
from chasecam.perception.grabber import CameraNode, Grabber
from chasecam.perception.sources import open_source

if TYPE_CHECKING:
    from chasecam.record import Recorder, RecordOptions

log = logging.getLogger("chasecam")
POLL_S = 0.002
FRAME_WAIT_PERIODS = 1.5  # control due between frames waits this many frame periods at most
GUIDED = 4
_ENGAGED = ("ACQUIRE", "FOLLOW", "LOST", "NAV_HOLD", "CAMERA_LOST", "TAKEOFF")


def camera_model(config: DeploymentConfig) -> PinholeCamera:
    """The lens from the calibration file, else an ideal one from the field of view."""
    c = config.camera
    if c.calibration_file:
        return load_camera(c.calibration_file)
    return PinholeCamera.from_hfov(c.width_px, c.height_px, c.hfov_deg)


class LiveRunner:
    """The companion wired to a transport, a camera and the real clock.

    Parameters
    ----------
    config : DeploymentConfig
        The effective deployment config.
    """

    def __init__(self, config: DeploymentConfig) -> None:
        self.config = config
        self.clock = RealClock()
        self.bus = Bus()
        key = None
        if config.connection.signing_key_file:
            key = load_signing_key(config.connection.signing_key_file)
        self.camera = camera_model(config)
        self.companion = Companion(self.bus, self.clock, self.camera, config, signing_key=key)
        ep = parse_connection(config.connection.url, config.connection.baud)
        self.transport = Transport(ep, log=log.info)
        source = open_source(config.camera.uri, clock=self.clock.now_s)
        grabber = Grabber(source, stall_timeout_s=config.camera.stall_timeout_s)
        self.camera_node = CameraNode(self.bus, grabber, self.clock.now_s, log=log.debug)
        # The operator's commands (web page, ground station) reach this thread only
        # through the queue, drained once a pass in step().
        self.operator = Operator(self.companion, self.camera)
        self.commands = CommandQueue()
        cc = config.companion
        if cc.gcs_camera:
            self.operator.attach_camera(cc.video_stream_uri)
        self.operator.follow_target_period_s = (
            1.0 / cc.follow_target_hz if cc.follow_target_hz else 0.0
        )
        self.frame_period_s = 1.0 / 30.0  # learnt from the frames' capture times
        self._last_capture_s: float | None = None
        self._frame_wall_s = -1e9  # when the last frame was processed (pipeline s)
        self.frames = 0
        self.setpoints_sent = 0
        self.last_setpoint: Setpoint | None = None
        self._stop = False
        self.recorder: Recorder | None = None
        self.bus.subscribe(T.EVENT, self._log_event)
        self.bus.subscribe(T.SUPERVISOR, self._log_state)
        self.bus.subscribe(T.SETPOINT, self._count_setpoint)

    def start_recording(self, parent: str | Path, options: RecordOptions | None = None) -> Path:
        """Record the flight into a new folder under ``parent`` (``fly --record``)."""
        from chasecam.record import Recorder, new_folder  # only when recording (mcap, zstd)

        files: dict[str, str | Path] = {}
        cfg = as_data(self.config)
        if self.config.companion.terrain_file:
            files["terrain.npz"] = self.config.companion.terrain_file
            cfg["companion"]["terrain_file"] = "terrain.npz"
        self.recorder = Recorder(
            new_folder(parent, "fly"),
            self.bus,
            self.clock,
            cfg,
            camera=self.camera,
            meta={"source": "fly", "connection": self.config.connection.url},
            files=files,
            options=options,
        )
        return self.recorder.folder

    # ------------------------------------------------------------ logging
    @staticmethod
    def _log_event(e: Event) -> None:
        level = {"error": logging.ERROR, "warning": logging.WARNING}.get(e.severity, logging.INFO)
        log.log(level, "%s: %s", e.kind, e.text)

    @staticmethod
    def _log_state(s: SupervisorState) -> None:
        log.info("state %s: %s", s.state, s.reason)

    def _count_setpoint(self, sp: Setpoint) -> None:
        self.setpoints_sent += 1
        self.last_setpoint = sp

    # ------------------------------------------------------------ loop
    def stop(self) -> None:
        """Ask the loop to end (safe from a signal handler)."""
        self._stop = True

    def step(self, wait_s: float = POLL_S) -> None:
        """One pass: bytes in, the newest frame through the pipeline, due tasks, bytes out."""
        comp, rec = self.companion, self.recorder
        data = self.transport.read()
        if data:
            if rec is not None:
                rec.mavlink_in(data)
            comp.link.receive(data)
        self.commands.drain(self.operator)
        frame = self.camera_node.poll(wait_s)
        now = self.clock.now_s()
        if frame is not None:
            self.frames += 1
            last, self._last_capture_s = self._last_capture_s, frame.stamp_s
            if last is not None and 0.0 < frame.stamp_s - last < 1.0:
                self.frame_period_s += 0.05 * (frame.stamp_s - last - self.frame_period_s)
            period = 1.0 / comp.config.chase.setpoint_hz
            within = min(period, self.frame_period_s) * 0.5
            if comp.scheduler.pull("control", now, within) and rec is not None:
                rec.pull(now, within)
            self._frame_wall_s = now
        elif now - self._frame_wall_s < FRAME_WAIT_PERIODS * self.frame_period_s:
            # Frames are flowing: control due now waits for the next one (a plan from the
            # frame before would be a frame older), at most FRAME_WAIT_PERIODS periods.
            comp.scheduler.defer(
                "control", self._frame_wall_s + FRAME_WAIT_PERIODS * self.frame_period_s
            )
        if comp.scheduler.run_due(now) and rec is not None:
            rec.tick(now)
        packets = comp.link.drain_packets()
        if rec is not None:
            rec.mavlink_out(packets)
        self.transport.write(packets)

    def run(
        self, duration_s: float | None = None, on_status: Callable[[], None] | None = None
    ) -> int:
        """Run until :meth:`stop` (or ``duration_s``); returns an exit code."""
        self.camera_node.start()
        if self.companion.fleet is not None:
            self.companion.fleet.start()
        t0 = self.clock.now_s()
        next_status = t0
        try:
            while not self._stop:
                self.step()
                now = self.clock.now_s()
                if duration_s is not None and now - t0 >= duration_s:
                    break
                if on_status is not None and now >= next_status:
                    next_status = now + 1.0
                    on_status()
        finally:
            self._shutdown()
        return 0

    def _shutdown(self) -> None:
        """Stop commanding; if we were flying it, leave the vehicle holding where it is."""
        comp = self.companion
        sup = comp.supervisor
        v = sup.vehicle
        if v is not None and sup.state in _ENGAGED and v.custom_mode == GUIDED:
            pos = comp.supervisor.envelope.clamp(v.pos_ned_m)
            if pos is not None and math.isfinite(v.yaw_rad):
                comp.link.send_setpoint(Setpoint(self.clock.now_s(), pos, v.yaw_rad, np.zeros(3)))
            comp.link.send_statustext("chasecam: stopped; vehicle holding", "warning")
            log.warning("stopped: vehicle left holding in GUIDED at its position")
        packets = comp.link.drain_packets()
        if self.recorder is not None:
            self.recorder.mavlink_out(packets)
        self.transport.write(packets)
        self.camera_node.stop()
        self.transport.close()
        if comp.fleet is not None:
            comp.fleet.close()
        if self.recorder is not None:
            self.recorder.close({"frames_processed": self.frames})
        g = self.camera_node.grabber
        log.info(
            "summary: link rx %d bytes, %d malformed or refused; tx %d packets (%d dropped); "
            "frames %d (%d dropped by the grabber); setpoints %d",
            self.transport.rx_bytes,
            comp.link.rx_bad,
            self.transport.tx_packets,
            self.transport.tx_dropped,
            self.frames,
            g.dropped,
            self.setpoints_sent,
        )
