"""The world process's MAVLink connection to a vehicle (ours or ArduPilot's SITL).

:class:`VehicleLink` opens any pymavlink connection string (``udpin:0.0.0.0:14560``,
``tcp:127.0.0.1:5762``, …) as its own system (:data:`WORLD_SYSID`, a camera component:
not 255, whose heartbeats would feed ArduPilot's GCS failsafe), reads it on a thread and
feeds every message to a :class:`~chasecam.sim.vehicle_watch.VehicleWatch`. It sends a
1 Hz HEARTBEAT, asks for the streams it needs with SET_MESSAGE_INTERVAL (ArduPilot's SITL
streams nothing by default) and asks again, backing off, for each one that does not
arrive; it asks for HOME_POSITION with REQUEST_MESSAGE until one comes.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable

from pymavlink import mavutil
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from chasecam.sim.vehicle_watch import VehicleWatch

WORLD_SYSID = 200
WORLD_COMPID = mavlink.MAV_COMP_ID_CAMERA
# message id → wanted rate (Hz)
WANTED_HZ: dict[int, float] = {
    mavlink.MAVLINK_MSG_ID_SIM_STATE: 50.0,
    mavlink.MAVLINK_MSG_ID_SIMSTATE: 50.0,
    mavlink.MAVLINK_MSG_ID_ATTITUDE: 50.0,
    mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: 25.0,
    mavlink.MAVLINK_MSG_ID_GIMBAL_DEVICE_ATTITUDE_STATUS: 25.0,
    mavlink.MAVLINK_MSG_ID_MOUNT_STATUS: 10.0,
    mavlink.MAVLINK_MSG_ID_POSITION_TARGET_GLOBAL_INT: 10.0,
    mavlink.MAVLINK_MSG_ID_POSITION_TARGET_LOCAL_NED: 10.0,
}
ASK_FIRST_S = 1.0  # re-ask a missing stream after this long, doubling up to ASK_MAX_S
ASK_MAX_S = 10.0
STALE_S = 2.0  # a stream quieter than this (wall s) is missing
RATE_WINDOW_S = 2.0  # streams' rates are checked over this window (wall s)


def open_vehicle(url: str) -> mavutil.mavfile:
    """A pymavlink connection to the vehicle; ValueError naming the URL if it fails."""
    try:
        conn = mavutil.mavlink_connection(
            url,
            source_system=WORLD_SYSID,
            source_component=WORLD_COMPID,
            dialect="ardupilotmega",
            autoreconnect=True,
        )
    except (OSError, ValueError) as exc:
        raise ValueError(f"--vehicle {url!r}: cannot open: {exc}") from exc
    conn.mav.robust_parsing = True
    return conn


class VehicleLink:
    """Reads the vehicle into a :class:`VehicleWatch` on a thread; asks for its streams.

    Parameters
    ----------
    conn : mavutil.mavfile
        An open connection (:func:`open_vehicle`).
    watch : VehicleWatch
        Fed under ``lock``.
    lock : threading.Lock
        Shared with whoever reads ``watch``.
    wall : callable
        Wall clock (s, monotonic) stamping arrivals.
    """

    def __init__(
        self,
        conn: mavutil.mavfile,
        watch: VehicleWatch,
        lock: threading.Lock,
        wall: Callable[[], float] = time.monotonic,
    ) -> None:
        self.conn = conn
        self.watch = watch
        self.lock = lock
        self.wall = wall
        self.received = 0
        self.errors = 0
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._last_seen: dict[int, float] = {}
        self._count: dict[int, int] = {}
        self._window_s: float | None = None
        self._next_ask: dict[int, float] = {}
        self._ask_gap: dict[int, float] = {}
        self._next_hb = 0.0
        self._next_home = 0.0

    def start(self) -> None:
        """Start the reader thread."""
        self._thread = threading.Thread(target=self._run, name="world-mavlink", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        """Stop the thread and close the connection."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=3.0)
        try:
            self.conn.close()
        except OSError:
            pass

    def _run(self) -> None:
        while not self._stop.is_set():
            try:
                msg = self.conn.recv_match(blocking=True, timeout=0.05)
            except Exception:  # noqa: BLE001 - a bad packet or socket hiccup must not stop us
                self.errors += 1
                msg = None
            now = self.wall()
            if msg is not None:
                self.received += 1
                self._last_seen[msg.get_msgId()] = now
                self._count[msg.get_msgId()] = self._count.get(msg.get_msgId(), 0) + 1
                try:
                    with self.lock:
                        self.watch.handle(msg, now)
                except Exception:  # noqa: BLE001 - hostile field values: drop the message
                    self.errors += 1
            try:
                self._housekeeping(now)
            except (OSError, ValueError):
                self.errors += 1

    def _slow_streams(self, now: float) -> set[int]:
        """Streams arriving at under half their wanted rate over the last window (another
        client on the vehicle's link, e.g. MAVProxy's REQUEST_DATA_STREAM, lowered it)."""
        if self._window_s is None:
            self._window_s = now
            return set()
        span = now - self._window_s
        if span < RATE_WINDOW_S:
            return set()
        slow = {
            mid for mid, hz in WANTED_HZ.items() if 0 < self._count.get(mid, 0) < 0.5 * hz * span
        }
        for mid in slow:
            self._next_ask[mid] = 0.0
        self._window_s = now
        self._count.clear()
        return slow

    def _housekeeping(self, now: float) -> None:
        mav = self.conn.mav
        if now >= self._next_hb:
            self._next_hb = now + 1.0
            mav.heartbeat_send(mavlink.MAV_TYPE_CAMERA, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0)
        sysid = self.watch.sysid
        if sysid is None:
            return
        slow = self._slow_streams(now)
        for mid, hz in WANTED_HZ.items():
            if now - self._last_seen.get(mid, -1e9) < STALE_S and mid not in slow:
                self._ask_gap[mid] = ASK_FIRST_S
                continue
            if now < self._next_ask.get(mid, 0.0):
                continue
            gap = self._ask_gap.get(mid, ASK_FIRST_S)
            self._next_ask[mid] = now + gap
            self._ask_gap[mid] = min(gap * 2.0, ASK_MAX_S)
            mav.command_long_send(
                sysid, 1, mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, 0, mid, 1e6 / hz, 0, 0, 0, 0, 0
            )
        if self.watch.home is None and now >= self._next_home:
            self._next_home = now + 1.0
            mav.command_long_send(
                sysid,
                1,
                mavlink.MAV_CMD_REQUEST_MESSAGE,
                0,
                mavlink.MAVLINK_MSG_ID_HOME_POSITION,
                0,
                0,
                0,
                0,
                0,
                0,
            )
