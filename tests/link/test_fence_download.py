"""The FC's fence over the mission protocol: a ground station uploads it to the simulated
vehicle, the companion's link downloads it; the vehicle enforces it (FENCE_TYPE 4)."""

from __future__ import annotations

import numpy as np
import pytest
from link_rig import HOME, Rig
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from chasecam.msgs import topics as T
from chasecam.msgs.fence import POLYGON_VERTEX_INCLUSION, FenceItem
from chasecam.sim.config import FenceItemConfig
from chasecam.sim.fence_upload import GCS_FENCE_LINK, fence_items, upload_fence
from chasecam.sim.vehicle import modes as M

HOME_LLA = (HOME.lat_deg, HOME.lon_deg, HOME.alt_amsl_m)
HEX = FenceItemConfig(
    kind="polygon_inclusion", vertices=[(40, -40), (40, 40), (-40, 40), (-40, -40)]
)
ZONE = FenceItemConfig(kind="circle_exclusion", centre=(20, 0), radius_m=5)


def rig_with_fence(*items: FenceItemConfig, **params: float) -> Rig:
    r = Rig()
    for k, v in {"FENCE_ENABLE": 1, "FENCE_TYPE": 4, **params}.items():
        r.vehicle.set_param(k, float(v))
    upload_fence(r.vehicle, fence_items(list(items), HOME_LLA))
    return r


def test_the_uploaded_fence_is_downloaded_item_for_item_by_the_companion() -> None:
    r = rig_with_fence(HEX, ZONE)
    got = []
    r.bus.subscribe(T.FC_FENCE, got.append)
    r.link.fence.enabled = True
    r.run(3.0)
    assert len(got) == 1 and got[0].error == ""
    fc = got[0]
    assert fc.enabled and fc.type_bits == 4 and fc.params["FENCE_MARGIN"] == 2.0
    assert [i.command for i in fc.items] == [5001] * 4 + [5004]
    assert fc.items == tuple(r.vehicle.fence_store.items)
    assert fc.items[4].param1 == pytest.approx(5.0)


def test_a_vehicle_that_does_not_answer_is_reported_and_asked_until_it_does() -> None:
    r = rig_with_fence(HEX)
    got = []
    r.bus.subscribe(T.FC_FENCE, got.append)
    r.link.fence.enabled = True
    store = r.vehicle.fence_store
    answer = store.handle
    store.handle = lambda v, msg: getattr(msg, "mission_type", None) == 1  # mute
    r.run(8.0)
    assert len(got) == 1 and "no answer" in got[0].error  # said once, after 5 tries
    store.handle = answer  # the radio comes back
    r.run(3.0)
    assert len(got) == 2 and got[1].error == "" and len(got[1].items) == 4


def test_bad_items_are_refused_with_arducopters_results() -> None:
    r = Rig()
    bad = [FenceItem(POLYGON_VERTEX_INCLUSION, -31.98, 115.82, 4.0)] * 3  # 3 of a 4-gon
    with pytest.raises(ValueError, match="MAV_MISSION_ERROR"):
        upload_fence(r.vehicle, bad)
    with pytest.raises(ValueError, match="MAV_MISSION_UNSUPPORTED"):
        upload_fence(r.vehicle, [FenceItem(16, -31.98, 115.82, 0.0)])  # a waypoint
    assert r.vehicle.fence_store.items == []
    assert GCS_FENCE_LINK not in r.vehicle.channels


def test_a_guided_target_outside_the_polygon_is_rejected_and_a_breach_sends_rtl() -> None:
    r = rig_with_fence(HEX, ZONE, FENCE_ACTION=1)
    v = r.vehicle
    assert v.fence_store.breached(np.array([50.0, 0.0, -10.0]))
    assert v.fence_store.breached(np.array([20.0, 1.0, -10.0]))  # in the zone
    assert not v.fence_store.breached(np.array([0.0, 0.0, -10.0]))
    r.run(1.0)
    assert r.command("set_mode", float(M.GUIDED)).accepted
    assert r.command("arm", 1.0).accepted
    assert r.command("takeoff", 10.0, seconds=12.0).accepted
    from chasecam.sim.vehicle.guided import outside_fence

    assert outside_fence(v, np.array([60.0, 0.0, -10.0]))
    # fly it out through the fence by a velocity target: the fence check catches it
    msg = mavlink.MAVLink_set_position_target_local_ned_message(
        0, 1, 1, mavlink.MAV_FRAME_LOCAL_NED, 3527, 0, 0, 0, 8.0, 0, 0, 0, 0, 0, 0, 0
    )
    gcs = mavlink.MAVLink(None, srcSystem=1, srcComponent=191)
    for _ in range(100):
        v.receive(msg.pack(gcs))
        r.run(0.1)
        if v.mode != M.GUIDED:
            break
    assert v.mode == M.RTL
    assert "Polygon fence breached" in v.statustexts
