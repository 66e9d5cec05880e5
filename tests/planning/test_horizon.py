"""Short-horizon guided targets: the led position makes up for the share of the velocity
not fed forward, judged by ArduPilot's own shaping (the simulated vehicle's port of
AC_Math/control.cpp), and the link reads the limits it needs from the flight controller."""

import math

import numpy as np
import pytest
from link_rig import Rig

from chasecam.link.fc_params import FcParams
from chasecam.planning.horizon import shaping_lead_m, split_feedforward
from chasecam.sim.vehicle.shaping import shape_pos_vel_accel_xy, sqrt_controller


def _desired_lag_m(speed, share, jerk, accel, lead=True, seconds=30.0):
    """How far AC_PosControl's desired trajectory trails a vantage moving at ``speed``
    along x, when fed the split target at 10 Hz (the target moving on with its sent
    velocity between messages, as posvelaccel_control_run does)."""
    dt = 0.01
    pd, vd, ad = [0.0, 0.0], [speed, 0.0], [0.0, 0.0]
    tgt_p = tgt_v = None
    for k in range(int(seconds / dt)):
        t = k * dt
        if k % 10 == 0:
            p, v = split_feedforward(
                np.array([speed * t, 0.0, -12.0]),
                np.array([speed, 0.0, 0.0]),
                share if lead else 1.0,
                jerk,
                accel,
            )
            if not lead:
                v[:2] *= share
            tgt_p, tgt_v = p[:2].copy(), v[:2].copy()
        for i in range(2):
            pd[i] += vd[i] * dt + 0.5 * ad[i] * dt * dt
            vd[i] += ad[i] * dt
        ad = list(
            shape_pos_vel_accel_xy(
                (tgt_p[0], tgt_p[1]),
                (tgt_v[0], tgt_v[1]),
                (0.0, 0.0),
                tuple(pd),
                tuple(vd),
                tuple(ad),
                100.0,
                accel,
                jerk,
                dt,
                False,
            )  # fmt: skip
        )
        tgt_p = tgt_p + tgt_v * dt
    return speed * seconds - pd[0], vd[0]


@pytest.mark.parametrize(
    ("speed", "accel"),
    [(1.5, 5.0), (6.0, 5.0), (1.0, 2.5), (4.0, 2.5)],  # the last: more than the lead can carry
)
def test_the_led_target_keeps_the_desired_trajectory_on_the_vantage(speed, accel):
    lag, vel = _desired_lag_m(speed, 0.3, 5.0, accel)
    assert abs(lag) < 0.1 + 0.05 * speed, lag  # a 10 Hz target steps by 0.1 s of speed
    assert vel == pytest.approx(speed, abs=0.05)
    unled, _ = _desired_lag_m(speed, 0.3, 5.0, accel, lead=False)
    assert unled > 5 * abs(lag) and unled > 0.5, (unled, lag)


def test_the_lead_inverts_the_square_root_controller():
    for accel in (2.5, 5.0):
        kpv, lim = 0.5 * 5.0 / accel, 0.5 * accel
        for u in (0.2, 1.0, 2.0, 4.0, 8.0):
            e = shaping_lead_m(u, 5.0, accel)
            assert sqrt_controller(e, kpv, lim, 0.0) == pytest.approx(u, rel=1e-9)


def test_full_share_or_a_standing_vantage_is_sent_unchanged():
    p, v = np.array([1.0, 2.0, -12.0]), np.array([1.5, -0.5, 0.2])
    p1, v1 = split_feedforward(p, v, 1.0, 5.0, 2.5)
    assert np.array_equal(p1, p) and np.array_equal(v1, v)
    p0, v0 = split_feedforward(p, np.zeros(3), 0.3, 5.0, 2.5)
    assert np.array_equal(p0, p) and np.array_equal(v0, np.zeros(3))
    p3, v3 = split_feedforward(p, v, 0.3, 5.0, 2.5)
    assert v3[2] == v[2] and p3[2] == p[2]  # only the horizontal part is split
    assert np.allclose(v3[:2], 0.3 * v[:2])
    along = (p3[:2] - p[:2]) / np.linalg.norm(p3[:2] - p[:2])
    assert np.allclose(along, v[:2] / np.linalg.norm(v[:2]))


class _ParamValue:
    def __init__(self, name, value):
        self.param_id = name.encode()
        self.param_value = value


def test_the_flight_controllers_limits_are_taken_only_when_sane():
    fc = FcParams()
    assert fc.due(0.0) == ["PSC_JERK_XY", "WPNAV_ACCEL"]
    assert fc.due(1.0) == []  # asked again only after RETRY_S
    fc.handle(_ParamValue("PSC_JERK_XY", math.nan))
    fc.handle(_ParamValue("WPNAV_ACCEL", 1e6))  # cm/s²: 10 km/s², not a real value
    fc.handle(_ParamValue("PSC_POSXY_P", 1.0))
    assert fc.shaping() is None
    fc.handle(_ParamValue("PSC_JERK_XY", 5.0))
    assert fc.due(2.5) == ["WPNAV_ACCEL"]
    fc.handle(_ParamValue("WPNAV_ACCEL", 500.0))
    assert fc.shaping() == (5.0, 5.0)
    assert fc.due(10.0) == []


def test_the_link_reads_the_limits_from_the_simulated_vehicle():
    rig = Rig()
    rig.vehicle.set_param("WPNAV_ACCEL", 400.0)
    rig.run(3.0)
    assert rig.link.fc_params.shaping() == (5.0, 4.0)


def test_the_supervisor_sends_the_share_and_leads_the_rest():
    from test_chase import _climbing, _runner, _state  # noqa: PLC0415

    from chasecam.control import ConsentConfig
    from chasecam.control.supervisor import Supervisor
    from chasecam.msgs import Setpoint
    from chasecam.planning import ChaseConfig, Envelope, EnvelopeConfig

    def first_follow_setpoint(share):
        sup = Supervisor(
            ChaseConfig(altitude_m=12.0, feedforward_share=share),
            Envelope(EnvelopeConfig()),
            consent=ConsentConfig(takeoff=True),
        )
        t = _climbing(sup, 3.0)
        sup.on_tracks(_runner(t), t)
        sup.tick(t)
        # the first targets come from where the vehicle is at join_speed_m_s
        # (planning/join.py): compared 4 s on, both caught up and sent as planned
        for _ in range(40):
            t += 0.1
            sup.on_vehicle(_state(t, 6.5), t)
            sup.on_tracks(_runner(t), t)
            sp = next(m for m in sup.tick(t) if isinstance(m, Setpoint))
        assert sp.vel_ned_m_s is not None, "still bound"
        return sp

    full, short = first_follow_setpoint(1.0), first_follow_setpoint(0.3)
    # the config's PSC_JERK_XY 5 and WPNAV_ACCEL 2.5: the lead's linear section carries
    # 1.25 m/s of the runner's 5 (not 0.7 × 5), the rest is fed forward
    assert np.allclose(short.vel_ned_m_s, [5.0 - 1.25, 0.0, 0.0])
    assert np.allclose(full.vel_ned_m_s, [5.0, 0.0, 0.0])
    lead = shaping_lead_m(1.25, 5.0, 2.5)
    assert lead == pytest.approx(1.25)
    assert np.allclose(short.pos_ned_m - full.pos_ned_m, [lead, 0.0, 0.0])


def test_a_walkers_share_is_as_configured_within_the_linear_section():
    p, v = split_feedforward(np.zeros(3), np.array([1.5, 0.0, 0.0]), 0.3, 5.0, 5.0)
    assert v[0] == pytest.approx(0.45) and p[0] == pytest.approx(1.05 / 0.5)
