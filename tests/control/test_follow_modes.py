"""The GPS follow-me baselines in the supervisor: beacon (AP_Follow in the companion) and
fc-follow (FOLL_* written, the flight controller's FOLLOW engaged, then only watched)."""

import math

import numpy as np
from builders import vehicle

from chasecam.control import ConsentConfig, Supervisor
from chasecam.control.follow_modes import FOLLOW, BeaconFollow, FcFollow
from chasecam.follow_law import FollowParams, LeadTracker
from chasecam.msgs import CommandRequest, CommandResult, Event, GimbalCommand, Setpoint
from chasecam.planning import ChaseConfig, Envelope, EnvelopeConfig

CHASE = ChaseConfig(altitude_m=12.0, elevation_deg=35.0)


def _sup(mode, mode_changes=True):
    sup = Supervisor(
        CHASE,
        Envelope(EnvelopeConfig(fence_radius_m=100.0, fence_margin_m=5.0)),
        consent=ConsentConfig(takeoff=True, mode_changes=mode_changes),
    )
    sup.follow_mode = mode
    return sup


def _flying(sup, t=0.0, mode=4, pos=(0.0, 0.0)):
    out = []
    for _ in range(5):
        sup.on_vehicle(vehicle(t, mode=mode, alt=12.0, armed=True, landed=False, pos_ne=pos), t)
        out += sup.tick(t)
        t += 0.1
    return t, out


def test_beacon_flies_ardupilots_follow_law_as_guided_velocity_targets():
    bf = BeaconFollow(CHASE)
    sup = _sup(bf)
    t, _ = _flying(sup)
    assert sup.state == "ACQUIRE"  # engaged, no phone fix yet
    lead = np.array([20.0, 0.0, -1.0])
    vel = np.array([0.0, 1.5, 0.0])
    bf.on_fix(lead, vel, None, t)
    t, out = _flying(sup, t)
    sps = [m for m in out if isinstance(m, Setpoint)]
    assert sup.state == "FOLLOW"
    assert sps and all(s.velocity_only for s in sps)
    # the offset is the cone's, fixed at engagement: at 12 m, 11 m above the phone, on the
    # 35° cone (11 / tan 35° back toward us)
    ofs = bf.lead.offset
    back = 11.0 / math.tan(math.radians(35.0))
    assert abs(-ofs[2] - 11.0) < 0.01 and abs(ofs[0] + back) < 0.01 and abs(ofs[1]) < 0.01
    # the same command as the law gives (the vehicle's FOLLOW runs these very functions)
    ref = LeadTracker(FollowParams(ofs_ned_m=tuple(ofs)))
    ref.on_report(t - 0.5, lead, vel, None)
    want, yaw, _ = ref.command(t - 0.1, np.array([0.0, 0.0, -12.0]), 0.1)
    np.testing.assert_allclose(sps[-1].vel_ned_m_s, want, atol=1e-9)
    assert abs(sps[-1].yaw_rad - yaw) < 1e-9 and abs(yaw) < 0.1  # facing the lead (north)
    assert want[1] > 1.4  # the lead's velocity is the baseline
    pitch = [m for m in out if isinstance(m, GimbalCommand)][-1].pitch_rad
    assert pitch < 0.0  # the camera on the (projected) fix


def test_beacon_holds_with_a_zero_velocity_when_the_fix_is_stale_or_too_far():
    bf = BeaconFollow(CHASE)
    sup = _sup(bf)
    t, _ = _flying(sup)
    bf.on_fix(np.array([20.0, 0.0, -1.0]), np.zeros(3), None, t)
    t, _ = _flying(sup, t)
    assert sup.state == "FOLLOW"
    t, out = _flying(sup, t + 3.5)  # AP_Follow: no update for 3 s → no estimate
    assert sup.state == "LOST"
    sps = [m for m in out if isinstance(m, Setpoint)]
    assert sps and np.allclose(sps[-1].vel_ned_m_s, 0.0)
    bf.on_fix(np.array([520.0, 0.0, -1.0]), np.zeros(3), None, t)  # a 500 m glitch
    t, out = _flying(sup, t)
    assert sup.state == "LOST"  # beyond FOLL_DIST_MAX: refused, hold
    bf.on_fix(np.array([22.0, 0.0, -1.0]), np.zeros(3), None, t)
    _flying(sup, t)
    assert sup.state == "FOLLOW"


def test_beacon_velocity_targets_stay_inside_the_envelope():
    bf = BeaconFollow(CHASE)
    sup = _sup(bf)
    t, _ = _flying(sup, pos=(90.0, 0.0))
    # the lead runs out of the 95 m fence northward at 8 m/s
    bf.on_fix(np.array([110.0, 0.0, -1.0]), np.array([8.0, 0.0, 0.0]), None, t)
    t, out = _flying(sup, t, pos=(90.0, 0.0))
    sp = [m for m in out if isinstance(m, Setpoint)][-1]
    ahead = np.array([90.0, 0.0, -12.0]) + 3.0 * sp.vel_ned_m_s
    assert sup.envelope.contains(ahead) and sup.envelope.contains(sp.pos_ned_m)
    assert sp.vel_ned_m_s[0] < 8.0 * 0.3  # cut to what ends at the fence


def _run_fc(fc, sup, t, accept=True, steps=40, mode=4):
    asked, out_all = [], []
    for _ in range(steps):
        sup.on_vehicle(vehicle(t, mode=mode, alt=12.0, armed=True, landed=False), t)
        out = sup.tick(t)
        out_all += out
        for m in out:
            if isinstance(m, CommandRequest):
                asked.append((m.kind, m.name, m.value))
                if accept:
                    sup.on_command_result(CommandResult(t, m.kind, True, 0))
                if m.kind == "set_mode" and accept:
                    mode = int(m.value)
        t += 0.1
    return t, asked, out_all, mode


def test_fc_follow_writes_foll_params_then_switches_to_follow_then_only_watches():
    fc = FcFollow(CHASE, mode_changes=True, phone_sysid=42)
    sup = _sup(fc)
    t, _ = _flying(sup)
    fc.on_fix(np.array([20.0, 0.0, -1.0]), None, None, t)
    t, asked, _, mode = _run_fc(fc, sup, t)
    names = [n for k, n, _ in asked if k == "set_param"]
    assert names[:2] == ["FOLL_ENABLE", "FOLL_SYSID"]
    assert set(names) >= {"FOLL_OFS_X", "FOLL_OFS_Y", "FOLL_OFS_Z", "FOLL_OFS_TYPE",
                          "FOLL_YAW_BEHAVE", "FOLL_ALT_TYPE", "FOLL_OPTIONS"}  # fmt: skip
    vals = {n: v for k, n, v in asked if k == "set_param"}
    assert vals["FOLL_SYSID"] == 42 and vals["FOLL_OPTIONS"] == 1 and vals["FOLL_OFS_Z"] == -11.0
    assert asked[-1] == ("set_mode", "", float(FOLLOW)) and mode == FOLLOW
    # watching: in FOLLOW, not a setpoint nor a gimbal command (the mount follows the lead)
    t, asked, out, _ = _run_fc(fc, sup, t, mode=FOLLOW, steps=20)
    assert sup.state == "FOLLOW" and "watching" in sup.reason and not asked
    assert not [m for m in out if isinstance(m, (Setpoint, GimbalCommand))]
    # the pilot takes over (LOITER): yield, as in every mode
    _run_fc(fc, sup, t, mode=5, steps=2)
    assert sup.state == "YIELD"


def test_fc_follow_without_consent_holds_and_says_what_to_set():
    fc = FcFollow(CHASE, mode_changes=False, phone_sysid=42)
    sup = _sup(fc, mode_changes=False)
    t, out = _flying(sup)
    fc.on_fix(np.array([20.0, 0.0, -1.0]), None, None, t)
    t, asked, more, mode = _run_fc(fc, sup, t)
    out += more
    assert not asked and mode == 4
    errs = [m for m in out if isinstance(m, Event) and m.kind == "consent"]
    assert len(errs) == 1 and "consent.mode_changes: true" in errs[0].text
    assert sup.state == "ACQUIRE" and any(isinstance(m, Setpoint) for m in out)  # holding


def test_fc_follow_retries_a_refused_parameter_write():
    fc = FcFollow(CHASE, mode_changes=True, phone_sysid=42)
    sup = _sup(fc)
    t, _ = _flying(sup)
    fc.on_fix(np.array([20.0, 0.0, -1.0]), None, None, t)
    t, asked, out, _ = _run_fc(fc, sup, t, accept=False, steps=3)
    assert asked == [("set_param", "FOLL_ENABLE", 1.0)]
    sup.on_command_result(CommandResult(t, "set_param", False, None, "FOLL_ENABLE: echoed 0"))
    t, asked, out, _ = _run_fc(fc, sup, t, accept=False, steps=25)
    assert asked[0] == ("set_param", "FOLL_ENABLE", 1.0)  # asked again after RETRY_S
    assert any(isinstance(m, Event) and "refused" in m.text for m in out)
