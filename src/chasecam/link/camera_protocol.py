"""chasecam as a MAVLink camera component: what a ground station sees and sends.

Camera protocol v2 (mavlink.io "Camera Protocol", common.xml): a camera is a component of
the vehicle's system that sends HEARTBEATs of type MAV_TYPE_CAMERA from a camera
component id (MAV_COMP_ID_CAMERA, 100). A ground station (QGroundControl's fly view)
that hears one asks for CAMERA_INFORMATION (MAV_CMD_REQUEST_MESSAGE 259, or the older
MAV_CMD_REQUEST_CAMERA_INFORMATION); its ``flags`` say what the camera can do — here
HAS_VIDEO_STREAM, HAS_TRACKING_POINT, HAS_TRACKING_RECTANGLE and HAS_TRACKING_GEO_STATUS
— and the station then asks for VIDEO_STREAM_INFORMATION (the page's MJPEG, or an RTSP
URL if one is configured). A user who drags a box on the video sends
MAV_CMD_CAMERA_TRACK_RECTANGLE (corners normalised 0..1) or taps for
MAV_CMD_CAMERA_TRACK_POINT; MAV_CMD_CAMERA_STOP_TRACKING ends it. While tracking, the
camera reports CAMERA_TRACKING_IMAGE_STATUS (the subject's box, normalised) and
CAMERA_TRACKING_GEO_STATUS (its estimated position, velocity and their accuracy) at
``status_hz`` (or the interval a station sets with MAV_CMD_SET_MESSAGE_INTERVAL).

Every command addressed to our camera (target component 100, or 0 for the camera
commands) is answered with COMMAND_ACK from component 100 to its sender.
:class:`CameraProtocol` only speaks the protocol: what a tracking command means and what
the subject's box is are the companion's (``on_command`` and ``status`` callbacks).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import pymap3d
from pymavlink.dialects.v20 import ardupilotmega as mavlink

CAMERA_COMPID = mavlink.MAV_COMP_ID_CAMERA
FLAGS = (
    mavlink.CAMERA_CAP_FLAGS_HAS_VIDEO_STREAM
    | mavlink.CAMERA_CAP_FLAGS_HAS_TRACKING_POINT
    | mavlink.CAMERA_CAP_FLAGS_HAS_TRACKING_RECTANGLE
    | mavlink.CAMERA_CAP_FLAGS_HAS_TRACKING_GEO_STATUS
)
CAMERA_COMMANDS = frozenset(
    {
        mavlink.MAV_CMD_REQUEST_MESSAGE,
        mavlink.MAV_CMD_REQUEST_CAMERA_INFORMATION,
        mavlink.MAV_CMD_REQUEST_VIDEO_STREAM_INFORMATION,
        mavlink.MAV_CMD_SET_MESSAGE_INTERVAL,
        mavlink.MAV_CMD_CAMERA_TRACK_POINT,
        mavlink.MAV_CMD_CAMERA_TRACK_RECTANGLE,
        mavlink.MAV_CMD_CAMERA_STOP_TRACKING,
    }
)
# Commands only a camera answers: accepted with target component 0 (broadcast) too.
TRACKING_COMMANDS = frozenset(
    {
        mavlink.MAV_CMD_CAMERA_TRACK_POINT,
        mavlink.MAV_CMD_CAMERA_TRACK_RECTANGLE,
        mavlink.MAV_CMD_CAMERA_STOP_TRACKING,
        mavlink.MAV_CMD_REQUEST_CAMERA_INFORMATION,
        mavlink.MAV_CMD_REQUEST_VIDEO_STREAM_INFORMATION,
    }
)
IMAGE_STATUS = mavlink.MAVLINK_MSG_ID_CAMERA_TRACKING_IMAGE_STATUS
GEO_STATUS = mavlink.MAVLINK_MSG_ID_CAMERA_TRACKING_GEO_STATUS
NAN = float("nan")


@dataclass(frozen=True)
class CameraStatus:
    """What the companion says about the tracked subject, for the status messages.

    ``box_norm``: (x0, y0, x1, y1) in the image, 0..1, or None when not in view.
    ``pos_ned_m``, ``vel_ned_m_s`` (3,) and their covariances (3×3), or None.
    ``mode``: "point", "rectangle" or "" (not tracking for a ground station).
    """

    mode: str
    box_norm: tuple[float, float, float, float] | None = None
    pos_ned_m: np.ndarray | None = None
    pos_cov_m2: np.ndarray | None = None
    vel_ned_m_s: np.ndarray | None = None
    vel_cov_m2: np.ndarray | None = None
    camera_ned_m: np.ndarray | None = None


class CameraProtocol:
    """The camera component's side of the protocol.

    Parameters
    ----------
    mav : pymavlink MAVLink
        An encoder writing into the link's packet sink with srcComponent 100.
    width_px, height_px : int
        Image size.
    hfov_deg : float
        Horizontal field of view, degrees.
    stream_uri : str
        The video a ground station should show (the page's MJPEG or an RTSP URL).
    on_command : callable
        ``on_command(name, args) -> (accepted, text)`` for "track_point" (x, y, radius),
        "track_rectangle" (x0, y0, x1, y1) and "stop_tracking" (no args).
    status : callable
        ``status() -> CameraStatus``.
    home : callable
        ``home() -> (lat_deg, lon_deg, alt_amsl_m)`` or None (for the geo status).
    status_hz : float
        Status messages per second while tracking (0: only when a station asks).
    """

    def __init__(
        self,
        mav: Any,
        width_px: int,
        height_px: int,
        hfov_deg: float,
        stream_uri: str,
        on_command: Callable[[str, dict[str, float]], tuple[bool, str]],
        status: Callable[[], CameraStatus],
        home: Callable[[], tuple[float, float, float] | None],
        status_hz: float = 5.0,
    ) -> None:
        self.mav = mav
        self.width_px, self.height_px, self.hfov_deg = width_px, height_px, hfov_deg
        self.stream_uri = stream_uri
        self.on_command = on_command
        self.status = status
        self.home = home
        self._intervals: dict[int, float] = {}
        if status_hz > 0:
            self._intervals = {IMAGE_STATUS: 1.0 / status_hz, GEO_STATUS: 1.0 / status_hz}
        self._next: dict[int, float] = {}
        self._next_hb_s = 0.0
        self.commands_rx = 0
        self.boot_s: float | None = None

    # ------------------------------------------------------------ incoming
    def handle(self, msg: Any, now_s: float) -> bool:
        """A message from anyone: True if it was for the camera (and answered)."""
        if msg.get_type() not in ("COMMAND_LONG", "COMMAND_INT"):
            return False
        cmd = int(msg.command)
        tc = int(msg.target_component)
        if cmd not in CAMERA_COMMANDS:
            return False
        if not (tc == CAMERA_COMPID or (tc == 0 and cmd in TRACKING_COMMANDS)):
            return False
        self.commands_rx += 1
        p = [float(getattr(msg, f"param{i}", NAN)) for i in range(1, 5)]
        result = self._dispatch(cmd, p, msg, now_s)
        self.mav.command_ack_send(cmd, result, 0, 0, msg.get_srcSystem(), msg.get_srcComponent())
        return True

    def _dispatch(self, cmd: int, p: list[float], msg: Any, now_s: float) -> int:
        ok, denied = mavlink.MAV_RESULT_ACCEPTED, mavlink.MAV_RESULT_DENIED
        if cmd == mavlink.MAV_CMD_REQUEST_MESSAGE:
            if int(p[0]) == mavlink.MAVLINK_MSG_ID_CAMERA_INFORMATION:
                self.send_information(now_s)
            elif int(p[0]) == mavlink.MAVLINK_MSG_ID_VIDEO_STREAM_INFORMATION:
                self.send_video_stream()
            elif int(p[0]) in (IMAGE_STATUS, GEO_STATUS):
                self._send_status(int(p[0]))
            else:
                return mavlink.MAV_RESULT_UNSUPPORTED
            return ok
        if cmd == mavlink.MAV_CMD_REQUEST_CAMERA_INFORMATION:
            self.send_information(now_s)
            return ok
        if cmd == mavlink.MAV_CMD_REQUEST_VIDEO_STREAM_INFORMATION:
            self.send_video_stream()
            return ok
        if cmd == mavlink.MAV_CMD_SET_MESSAGE_INTERVAL:
            mid, us = int(p[0]), p[1]
            if mid not in (IMAGE_STATUS, GEO_STATUS) or not math.isfinite(us):
                return denied
            if us < 0:
                self._intervals.pop(mid, None)
            else:
                self._intervals[mid] = max(0.02, us * 1e-6) if us > 0 else 0.2
            return ok
        if cmd == mavlink.MAV_CMD_CAMERA_STOP_TRACKING:
            self.on_command("stop_tracking", {})
            return ok
        if cmd == mavlink.MAV_CMD_CAMERA_TRACK_POINT:
            x, y, r = p[0], p[1], p[2]
            if not (_unit(x) and _unit(y)):
                return denied
            r = r if _unit(r) else 0.0
            accepted, _ = self.on_command("track_point", {"x": x, "y": y, "radius": r})
            return ok if accepted else mavlink.MAV_RESULT_FAILED
        if cmd == mavlink.MAV_CMD_CAMERA_TRACK_RECTANGLE:
            x0, y0, x1, y1 = p
            if not all(_unit(v) for v in p) or not (x1 > x0 and y1 > y0):
                return denied
            args = {"x0": x0, "y0": y0, "x1": x1, "y1": y1}
            accepted, _ = self.on_command("track_rectangle", args)
            return ok if accepted else mavlink.MAV_RESULT_FAILED
        return mavlink.MAV_RESULT_UNSUPPORTED

    # ------------------------------------------------------------ outgoing
    def tick(self, now_s: float) -> None:
        """Heartbeat at 1 Hz; tracking status at its interval while tracking."""
        if self.boot_s is None:
            self.boot_s = now_s
        if now_s >= self._next_hb_s:
            self.mav.heartbeat_send(
                mavlink.MAV_TYPE_CAMERA,
                mavlink.MAV_AUTOPILOT_INVALID,
                0,
                0,
                mavlink.MAV_STATE_ACTIVE,
            )
            self._next_hb_s = now_s + 1.0
        for mid, interval in self._intervals.items():
            if now_s >= self._next.get(mid, 0.0):
                self._next[mid] = now_s + interval
                if self.status().mode:
                    self._send_status(mid)

    def _boot_ms(self, now_s: float) -> int:
        return int(max(0.0, now_s - (self.boot_s or now_s)) * 1e3) & 0xFFFFFFFF

    def send_information(self, now_s: float) -> None:
        """CAMERA_INFORMATION: who we are and what we can do."""
        w_mm = 6.17  # a 1/2.3" sensor; the focal length follows from the field of view
        f_mm = w_mm / (2.0 * math.tan(math.radians(self.hfov_deg) / 2.0))
        self.mav.camera_information_send(
            self._boot_ms(now_s),
            _name(b"chasecam"),
            _name(b"chase camera"),
            0,
            f_mm,
            w_mm,
            w_mm * self.height_px / self.width_px,
            self.width_px,
            self.height_px,
            0,
            FLAGS,
            0,
            b"",
        )

    def send_video_stream(self) -> None:
        """VIDEO_STREAM_INFORMATION for the one stream (RTSP if configured, else MJPEG)."""
        uri = self.stream_uri
        kind = (
            mavlink.VIDEO_STREAM_TYPE_RTSP
            if uri.startswith("rtsp")
            else mavlink.VIDEO_STREAM_TYPE_TCP_MPEG
        )
        self.mav.video_stream_information_send(
            1,
            1,
            kind,
            mavlink.VIDEO_STREAM_STATUS_FLAGS_RUNNING if uri else 0,
            30.0,
            self.width_px,
            self.height_px,
            0,
            0,
            int(round(self.hfov_deg)),
            b"chasecam",
            uri.encode("ascii", errors="replace")[:160],
        )

    def _send_status(self, mid: int) -> None:
        st = self.status()
        active = (
            mavlink.CAMERA_TRACKING_STATUS_FLAGS_ACTIVE
            if st.mode
            else mavlink.CAMERA_TRACKING_STATUS_FLAGS_IDLE
        )
        if mid == IMAGE_STATUS:
            mode = {
                "point": mavlink.CAMERA_TRACKING_MODE_POINT,
                "rectangle": mavlink.CAMERA_TRACKING_MODE_RECTANGLE,
            }.get(st.mode, mavlink.CAMERA_TRACKING_MODE_NONE)
            b = st.box_norm
            if b is None or not all(math.isfinite(v) for v in b):
                self.mav.camera_tracking_image_status_send(
                    active, mode, 0, NAN, NAN, NAN, NAN, NAN, NAN, NAN
                )
                return
            x0, y0, x1, y1 = (min(1.0, max(0.0, v)) for v in b)
            cx, cy = 0.5 * (x0 + x1), 0.5 * (y0 + y1)
            self.mav.camera_tracking_image_status_send(
                active,
                mode,
                mavlink.CAMERA_TRACKING_TARGET_DATA_IN_STATUS,
                cx,
                cy,
                0.5 * max(x1 - x0, y1 - y0),
                x0,
                y0,
                x1,
                y1,
            )
            return
        self._send_geo(st, active)

    def _send_geo(self, st: CameraStatus, active: int) -> None:
        home = self.home()
        if home is None or st.pos_ned_m is None or st.pos_cov_m2 is None:
            return
        n, e, d = (float(v) for v in st.pos_ned_m)
        lat, lon, alt = pymap3d.ned2geodetic(n, e, d, *home)
        vel = st.vel_ned_m_s if st.vel_ned_m_s is not None else np.full(3, NAN)
        P = st.pos_cov_m2
        h_acc = math.sqrt(max(0.0, 0.5 * (P[0, 0] + P[1, 1])))
        v_acc = math.sqrt(max(0.0, P[2, 2]))
        vel_acc = NAN
        if st.vel_cov_m2 is not None:
            vel_acc = math.sqrt(max(0.0, float(np.trace(st.vel_cov_m2[:2, :2])) / 2))
        dist = NAN
        if st.camera_ned_m is not None:
            dist = float(np.linalg.norm(np.asarray(st.pos_ned_m) - st.camera_ned_m))
        hdg = math.atan2(float(vel[1]), float(vel[0])) if math.isfinite(vel[0]) else NAN
        vals = [lat, lon, alt]
        if not all(math.isfinite(v) for v in vals):
            return
        self.mav.camera_tracking_geo_status_send(
            active,
            int(round(lat * 1e7)),
            int(round(lon * 1e7)),
            float(alt),
            h_acc,
            v_acc,
            float(vel[0]),
            float(vel[1]),
            float(vel[2]),
            vel_acc,
            dist,
            hdg,
            NAN,
        )


def send_follow_target(
    mav: Any,
    now_s: float,
    home: tuple[float, float, float],
    pos_ned_m: np.ndarray,
    vel_ned_m_s: np.ndarray,
    pos_cov_m2: np.ndarray,
) -> bool:
    """FOLLOW_TARGET with the subject's estimate (position + velocity, their variances)
    for a second vehicle's FOLLOW mode or a ground station's map; False if not finite."""
    n, e, d = (float(v) for v in pos_ned_m)
    lat, lon, alt = pymap3d.ned2geodetic(n, e, d, *home)
    vals = [lat, lon, alt, *(float(v) for v in vel_ned_m_s)]
    if not all(math.isfinite(v) for v in vals) or not -90 <= lat <= 90:
        return False
    cov = [float(pos_cov_m2[0, 0]), float(pos_cov_m2[1, 1]), float(pos_cov_m2[2, 2])]
    mav.follow_target_send(
        int(now_s * 1e3) & 0xFFFFFFFFFFFFFFFF,
        0b011,  # POS | VEL
        int(round(lat * 1e7)),
        int(round(lon * 1e7)),
        float(alt),
        [float(v) for v in vel_ned_m_s],
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0, 0.0],
        [0.0, 0.0, 0.0],
        cov,
        0,
    )
    return True


def _unit(v: float) -> bool:
    return math.isfinite(v) and 0.0 <= v <= 1.0


def _name(b: bytes) -> list[int]:
    return list(b[:32].ljust(32, b"\0"))
