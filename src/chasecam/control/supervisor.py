"""The supervisor: the state machine that owns the flight (DESIGN §4 control).

States::

    WAIT_LINK ─▶ STANDBY ─(pilot: armed, airborne, GUIDED)─▶ ACQUIRE ⇄ FOLLOW ─▶ LOST
    WAIT_LINK ─▶ PREFLIGHT ─▶ TAKEOFF ─▶ ACQUIRE        (only with consent.takeoff)
                      ACQUIRE/FOLLOW/LOST ⇄ NAV_HOLD (vehicle position not trustworthy)
                      ACQUIRE/FOLLOW/LOST ⇄ CAMERA_LOST (no frames: hold, point, say so)
        engaged ─▶ YIELD (pilot or failsafe took over: stop commanding) ─(GUIDED again)─▶ ACQUIRE
                                 any ─▶ WAIT_LINK (telemetry lost) ─▶ resume or STANDBY

Consent (:class:`~chasecam.control.consent.ConsentConfig`): by default the supervisor
never arms, takes off or changes mode. It waits in STANDBY until the pilot has armed,
climbed above ``engage_alt_min_m`` (take-off finished) and switched to GUIDED, which
engages it — also when it starts (or restarts) with the vehicle already flying in
GUIDED, without arming or taking off again. A mode change it did not make yields at
once; switching back to GUIDED re-engages. When telemetry returns after a gap, an
engaged chase resumes if the vehicle is still in GUIDED and flying.

With ``consent.takeoff`` (the simulator's scenarios) PREFLIGHT asks for GUIDED, then
arms, then takes off, each step waiting for its COMMAND_ACK (refusals are retried
after ``RETRY_S``). A subject confirmed during the
climb is framed by the gimbal and, once above ``chase_climb_frac`` of the chase altitude,
chased at once (the rest of the climb is flown on the way: a runner gains 5 m a second
on a drone that waits). ACQUIRE with a subject lost a moment ago (after LOST, or after a
NAV_HOLD that lost it) flies to the vantage of its last known position predicted on
(at most ``search_predict_s``) and looks there, then holds and sweeps a sector about
that prediction's bearing, widening to all round; without a subject it ever had it
holds position and turns slowly with the gimbal pitched down until a confirmed subject
track exists (a new track there is re-identified as the subject by the tracker's
SubjectKeeper). FOLLOW sends the cone vantage with yaw and
gimbal pitch framing the subject. LOST keeps pointing at the subject's prediction for
``lost_hold_s``, then searches: for the first ``lost_predict_s`` it flies on to the
prediction's vantage (a subject missed for a few frames has not stopped), then holds.
Every position goes through the safety envelope. When the flight controller leaves
GUIDED without being asked, or reports a critical state, the supervisor yields: it stops
sending setpoints and says so.

NAV_HOLD (an untrustworthy EKF: hold, keep framing) and the beacon's part in the chase
are described in ``docs/planning.md``.

The core is pure: inputs arrive through ``on_*`` methods, ``tick`` returns the messages to
publish.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable

import numpy as np

from chasecam.control.consent import ConsentConfig
from chasecam.control.endings import Ending, Endings
from chasecam.control.follow_modes import BeaconFollow, FcFollow
from chasecam.control.pointing import ImagePoint, PitchSlew, aim, lateral_speed_m_s
from chasecam.msgs import (
    CommandRequest,
    CommandResult,
    Event,
    GimbalCommand,
    Setpoint,
    SupervisorState,
    Track,
    TrackSet,
    VehicleState,
)
from chasecam.planning import (
    ChaseConfig,
    Envelope,
    cone_vantage,
    framing,
    predict_on_ground,
    vantage_velocity,
)
from chasecam.planning.horizon import split_feedforward
from chasecam.planning.join import Join, StepBound
from chasecam.planning.separation import Separation
from chasecam.planning.shots import ShotPlanner
from chasecam.planning.vantage import GroundFn
from chasecam.tracking.frame_reset import reset_transform, transform_cov

GUIDED = 4
_SAYS_WHO = ("following track", "subject ambiguous", "following the subject")
GROUP_ID = 0  # the track id of an ambiguous choice's group (tracks count from 1)
RETRY_S = 2.0
LINK_TIMEOUT_S = 3.0
MAV_STATE_CRITICAL = 5
EKF_POS_HORIZ_ABS = 16
EKF_GPS_GLITCHING = 32768
_NAV_STATES = ("ACQUIRE", "FOLLOW", "LOST")
_ENGAGED = ("TAKEOFF", "ACQUIRE", "FOLLOW", "LOST", "NAV_HOLD", "CAMERA_LOST", "ENDED")
_BATTERY_ENDS = ("TAKEOFF", "ACQUIRE", "FOLLOW", "LOST", "NAV_HOLD", "CAMERA_LOST")
DEFAULT_HALF_HFOV_RAD = math.radians(35.0)  # without a camera model: a 70° lens
CAMERA_TIMEOUT_S = 1.0
MAV_LANDED_STATE_TAKEOFF = 3
SCAN_WIDEN_DEG_S = 3.0  # the lost subject's sector scan widens this fast (30 s: all round)

Output = Setpoint | GimbalCommand | CommandRequest | SupervisorState | Event


class Supervisor:
    """Owns the flight. See the module docstring for the states.

    Parameters
    ----------
    chase : ChaseConfig
        Altitude, cone slope, lead and search behaviour.
    envelope : Envelope
        The safety envelope every position passes through.
    ground_fn : callable, optional
        Terrain height above home (up, m) at (north, east): the chase altitude is then
        above the terrain under the vantage.
    consent : ConsentConfig, optional
        What it may do by itself; default nothing (the pilot engages it with GUIDED).

    Attributes
    ----------
    camera_watch : bool
        Hold and say so when no frame arrives for ``CAMERA_TIMEOUT_S`` while engaged
        (the pipeline sets it; frames are reported with :meth:`on_frame`).
    output_delay_s : float
        Measured delay from a setpoint's planning to its use by the vehicle, s: the
        subject is predicted that much further ahead.
    """

    def __init__(
        self,
        chase: ChaseConfig,
        envelope: Envelope,
        ground_fn: GroundFn | None = None,
        consent: ConsentConfig | None = None,
    ) -> None:
        self.chase = chase
        self.consent = consent or ConsentConfig()
        self.camera_watch = False
        self.output_delay_s = 0.0
        self.keep_apart: Separation | None = None  # set by a fleet's companion
        # no step in the targets: each within join_speed_m_s of where the last was going,
        # and a fleet peer's push let go as fast (planning/join.py)
        self._bound = StepBound(chase.join_speed_m_s)
        self._apart = Join(chase.join_speed_m_s)
        # the flight controller's (PSC_JERK_XY m/s³, WPNAV_ACCEL m/s²) once read, else the config's
        self.fc_shaping: tuple[float, float] | None = None
        self._frame_rx_s: float | None = None
        self._engaged_s = -math.inf
        self._engaged_in_air = False
        self._left_guided = False
        self._was_engaged = False
        self.envelope = envelope
        self.ground_fn = ground_fn
        self.nav_bad = False
        self._nav_good_since: float | None = -math.inf
        self._nav_hold: np.ndarray | None = None
        self._nav_resume_state = "ACQUIRE"
        self.beacon_rx_s = -math.inf
        self._beacon_fix: tuple[float, np.ndarray] | None = None
        self.state = "WAIT_LINK"
        self.reason = "waiting for vehicle telemetry"
        self.vehicle: VehicleState | None = None
        self.vehicle_rx_s = -math.inf
        self.subject: Track | None = None
        self.subject_rx_s = -math.inf
        self._step = ""
        self._awaiting: str | None = None
        self._retry_at = 0.0
        self._we_set_guided = False
        self._seen_guided = False
        self._since = 0.0  # when the current state was entered, s
        self._hold: np.ndarray | None = None
        self._search_yaw: float | None = None
        self._scan_rad = 0.0  # yaw travelled in the current sector scan
        self._slew = PitchSlew(chase.gimbal_rate_max_deg_s)
        self._last_seen: Track | None = None  # the subject's track when last updated
        self._out: list[Output] = []
        self._changed = True
        self.operator_mode: tuple[int, str] | None = None  # a mode the operator asked for
        # shots, framing and endings (planning/shots.py, pointing.py, endings.py)
        self.shots = ShotPlanner(chase, ground_fn)
        self.image_point = ImagePoint(chase.framing, chase.thirds_switch_m_s, chase.thirds_move_s)
        self.endings = Endings(chase, self.consent)
        self.ending: Ending | None = None
        # (u, v) as fractions of the image → the camera ray (a, b, 1); the pipeline sets it
        # from the calibrated camera (distortion included)
        self.camera_ray: Callable[[float, float], tuple[float, float]] | None = None
        self.subject_why = ""  # why the tracker chose the subject (a policy's reason)
        self.candidates: tuple[Track, ...] = ()  # an ambiguous choice's candidates
        self._group_n = 0
        # companion.mode beacon / fc-follow: the GPS follow-me baselines fly instead of
        # ACQUIRE/FOLLOW/LOST (control/follow_modes.py)
        self.follow_mode: BeaconFollow | FcFollow | None = None

    # ---------------------------------------------------------------- inputs
    def on_vehicle(self, s: VehicleState, now_s: float) -> None:
        """Latest vehicle state from the link."""
        self.vehicle = s
        self.vehicle_rx_s = now_s
        self.endings.on_vehicle(s, now_s)
        f = s.ekf_flags
        bad = f >= 0 and (
            bool(f & EKF_GPS_GLITCHING)
            or not f & EKF_POS_HORIZ_ABS
            or s.ekf_pos_var > self.chase.nav_var_max
        )
        if bad:
            self._nav_good_since = None
        elif self._nav_good_since is None:
            self._nav_good_since = now_s
        self.nav_bad = bad

    def nav_trusted(self, now_s: float) -> bool:
        """Whether the vehicle's position has been good for ``nav_resume_s``."""
        return (
            self._nav_good_since is not None
            and now_s - self._nav_good_since >= self.chase.nav_resume_s
        )

    def on_frame(self, now_s: float) -> None:
        """A camera frame arrived (the camera works)."""
        self._frame_rx_s = now_s

    def _camera_ok(self, now_s: float) -> bool:
        if not self.camera_watch:
            return True
        last = self._frame_rx_s if self._frame_rx_s is not None else self._engaged_s
        return now_s - last <= CAMERA_TIMEOUT_S

    def _airborne(self, v: VehicleState) -> bool:
        """Armed, off the ground, done taking off and above ``engage_alt_min_m``."""
        return (
            v.armed
            and not v.landed
            and v.landed_state != MAV_LANDED_STATE_TAKEOFF
            and -float(v.pos_ned_m[2]) >= self.consent.engage_alt_min_m
        )

    def on_beacon(self, now_s: float) -> None:
        """The subject's track was just updated by a gated beacon fix."""
        self.beacon_rx_s = now_s

    def on_beacon_fix(self, pos_ned_m: np.ndarray, now_s: float) -> None:
        """A beacon fix that passed the companion's consistency checks."""
        self._beacon_fix = (now_s, np.asarray(pos_ned_m, float).copy())

    def shift(
        self,
        delta_ned_m: np.ndarray,
        from_ned_m: np.ndarray | None = None,
        vel_ned_m_s: np.ndarray | None = None,
    ) -> None:
        """The vehicle's navigation frame jumped by ``delta_ned_m`` (an EKF position reset).

        Every held position (where the vehicle is to stay) moves by the step, so the
        vehicle stays where it truly is. The remembered subject tracks move as the
        tracker's do (:func:`chasecam.tracking.frame_reset.reset_transform`, given the
        vehicle's position ``from_ned_m`` before the step and its velocity): the lost
        subject's prediction starts from ``_last_seen``, which no new TrackSet replaces
        while the subject is unseen.
        """
        d = np.asarray(delta_ned_m, float)
        for name in ("_hold", "_nav_hold"):
            p = getattr(self, name)
            if p is not None:
                setattr(self, name, p + d)
        self._bound.shift(d)
        for name in ("subject", "_last_seen"):
            t = getattr(self, name)
            if t is not None:
                x, J = reset_transform(t.state[None], d, from_ned_m, vel_ned_m_s)
                cov = transform_cov(J, t.cov[None])[0]
                setattr(self, name, dataclasses.replace(t, state=x[0], cov=cov))

    def on_tracks(self, ts: TrackSet, now_s: float) -> None:
        """Latest tracks; remembers the subject's. With no subject but two or more
        ``candidates`` that fit equally (an ambiguous choice), their group is framed:
        its centroid is chased as track ``GROUP_ID``."""
        subj = ts.subject()
        if subj is None and len(self.candidates) >= 2:
            subj = _group(self.candidates, ts.stamp_s)
            self._group_n = len(self.candidates)
        if subj is not None:
            self.subject = subj
            if subj.status == "confirmed":
                self.subject_rx_s = now_s
                self._last_seen = subj

    def on_command_result(self, r: CommandResult) -> None:
        """A COMMAND_ACK (or a timeout) for a command we asked for."""
        if self.follow_mode is not None and self.follow_mode.on_command_result(r):
            return
        if r.kind != self._awaiting:
            return
        self._awaiting = None
        if r.accepted:
            self._retry_at = 0.0  # go on to the next step at once
            self._step = {"set_mode": "arm", "arm": "takeoff", "takeoff": "climb"}.get(
                r.kind, self._step
            )
            if r.kind == "set_mode":
                self._we_set_guided = True
        else:
            self._emit(
                Event(r.stamp_s, "command_refused", f"{r.kind} refused: {r.text}", "warning")
            )

    # ------------------------------------------------------------------ tick
    def tick(self, now_s: float) -> list[Output]:
        """Advance the state machine; return what to publish now."""
        self._out = []
        v = self.vehicle
        if v is None or now_s - self.vehicle_rx_s > LINK_TIMEOUT_S:
            if self.state != "WAIT_LINK":
                self._was_engaged = self.state in _ENGAGED
                self._set("WAIT_LINK", "vehicle telemetry lost: not commanding", now_s)
                self._emit(
                    Event(now_s, "link_lost", "vehicle telemetry lost: not commanding", "warning")
                )
            self._report(now_s)
            return self._out
        if self.state in ("WAIT_LINK", "STANDBY"):
            self._decide(v, now_s)
            if self.state in ("WAIT_LINK", "STANDBY", "PREFLIGHT"):
                self._report(now_s)
                return self._out
        own = self._own_modes()
        if self.state == "YIELD":
            self._left_guided = self._left_guided or v.custom_mode not in own
            if not (
                self._left_guided
                and v.custom_mode in own | {GUIDED}
                and v.system_status != MAV_STATE_CRITICAL
                and self._airborne(v)
            ):
                self._report(now_s)
                return self._out
            self._engage(v, now_s, "re-engaged: back in GUIDED")
        if self._we_set_guided and v.custom_mode == GUIDED:
            self._seen_guided = True
        if v.system_status == MAV_STATE_CRITICAL:
            self._yield("flight controller reports a failsafe (CRITICAL)", now_s)
            self._report(now_s)
            return self._out
        if self._seen_guided and v.custom_mode not in own:
            op = self.operator_mode
            why = f"flight controller changed mode to {v.custom_mode} (not us)"
            if op is not None and op[0] == v.custom_mode:
                why = f"the operator asked for {op[1]}"
            end = self.ending
            if end is not None and end.mode == v.custom_mode:
                why = f"{end.mode_name}: {end.why.split(':')[0]}"
            self._yield(why, now_s)
            self._report(now_s)
            return self._out
        if (self._step == "climbing_done" or self._engaged_in_air) and not v.armed:
            self._yield("vehicle disarmed", now_s)
            self._report(now_s)
            return self._out
        self._check_endings(v, now_s)
        if self.state in _NAV_STATES and not self._camera_ok(now_s):
            self._hold = v.pos_ned_m.copy()
            self._set("CAMERA_LOST", "camera lost: holding, pointing at the prediction", now_s)
            self._emit(
                Event(
                    now_s,
                    "camera_lost",
                    "camera lost: holding, pointing at the prediction",
                    "warning",
                )
            )
        if (
            self.chase.hold_on_nav_fault
            and self.follow_mode is None
            and self.state in _NAV_STATES
            and not self.nav_trusted(now_s)
        ):
            self._nav_resume_state = self.state
            self._nav_hold = v.pos_ned_m.copy()
            self._set("NAV_HOLD", "vehicle position not trustworthy (EKF): holding", now_s)
            self._emit(
                Event(
                    now_s,
                    "nav_hold",
                    "vehicle position not trustworthy (GPS glitch/EKF): holding, framing",
                    "warning",
                )
            )
        if self.follow_mode is not None and self.state in _NAV_STATES:
            self.follow_mode.run(self, v, now_s)
        else:
            getattr(self, f"_state_{self.state.lower()}")(v, now_s)
        self._report(now_s)
        return self._out

    def _own_modes(self) -> frozenset[int]:
        """The flight modes that are ours while engaged: GUIDED, or the follow mode's."""
        return frozenset({GUIDED}) if self.follow_mode is None else self.follow_mode.own_modes

    def _decide(self, v: VehicleState, now_s: float) -> None:
        """With telemetry (first, or back after a gap): engage, take off, or stand by."""
        back = self._was_engaged
        fence = self.envelope.not_ready()
        if fence:
            self._set("STANDBY", fence, now_s)
            return
        if v.custom_mode == GUIDED and v.system_status != MAV_STATE_CRITICAL and self._airborne(v):
            self._engage(v, now_s, "telemetry back: resuming" if back else "engaged: in GUIDED")
            return
        if self.consent.takeoff and not self._we_set_guided and (v.landed or not v.armed):
            if v.gps_fix_type >= 3:
                self._step = "set_mode"
                self._set("PREFLIGHT", "vehicle ready: GUIDED, arm, take off", now_s)
            else:
                self._set("WAIT_LINK", "waiting for a 3-D GPS fix", now_s)
            return
        if v.custom_mode == GUIDED and v.armed:
            why = f"in GUIDED: engages once flying above {self.consent.engage_alt_min_m:g} m"
        elif v.custom_mode == GUIDED:
            why = "in GUIDED on the ground: arm and take off to engage"
        else:
            why = "waiting for the pilot: arm, take off, switch to GUIDED to engage"
        self._set("STANDBY", why, now_s)

    def _engage(self, v: VehicleState, now_s: float, why: str) -> None:
        """Take the flight over from where the vehicle is (no arming, no take-off)."""
        self._seen_guided = True
        self._engaged_in_air = True
        self._left_guided = False
        self._was_engaged = False
        self._engaged_s = now_s
        self._hold = v.pos_ned_m.copy()
        self._search_yaw = None
        self._set("ACQUIRE", why, now_s)
        self._emit(Event(now_s, "engaged", why, "info"))

    def _state_camera_lost(self, v: VehicleState, now_s: float) -> None:
        if self._camera_ok(now_s):
            self._set("ACQUIRE", "camera back: searching", now_s)
            self._emit(Event(now_s, "camera_back", "camera back", "info"))
            self._state_acquire(v, now_s)
            return
        assert self._hold is not None
        yaw, pitch = v.yaw_rad, math.radians(self.chase.search_pitch_deg)
        if self._last_seen is not None or self.subject is not None:
            yaw, pitch = framing(v.pos_ned_m, self._lost_prediction(now_s))
        self._send_position(self._hold, yaw, now_s, hold=True)
        self._point(pitch, now_s)

    def _state_preflight(self, v: VehicleState, now_s: float) -> None:
        if self._awaiting is not None or now_s < self._retry_at:
            return
        if self._step == "set_mode":
            self._ask("set_mode", float(GUIDED), now_s)
        elif self._step == "arm":
            self._ask("arm", 1.0, now_s)
        elif self._step == "takeoff":
            if not v.landed and -v.pos_ned_m[2] > 1.0:
                self._step = "climb"  # already flying (e.g. re-engaged in the air)
            else:
                self._ask("takeoff", self.chase.altitude_m, now_s)
        elif self._step == "climb":
            self._set("TAKEOFF", "climbing to the chase altitude", now_s)

    def _state_takeoff(self, v: VehicleState, now_s: float) -> None:
        climbed = -float(v.pos_ned_m[2])
        fresh = self._subject_fresh(now_s) and self.follow_mode is None
        if fresh and climbed >= self.chase.chase_climb_frac * self.chase.altitude_m:
            # A subject on the move does not wait for the climb: chase it on the way up.
            self._step = "climbing_done"
            self._set("FOLLOW", f"{self._following()} while climbing", now_s)
            self._state_follow(v, now_s)
            return
        pitch = math.radians(self.chase.search_pitch_deg)
        if fresh:
            pitch = framing(v.pos_ned_m, self._predicted(now_s))[1]
        self._point(pitch, now_s)
        if climbed >= 0.9 * self.chase.altitude_m:
            self._step = "climbing_done"
            self._hold = v.pos_ned_m.copy()
            self._set("ACQUIRE", "searching for the subject", now_s)

    def _predicted(self, now_s: float, ahead_s: float = 0.0) -> np.ndarray:
        """The subject track's position extrapolated to ``now_s`` + ``ahead_s`` on the
        ground (:func:`chasecam.planning.predict_on_ground`)."""
        s = self.subject
        assert s is not None
        dt = max(0.0, now_s - s.stamp_s) + ahead_s + self.output_delay_s
        return predict_on_ground(s.pos_ned_m, s.vel_ned_m_s, dt, self.ground_fn)

    def _lost_prediction(self, now_s: float, horizon_s: float | None = None) -> np.ndarray:
        """Where the lost subject is thought to be: from where its track was last updated,
        on along its velocity (at most ``subject_speed_max_m_s``) for at most
        ``horizon_s`` (default ``lost_predict_s``). Not the coasting track itself, which
        the tracker extrapolates without end — with whatever velocity a bad start gave it."""
        s = self._last_seen or self.subject
        assert s is not None
        vel = np.array(s.vel_ned_m_s, dtype=float)
        speed = math.hypot(vel[0], vel[1])
        if speed > self.chase.subject_speed_max_m_s:
            vel[:2] *= self.chase.subject_speed_max_m_s / speed
        horizon = self.chase.lost_predict_s if horizon_s is None else horizon_s
        dt = min(max(0.0, now_s - s.stamp_s), horizon)
        return predict_on_ground(s.pos_ned_m, vel, dt, self.ground_fn)

    def _search_target(self, now_s: float) -> np.ndarray | None:
        """Where ACQUIRE looks for a subject it had: its last known position predicted
        on for at most ``search_predict_s``, while it was seen within ``search_predict_s``
        + ``lost_hold_s``; None (turn on the spot) otherwise."""
        s = self._last_seen
        c = self.chase
        if s is None or c.search_predict_s <= 0.0:
            return None
        if now_s - s.stamp_s > c.search_predict_s + c.lost_hold_s:
            return None
        return self._lost_prediction(now_s, c.search_predict_s)

    def _state_nav_hold(self, v: VehicleState, now_s: float) -> None:
        if self.nav_trusted(now_s):
            back = "FOLLOW" if self._subject_fresh(now_s) else "ACQUIRE"
            self._hold = v.pos_ned_m.copy()
            self._set(back, "vehicle position good again: resuming", now_s)
            self._emit(Event(now_s, "nav_resume", "vehicle position good again", "info"))
            return
        assert self._nav_hold is not None
        yaw = v.yaw_rad
        pitch = math.radians(self.chase.search_pitch_deg)
        if self.subject is not None:
            yaw, pitch = framing(v.pos_ned_m, self._predicted(now_s))
        self._send_position(self._nav_hold, yaw, now_s, hold=True)
        self._point(pitch, now_s)

    def _subject_fresh(self, now_s: float) -> bool:
        return self.subject is not None and (
            now_s - self.subject_rx_s <= 0.5
            or (
                now_s - self.beacon_rx_s <= self.chase.beacon_fresh_s
                and now_s - self.subject_rx_s <= self.chase.beacon_fresh_s
            )
        )

    def _state_acquire(self, v: VehicleState, now_s: float) -> None:
        if self._subject_fresh(now_s):
            self._set("FOLLOW", self._following(), now_s)
            self._state_follow(v, now_s)
            return
        fix = self._beacon_fix
        if fix is not None and now_s - fix[0] <= self.chase.beacon_fresh_s:
            self._search_at(v, fix[1], "searching at the subject's beacon fix", now_s)
            return
        target = self._search_target(now_s)
        if target is not None:
            # A subject lost a moment ago is near where it was heading, not around us.
            reason = "searching at the subject's last known position, predicted on"
            self._search_at(v, target, reason, now_s)
            return
        if self._hold is None:
            self._hold = v.pos_ned_m.copy()
        step = math.radians(self.chase.search_yaw_rate_deg_s) / self.chase.setpoint_hz
        if self._last_seen is not None and self.chase.search_predict_s > 0.0:
            self._scan(v, step, now_s)
            return
        self.reason = "searching for the subject: turning on the spot"
        if self._search_yaw is None:
            self._search_yaw = v.yaw_rad
        self._search_yaw = math.remainder(self._search_yaw + step, 2 * math.pi)
        self._send_position(self._hold, self._search_yaw, now_s, hold=True)
        self._point(math.radians(self.chase.search_pitch_deg), now_s)

    def _search_at(self, v: VehicleState, target: np.ndarray, reason: str, now_s: float) -> None:
        """Fly to the cone vantage of ``target`` (NED m) with the camera on it."""
        vantage = cone_vantage(target, v.pos_ned_m, self.chase, self.ground_fn)
        yaw, pitch = framing(v.pos_ned_m, target)
        self.reason = reason
        self._hold = None
        self._search_yaw = None
        self._send_position(vantage, yaw, now_s)
        self._point(pitch, now_s)

    def _scan(self, v: VehicleState, step_rad: float, now_s: float) -> None:
        """Hold and sweep the yaw back and forth about the bearing of the lost subject's
        last prediction, the sector widening from ±90° by ``SCAN_WIDEN_DEG_S`` to a full
        circle (where it is likeliest first, everywhere in the end)."""
        assert self._hold is not None and self._last_seen is not None
        c = self.chase
        pred = self._lost_prediction(now_s, c.search_predict_s)
        centre, pitch = framing(self._hold, pred)
        since = max(0.0, now_s - self._last_seen.stamp_s - c.search_predict_s - c.lost_hold_s)
        half = min(math.pi, math.radians(90.0 + SCAN_WIDEN_DEG_S * since))
        self._scan_rad = (0.0 if self._search_yaw is None else self._scan_rad) + step_rad
        p = self._scan_rad % (4.0 * half)
        offset = p if p < half else 2.0 * half - p if p < 3.0 * half else p - 4.0 * half
        self._search_yaw = math.remainder(centre + offset, 2 * math.pi)
        self.reason = f"searching ±{math.degrees(half):.0f}° about the subject's prediction"
        self._send_position(self._hold, self._search_yaw, now_s, hold=True)
        self._point(pitch, now_s)

    def _state_follow(self, v: VehicleState, now_s: float) -> None:
        if not self._subject_fresh(now_s):
            self._hold = v.pos_ned_m.copy()
            self._set("LOST", "subject not seen: pointing at its prediction", now_s)
            return
        s = self.subject
        assert s is not None
        climbed = -float(v.pos_ned_m[2]) >= 0.9 * self.chase.altitude_m
        if climbed and self.reason.endswith("while climbing"):
            self.reason = self._following()  # the climb is over
        elif (
            not self.reason.endswith("while climbing")
            and self.reason.startswith(_SAYS_WHO)
            and self.reason != self._following()
        ):
            self.reason = self._following()  # another subject, or the group: say so
            self._changed = True
        subj_now = self._predicted(now_s)
        led = self._predicted(now_s, self.chase.lead_s)
        self.shots.observe(s.vel_ned_m_s, now_s)
        ff = None
        own_vel = np.array(s.vel_ned_m_s, dtype=float)  # how the vantage moves, roughly
        if self.shots.plain_cone:
            vantage = cone_vantage(led, v.pos_ned_m, self.chase, self.ground_fn)
            if self.keep_apart is not None:  # a fleet: spread round the subject
                vantage = self.keep_apart.spread(vantage, led, now_s)
            own_vel = vantage_velocity(led, s.vel_ned_m_s, v.pos_ned_m, self.chase, self.ground_fn)
            if self.chase.velocity_feedforward:
                ff = own_vel
                # a short horizon: most of it as a position lead (planning/horizon.py)
                c = self.chase
                jerk, accel = self.fc_shaping or (c.fc_jerk_xy_m_s3, c.fc_accel_xy_m_s2)
                vantage, ff = split_feedforward(vantage, ff, c.feedforward_share, jerk, accel)
        else:
            # about the subject itself (or shot_lead_s ahead): the feed-forward makes up for
            # the position loop's lag
            about = self._predicted(now_s, self.chase.shot_lead_s)
            vantage, shot_ff = self.shots.vantage(about, s.vel_ned_m_s, v.pos_ned_m, now_s)
            ff = shot_ff if self.chase.velocity_feedforward else None
            own_vel = own_vel if shot_ff is None else shot_ff
        yaw, pitch = self._frame(v.pos_ned_m, subj_now, now_s)
        self._send_position(vantage, yaw, now_s, ff, s.stamp_s, own_vel)
        self._point(pitch, now_s)

    def _frame(
        self, camera_ned_m: np.ndarray, subject_ned_m: np.ndarray, now_s: float
    ) -> tuple[float, float]:
        """Yaw and gimbal pitch that put the subject on the desired image point (the centre,
        or a third with lead room: :class:`~chasecam.control.pointing.ImagePoint`)."""
        if self.chase.framing == "centre":
            return framing(camera_ned_m, subject_ned_m)
        vel = self.shots.heading.vel_ne_m_s
        lateral = math.nan if vel is None else lateral_speed_m_s(camera_ned_m, subject_ned_m, vel)
        u = self.image_point.step(lateral, now_s)
        if self.camera_ray is not None:
            ray = self.camera_ray(u, 0.5)
        else:
            ray = ((2.0 * u - 1.0) * math.tan(DEFAULT_HALF_HFOV_RAD), 0.0)
        return aim(camera_ned_m, subject_ned_m, ray)

    # ---------------------------------------------------------------- endings
    def set_chase(self, chase: ChaseConfig) -> None:
        """A new chase config in flight (the operator's ``shot`` command): the shot moves
        to its new vantage without a jump, the framing to its new image point."""
        self.chase = chase
        self.shots.set_config(chase)
        self._bound.speed_m_s = self._apart.speed_m_s = chase.join_speed_m_s
        ip = self.image_point
        ip.mode, ip.switch_m_s, ip.move_s = (
            chase.framing,
            chase.thirds_switch_m_s,
            chase.thirds_move_s,
        )
        self.endings.chase = chase

    def _check_endings(self, v: VehicleState, now_s: float) -> None:
        """End the chase on a low battery (any engaged state) or a subject lost for
        ``lost_action_s`` (while searching); see :mod:`chasecam.control.endings`."""
        again = self.state == "ENDED" and self.ending is not None and self.ending.cause == "lost"
        end = self.endings.battery() if self.state in _BATTERY_ENDS or again else None
        if end is None and self.state in ("ACQUIRE", "LOST") and self._last_seen is not None:
            # counted from the engagement too: a pilot who re-engages after our RTL gets
            # a whole lost_action_s of search before it is asked for again
            end = self.endings.lost(max(self.subject_rx_s, self._engaged_s), now_s)
        if end is None:
            return
        self.ending = end
        self._hold = v.pos_ned_m.copy()
        self._set("ENDED", end.why, now_s)
        self._emit(Event(now_s, f"chase_ended_{end.cause}", end.why, "warning"))
        if end.mode is not None:
            self._emit(CommandRequest(now_s, "set_mode", float(end.mode)))

    def _state_ended(self, v: VehicleState, now_s: float) -> None:
        """Hold where the chase ended, the camera on the subject (or its prediction); a
        lost subject seen again is followed again, a low battery never."""
        end = self.ending
        assert end is not None and self._hold is not None
        if end.cause == "lost" and self._subject_fresh(now_s):
            self.ending = None
            self._set("FOLLOW", "subject seen again: following", now_s)
            self._emit(
                Event(now_s, "subject_back", "subject seen again after the chase ended", "info")
            )
            self._state_follow(v, now_s)
            return
        yaw, pitch = v.yaw_rad, math.radians(self.chase.search_pitch_deg)
        if self._subject_fresh(now_s):
            yaw, pitch = framing(v.pos_ned_m, self._predicted(now_s))
        elif self._last_seen is not None:
            yaw, pitch = framing(
                v.pos_ned_m, self._lost_prediction(now_s, self.chase.search_predict_s)
            )
        self._send_position(self._hold, yaw, now_s, hold=True)
        self._point(pitch, now_s)

    def _state_lost(self, v: VehicleState, now_s: float) -> None:
        if self._subject_fresh(now_s):
            self._set("FOLLOW", "subject re-acquired", now_s)
            self._state_follow(v, now_s)
            return
        if now_s - self._since > self.chase.lost_hold_s or self.subject is None:
            self._search_yaw = v.yaw_rad
            self._set("ACQUIRE", "subject lost: searching", now_s)
            self._emit(
                Event(now_s, "subject_lost", "subject lost: holding and searching", "warning")
            )
            return
        pred = self._lost_prediction(now_s)
        yaw, pitch = framing(v.pos_ned_m, pred)
        holding = now_s - self._since >= self.chase.lost_predict_s
        if not holding:
            # Predict: fly on to the prediction's vantage; hold where this phase ends.
            target = cone_vantage(pred, v.pos_ned_m, self.chase, self.ground_fn)
            self._hold = v.pos_ned_m.copy()
        else:
            assert self._hold is not None
            target = self._hold
        self._send_position(target, yaw, now_s, hold=holding)
        self._point(pitch, now_s)

    # --------------------------------------------------------------- operator
    def operator_stop(self, now_s: float) -> list[Output]:
        """The operator stops the chase: one last target (hold where the vehicle is), then
        no more commands until the operator (or the pilot, leaving GUIDED and coming back)
        engages again. Returns what to publish."""
        self._out = []
        v = self.vehicle
        if self.state not in _ENGAGED:
            return []
        if v is not None and v.custom_mode == GUIDED:
            safe = self.envelope.clamp(v.pos_ned_m)
            if safe is not None and math.isfinite(v.yaw_rad):
                self._emit(Setpoint(now_s, safe, v.yaw_rad, np.zeros(3)))
        self._yield("stopped by the operator: holding", now_s)
        self._report(now_s)
        return self._out

    def operator_engage(self, now_s: float) -> tuple[list[Output], str]:
        """The operator engages the chase with the vehicle already flying in GUIDED.

        Returns (what to publish, "" if engaged, else why not)."""
        self._out = []
        v = self.vehicle
        if self.state in _ENGAGED:
            return [], f"already engaged ({self.state})"
        if v is None or now_s - self.vehicle_rx_s > LINK_TIMEOUT_S:
            return [], "no vehicle telemetry"
        if v.custom_mode != GUIDED:
            return [], "the vehicle is not in GUIDED"
        if v.system_status == MAV_STATE_CRITICAL:
            return [], "the flight controller reports a failsafe"
        if not self._airborne(v):
            return [], f"not flying above {self.consent.engage_alt_min_m:g} m"
        if self.envelope.not_ready():
            return [], self.envelope.not_ready()
        self.operator_mode = None
        self._engage(v, now_s, "engaged by the operator")
        self._report(now_s)
        return self._out, ""

    # --------------------------------------------------------------- helpers
    def _send_position(
        self,
        pos: np.ndarray,
        yaw: float,
        now_s: float,
        vel: np.ndarray | None = None,
        source_stamp_s: float | None = None,
        own_vel: np.ndarray | None = None,
        hold: bool = False,
    ) -> None:
        """Send ``pos`` (with feed-forward ``vel``; ``own_vel`` how the target itself moves,
        default ``vel``) through the step bound (not a ``hold``: where the vehicle is to
        stay), the fleet's keep-out and the envelope."""
        own = vel if own_vel is None else own_vel
        here = None if self.vehicle is None else self.vehicle.pos_ned_m
        planned_pos = pos
        pos, moved = self._bound.apply(pos, own, now_s, free=hold, start_ned_m=here)
        if moved is not None:
            # a bound target carries no feed-forward: it moves as the bound moves it, and
            # the estimate's velocity (a new track's first one can point anywhere) would
            # fly the vehicle off with no position error left to pull it back
            vel = None
            if self.ground_fn is not None:  # at the planned height above the ground
                g_at = self.ground_fn(float(pos[0]), float(pos[1]))
                g_planned = self.ground_fn(float(planned_pos[0]), float(planned_pos[1]))
                pos[2] = planned_pos[2] - (g_at - g_planned)
        if self.keep_apart is not None:  # a fleet's peers (planning/separation.py)
            pushed, vel = self.keep_apart.apply(pos, vel, self.vehicle, now_s)
            pos = self._let_go(pos, pushed, now_s)
        v = self.vehicle
        subj = self.subject.pos_ned_m if self.subject is not None else None
        planned = None
        if v is not None and math.isfinite(yaw):
            planned = self.envelope.plan(pos, vel, v.pos_ned_m, now_s, v.vel_ned_m_s, subj)
        if planned is None:
            self._emit(
                Event(
                    now_s,
                    "setpoint_invalid",
                    "planner produced a non-finite target; holding",
                    "error",
                )
            )
            if v is None:
                return
            planned = self.envelope.plan(v.pos_ned_m, None, v.pos_ned_m, now_s, v.vel_ned_m_s)
            yaw = v.yaw_rad
            if planned is None or not math.isfinite(yaw):
                return
        self._emit(Setpoint(now_s, planned.pos_ned_m, yaw, planned.vel_ned_m_s, source_stamp_s))

    def _let_go(self, pos: np.ndarray, pushed: np.ndarray, now_s: float) -> np.ndarray:
        """A peer's push (``pushed - pos``) let go without a jump: it grows at once (the
        keep-out is safety) and shrinks at most ``join_speed_m_s`` (a peer lost, or gone
        its own way); the target held out is kept out of every keep-out still there."""
        assert self.keep_apart is not None
        push = pushed - pos
        held = self._apart.current(now_s)
        out = pushed
        if held is not None and math.hypot(held[0], held[1]) > math.hypot(push[0], push[1]):
            out, _ = self.keep_apart.apply(pos + held, None, self.vehicle, now_s)
        left = out - pos
        if math.hypot(left[0], left[1]) > 1e-6 and np.all(np.isfinite(left)):
            self._apart.hold(left, now_s)
        else:
            self._apart.cancel()
        return out

    def _point(self, pitch_rad: float, now_s: float) -> None:
        """Command the gimbal's pitch toward ``pitch_rad`` through the slew limit."""
        self._emit(GimbalCommand(now_s, self._slew.step(pitch_rad, now_s)))

    def _ask(self, kind: str, value: float, now_s: float) -> None:
        self._awaiting = kind
        self._retry_at = now_s + RETRY_S
        self._emit(CommandRequest(now_s, kind, value))

    def _yield(self, why: str, now_s: float = math.nan) -> None:
        t = now_s if math.isfinite(now_s) else (self.vehicle.stamp_s if self.vehicle else 0.0)
        self._set("YIELD", why, t)
        self._emit(Event(t, "yield", f"stopped commanding: {why}", "warning"))

    def _following(self) -> str:
        """What FOLLOW is doing: the subject, why it was chosen, or the group framed."""
        s = self.subject
        if s is None:
            return "following the subject"
        if s.track_id == GROUP_ID:
            return f"subject ambiguous: {self._group_n} candidates: framing the group"
        why = f" ({self.subject_why})" if self.subject_why else ""
        return f"following track {s.track_id}{why}"

    def _set(self, state: str, reason: str, now_s: float) -> None:
        if state != self.state:
            self._since = now_s
            self._changed = True
        self.state = state
        self.reason = reason

    def _emit(self, msg: Output) -> None:
        self._out.append(msg)

    def _report(self, now_s: float) -> None:
        if self._changed:
            sid = self.subject.track_id if self.subject is not None else None
            self._out.append(SupervisorState(now_s, self.state, self.reason, sid))
            self._changed = False


def _group(cands: tuple[Track, ...], stamp_s: float) -> Track:
    """The candidates' centroid as one track: the mean state, the mean covariance plus
    the candidates' spread."""
    X = np.array([c.state for c in cands])
    mean = X.mean(axis=0)
    D = X - mean
    cov = np.mean([c.cov for c in cands], axis=0) + D.T @ D / len(cands)
    return Track(stamp_s, GROUP_ID, mean, cov, "confirmed", True)
