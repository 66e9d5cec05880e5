"""The simulated vehicle keeps one MAVLink channel per link, as ArduPilot's GCS_MAVLINK."""

from __future__ import annotations

import numpy as np
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from chasecam.sim.vehicle import Home, SimVehicle

HOME = Home(-35.363261, 149.165230, 584.0)


def _client(sysid: int, compid: int) -> mavlink.MAVLink:
    return mavlink.MAVLink(None, srcSystem=sysid, srcComponent=compid)


def _parse(packets: list[bytes]) -> list[mavlink.MAVLink_message]:
    p = mavlink.MAVLink(None)
    return [m for pkt in packets for m in p.parse_buffer(pkt) or []]


def _types(packets: list[bytes]) -> list[str]:
    return [m.get_type() for m in _parse(packets)]


def _run(v: SimVehicle, seconds: float) -> dict[int, list[bytes]]:
    out: dict[int, list[bytes]] = {k: [] for k in v.channels}
    for _ in range(round(seconds / 0.01)):
        v.step(0.01)
        for k, pkts in v.drain_links().items():
            out[k] += pkts
    return out


def test_each_link_has_its_own_streams_sequence_and_replies():
    v = SimVehicle(HOME, np.random.default_rng(0), links=(0, 1))
    gcs, comp = _client(255, 190), _client(1, 191)
    v.receive(comp.command_long_encode(1, 1, 511, 0, 30, 20000, 0, 0, 0, 0, 0).pack(comp), link=1)
    v.receive(gcs.request_data_stream_encode(1, 1, 0, 1, 1).pack(gcs), link=0)
    v.receive(gcs.command_long_encode(1, 1, 511, 0, 30, 1e6, 0, 0, 0, 0, 0).pack(gcs), link=0)
    acks = {k: _types(v.drain_packets(k)) for k in (0, 1)}
    assert acks == {0: ["COMMAND_ACK"], 1: ["COMMAND_ACK"]}
    out = _run(v, 1.99)
    assert _types(out[1]).count("ATTITUDE") == 100  # 50 Hz on the companion's link
    assert _types(out[0]).count("ATTITUDE") == 2  # 1 Hz on the ground station's
    assert "GLOBAL_POSITION_INT" not in _types(out[1])
    seqs = [m.get_seq() for m in _parse(out[0])]
    assert seqs == [(seqs[0] + i) % 256 for i in range(len(seqs))]  # no gaps: its own sequence


def test_a_link_that_sends_nothing_is_obeyed_but_gets_no_replies_and_no_streams():
    v = SimVehicle(HOME, np.random.default_rng(0))  # one channel, link 0 (lockstep)
    tester = _client(255, 190)
    v.receive(tester.command_long_encode(1, 1, 511, 0, 30, 20000, 0, 0, 0, 0, 0).pack(tester), 99)
    v.receive(tester.param_set_encode(1, 1, b"RTL_ALT", 2000, 9).pack(tester), link=99)
    assert v.params["RTL_ALT"] == 2000
    assert v.drain_packets() == []  # no ACK, and link 0 is not active: no PARAM_VALUE
    assert "ATTITUDE" not in _types(_run(v, 1.0)[0])


def test_broadcasts_go_where_ardupilot_sends_them():
    v = SimVehicle(HOME, np.random.default_rng(0), {"SR2_POSITION": 2}, links=(0, 1, 2))
    gcs = _client(255, 190)
    v.statustext(6, "before the first update")  # GCS::send_textv: every channel
    assert all(_types(v.drain_packets(k)) == ["STATUSTEXT"] for k in (0, 1, 2))
    v.receive(gcs.heartbeat_encode(6, 8, 0, 0, 4).pack(gcs), link=0)  # link 0 is active
    out = _run(v, 0.9)  # link 1 silent, link 2 silent but streaming (SR2_POSITION)
    assert all(_types(out[k]).count("HEARTBEAT") == 1 for k in (0, 1, 2))
    assert "GLOBAL_POSITION_INT" in _types(out[2]) and "GLOBAL_POSITION_INT" not in _types(out[0])
    v.statustext(6, "in flight")  # to active or streaming channels
    v.receive(gcs.param_set_encode(1, 1, b"RTL_ALT", 2000, 9).pack(gcs), link=0)
    assert _types(v.drain_packets(0)) == ["STATUSTEXT", "PARAM_VALUE"]
    assert v.drain_packets(1) == []
    assert _types(v.drain_packets(2)) == ["STATUSTEXT"]  # PARAM_VALUE: active channels only


def test_a_parameter_list_is_sent_on_the_link_that_asked_for_it():
    v = SimVehicle(HOME, np.random.default_rng(0), links=(0, 1))
    gcs = _client(255, 190)
    v.receive(gcs.param_request_list_encode(1, 1).pack(gcs), link=1)
    out = _run(v, 0.5)
    assert _types(out[1]).count("PARAM_VALUE") == len(v.params)
    assert "PARAM_VALUE" not in _types(out[0])
