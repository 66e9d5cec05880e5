"""Consent and engagement: the supervisor never arms, takes off or changes mode by itself
unless allowed; the pilot engages it with GUIDED; it resumes after telemetry gaps and
holds when the camera goes."""

from builders import GUIDED, LOITER, STABILIZE, flying, subject_tracks, supervisor, vehicle

from chasecam.control import ConsentConfig
from chasecam.msgs import CommandRequest, Event, GimbalCommand, Setpoint


def _run(sup, states, t0=0.0, dt=0.1, frames=True):
    """Feed ``states(t)`` for a while; return every output and the end time."""
    out, t = [], t0
    for _ in range(states.steps):
        sup.on_vehicle(states(t), t)
        if frames:
            sup.on_frame(t)
        out += sup.tick(t)
        t = round(t + dt, 6)
    return out, t


class Seq:
    def __init__(self, fn, steps):
        self.fn, self.steps = fn, steps

    def __call__(self, t):
        return self.fn(t)


def test_without_consent_a_landed_vehicle_with_a_fix_gets_no_command_and_no_setpoint():
    sup = supervisor()
    out, _ = _run(sup, Seq(lambda t: vehicle(t, mode=STABILIZE), 50))
    assert sup.state == "STANDBY"
    assert "switch to GUIDED" in sup.reason
    assert not [m for m in out if isinstance(m, CommandRequest | Setpoint | GimbalCommand)]


def test_guided_on_the_ground_or_during_the_pilots_take_off_does_not_engage():
    sup = supervisor()
    out, t = _run(sup, Seq(lambda t: vehicle(t, mode=GUIDED), 10))
    assert sup.state == "STANDBY" and "on the ground" in sup.reason
    # ArduPilot reports MAV_LANDED_STATE_TAKEOFF (3) while its NAV_TAKEOFF climbs.
    out, t = _run(sup, Seq(lambda t: flying(t, alt=5.0, landed_state=3), 10), t)
    assert sup.state == "STANDBY"
    assert not [m for m in out if isinstance(m, Setpoint | CommandRequest)]


def test_the_pilot_engages_with_guided_then_loiter_yields_and_guided_re_engages():
    sup = supervisor()
    _, t = _run(sup, Seq(lambda t: flying(t, mode=LOITER), 10))
    assert sup.state == "STANDBY"
    out, t = _run(sup, Seq(lambda t: flying(t), 5), t)
    assert sup.state == "ACQUIRE"
    assert any(isinstance(m, Event) and m.kind == "engaged" for m in out)
    assert [m for m in out if isinstance(m, Setpoint)]
    sup.on_tracks(subject_tracks(t), t)
    out, t = _run(sup, Seq(lambda t: flying(t), 3), t)
    assert sup.state == "FOLLOW"
    out, t = _run(sup, Seq(lambda t: flying(t, mode=LOITER), 20), t)
    assert sup.state == "YIELD"
    assert not [m for m in out[1:] if isinstance(m, Setpoint)]
    out, t = _run(sup, Seq(lambda t: flying(t), 5), t)
    assert sup.state in ("ACQUIRE", "FOLLOW", "LOST")
    assert any(isinstance(m, Event) and "re-engaged" in m.text for m in out)
    assert [m for m in out if isinstance(m, Setpoint)]
    assert not [m for m in out if isinstance(m, CommandRequest)]


def test_a_telemetry_gap_mid_follow_stops_commanding_and_resumes_when_it_returns():
    sup = supervisor(ConsentConfig(takeoff=True))
    _, t = _run(sup, Seq(lambda t: flying(t), 5))
    sup.on_tracks(subject_tracks(t), t)
    _, t = _run(sup, Seq(lambda t: flying(t), 3), t)
    assert sup.state == "FOLLOW"
    quiet = []
    for k in range(50):  # 5 s without telemetry: silent once LINK_TIMEOUT_S (3 s) has passed
        sup.on_frame(t)
        out = sup.tick(t)
        quiet += out if k > 30 else []
        t = round(t + 0.1, 6)
    assert sup.state == "WAIT_LINK"
    assert not [m for m in quiet if isinstance(m, Setpoint | CommandRequest)]
    out, t = _run(sup, Seq(lambda t: flying(t), 5), t)
    assert sup.state in ("ACQUIRE", "FOLLOW", "LOST")
    assert [m for m in out if isinstance(m, Setpoint)]
    assert not [m for m in out if isinstance(m, CommandRequest)]  # no arming, no take-off


def test_a_restarted_companion_picks_up_a_flying_vehicle_without_arming_or_taking_off():
    sup = supervisor(ConsentConfig(takeoff=True))
    out, _ = _run(sup, Seq(lambda t: flying(t, pos_ne=(30.0, -4.0)), 10))
    assert sup.state == "ACQUIRE"
    assert not [m for m in out if isinstance(m, CommandRequest)]
    sps = [m for m in out if isinstance(m, Setpoint)]
    assert sps and abs(sps[0].pos_ned_m[0] - 30.0) < 1e-9 and abs(sps[0].pos_ned_m[1] + 4.0) < 1e-9


def test_with_the_take_off_key_it_asks_for_guided_arm_and_take_off():
    sup = supervisor(ConsentConfig(takeoff=True))
    out, _ = _run(sup, Seq(lambda t: vehicle(t, mode=STABILIZE), 3))
    assert [m.kind for m in out if isinstance(m, CommandRequest)] == ["set_mode"]


def test_no_frames_while_engaged_holds_points_at_the_prediction_and_says_so():
    sup = supervisor()
    sup.camera_watch = True
    _, t = _run(sup, Seq(lambda t: flying(t), 5))
    sup.on_tracks(subject_tracks(t, n=25.0), t)
    _, t = _run(sup, Seq(lambda t: flying(t), 3), t)
    assert sup.state == "FOLLOW"
    out, t = _run(sup, Seq(lambda t: flying(t), 15), t, frames=False)
    assert sup.state == "CAMERA_LOST"
    assert any(isinstance(m, Event) and m.kind == "camera_lost" for m in out)
    held = [m for m in out if isinstance(m, Setpoint)][-1]
    assert abs(held.pos_ned_m[0]) < 0.01 and abs(held.pos_ned_m[1]) < 0.01  # holds here
    assert abs(held.yaw_rad) < 0.05  # looking north, at the subject's prediction
    out, t = _run(sup, Seq(lambda t: flying(t), 3), t)
    assert sup.state != "CAMERA_LOST"
    assert any(isinstance(m, Event) and m.kind == "camera_back" for m in out)
