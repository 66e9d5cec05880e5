"""Bus messages to JSON and back, exactly; their JSON schemas."""

from __future__ import annotations

import json
import math

import numpy as np

from chasecam.msgs import Detection, DetectionSet, Observation, ObservationSet, Track, TrackSet
from chasecam.msgs.truth import FrameTruth, PixelTruth
from chasecam.record.encode import dumps, from_plain, json_schema, to_plain
from chasecam.record.reader import RECORD_TYPES


def _roundtrip(msg):  # type: ignore[no-untyped-def]
    return from_plain(type(msg), json.loads(json.dumps(to_plain(msg))))


def test_a_track_set_survives_json_bit_for_bit() -> None:
    rng = np.random.default_rng(3)
    a = rng.normal(size=(6, 6))
    t = Track(1.0 / 3.0, 7, rng.normal(size=6) * 1e-7, a @ a.T, "confirmed", True)
    back = _roundtrip(TrackSet(0.1 + 0.2, (t,)))
    assert back.stamp_s == 0.1 + 0.2
    (b,) = back.tracks
    assert b.state.tobytes() == t.state.tobytes() and b.cov.tobytes() == t.cov.tobytes()
    assert (b.track_id, b.status, b.is_subject) == (7, "confirmed", True)


def test_nested_messages_and_optional_fields_round_trip() -> None:
    d = Detection(2.0, 5, [10.5, 20.25], np.eye(2), [1, 2, 3, 4], 0.9, "colour", [0.1, 0.9])
    o = Observation(2.0, [1, 2, 3], np.eye(3) * 0.1, "camera", d, np.full((3, 7), 0.01))
    back = _roundtrip(ObservationSet(2.0, (o,), ("too far",)))
    assert back.observations[0].detection.descriptor.tolist() == [0.1, 0.9]
    assert back.observations[0].common_ned_m.shape == (3, 7)
    assert back.rejected == ("too far",)
    empty = _roundtrip(DetectionSet(1.0, 3, (), 640, 480))
    assert empty.detections == () and empty.width_px == 640


def test_a_non_finite_value_is_written_as_null_and_read_back_as_nan() -> None:
    px = PixelTruth(1, True, [math.nan, math.inf], False, False, [0, 0, 0, 0])
    plain = to_plain(FrameTruth(1.0, 2, 640, 480, (px,)))
    text = json.dumps(plain, allow_nan=False)  # strict JSON: Foxglove's parser accepts it
    assert '"centre_px": [null, null]' in text
    back = from_plain(FrameTruth, json.loads(text))
    assert np.isnan(back.actors[0].centre_px).all()


def test_every_recorded_type_has_an_object_schema_naming_every_field() -> None:
    for cls in RECORD_TYPES.values():
        s = json_schema(cls)
        assert s["type"] == "object" and s["title"] == cls.__name__
        assert set(s["required"]) == set(s["properties"])
        json.dumps(s)
    ts = json_schema(TrackSet)
    assert ts["properties"]["tracks"]["items"] == {"$ref": "#/$defs/Track"}
    assert ts["$defs"]["Track"]["properties"]["track_id"] == {"type": "integer"}


def test_the_fast_encoder_writes_the_same_bytes_as_the_reference_one() -> None:
    rng = np.random.default_rng(5)
    a = rng.normal(size=(2, 6, 6))
    covs = a @ a.transpose(0, 2, 1)
    tracks = Track.many(0.7, [3, 4], rng.normal(size=(2, 6)), covs, ["confirmed"] * 2, [1, 0])
    px = PixelTruth(1, True, [math.nan, math.inf], False, False, [0, 0, 0, 0])
    d = Detection(2.0, 5, [10.5, 20.25], np.eye(2), [1, 2, 3, 4], 0.9, "colour", [0.1, 0.9])
    o = Observation(2.0, [1, 2, 3], np.eye(3) * 0.1, "camera", d, np.full((3, 7), 0.01))
    for msg in (
        TrackSet(0.7, tracks),
        FrameTruth(1.0, 2, 640, 480, (px,)),
        ObservationSet(2.0, (o,)),
    ):
        reference = json.dumps(to_plain(msg), separators=(",", ":"), allow_nan=False).encode()
        assert dumps(msg) == reference
