"""The .tlog format: MAVProxy's 8-byte big-endian µs stamps, cut-off tails, packet splitting."""

from __future__ import annotations

import struct
from pathlib import Path

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from chasecam.link.tlog import PacketSplitter, read_tlog, summarise, tlog_entry, type_counts


def _packets() -> list[bytes]:
    mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    hb = mav.heartbeat_encode(2, 3, 81, 4, 4).pack(mav)
    att = mav.attitude_encode(1000, 0.1, 0.2, 0.3, 0, 0, 0).pack(mav)
    gp = mav.global_position_int_encode(1000, 473977420, 85455940, 500000, 10000, 0, 0, 0, 0)
    return [hb, att, gp.pack(mav)]


def test_each_record_is_the_big_endian_microsecond_stamp_then_the_packet() -> None:
    p = _packets()[0]
    rec = tlog_entry(1_700_000_000.123456, p)
    assert struct.unpack(">Q", rec[:8])[0] == 1_700_000_000_123_456
    assert rec[8:] == p


def test_the_splitter_waits_for_the_rest_of_a_packet_and_drops_noise() -> None:
    hb, att, gp = _packets()
    s = PacketSplitter()
    data = hb + att + gp
    assert s.feed(data[:5]) == []
    assert s.feed(data[5 : len(hb) + 3]) == [hb]
    assert s.feed(data[len(hb) + 3 :]) == [att, gp]
    assert s.feed(b"\x00\x11noise" + hb) == [hb] and s.bad == 1
    bad = bytearray(att)
    bad[-1] ^= 0xFF  # a bad CRC is recorded as it arrived: the readers check CRCs
    assert s.feed(bytes(bad)) == [bytes(bad)]


def test_a_cut_off_last_record_ends_reading_quietly(tmp_path: Path) -> None:
    path = tmp_path / "f.tlog"
    hb, att, gp = _packets()
    data = b"".join(tlog_entry(100.0 + i, p) for i, p in enumerate([hb, att, gp]))
    path.write_bytes(data[:-4])
    assert [m.get_type() for _, m in read_tlog(path)] == ["HEARTBEAT", "ATTITUDE"]
    assert type_counts(path) == {"HEARTBEAT": 1, "ATTITUDE": 1}


def test_summarise_reads_mode_time_altitude_and_duration(tmp_path: Path) -> None:
    hb, att, gp = _packets()
    path = tmp_path / "f.tlog"
    path.write_bytes(
        tlog_entry(100.0, hb)
        + tlog_entry(101.0, gp)
        + tlog_entry(103.0, hb)
        + tlog_entry(103.5, att)
    )
    fl = summarise(path)
    assert fl.duration_s == 3.5 and fl.max_alt_m == 10.0
    assert fl.mode_s == {"GUIDED": 3.5}
