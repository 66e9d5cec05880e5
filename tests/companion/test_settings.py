"""The deployment config: strict, layered file < environment < command line, explained."""

import pytest

from chasecam.companion.settings import effective, explain, from_environment, from_pairs
from chasecam.schema import ConfigError


def test_file_then_environment_then_command_line_each_override_the_one_before(tmp_path):
    f = tmp_path / "drone.yaml"
    f.write_text("connection: {url: '/dev/ttyAMA0,921600'}\nchase: {altitude_m: 14, lead_s: 1.0}\n")
    env = {"CHASECAM_CHASE__ALTITUDE_M": "16", "CHASECAM_CAMERA__URI": "/dev/video2", "HOME": "/"}
    cfg, src = effective(None, f, env, from_pairs(["camera.uri=rtsp://cam/main"]))
    assert cfg.connection.url == "/dev/ttyAMA0,921600" and src["connection.url"].startswith("file")
    assert cfg.chase.altitude_m == 16.0 and src["chase.altitude_m"] == "environment"
    assert cfg.chase.lead_s == 1.0
    assert cfg.camera.uri == "rtsp://cam/main" and src["camera.uri"] == "command line"
    text = explain(cfg, src)
    assert "chase.altitude_m = 16.0 m    [environment]" in text
    assert "consent.takeoff = False    [default]" in text


def test_the_defaults_never_allow_take_off_or_mode_changes():
    cfg, _ = effective()
    assert not cfg.consent.takeoff and not cfg.consent.mode_changes
    assert cfg.consent.commands() == frozenset()


@pytest.mark.parametrize(
    ("pairs", "match"),
    [
        (["chase.altitude_m=1000"], r"chase.altitude_m: 1000.0 \(m\) is out of range"),
        (["chase.altitud_m=10"], "chase.altitud_m: unknown key"),
        (["mount.kind=floating"], "mount.kind: 'floating' is not one of gimbal, fixed"),
        (["companion.detector=yolo"], "detector: 'yolo' is not one of"),
        (["consent.takeoff=maybe"], "consent.takeoff: expected true or false"),
        (["altitude"], "expected KEY.PATH=VALUE"),
    ],
)
def test_a_bad_value_names_its_key_and_what_is_wrong(pairs, match):
    with pytest.raises(ConfigError, match=match):
        effective(None, None, None, from_pairs(pairs))


def test_a_bad_file_is_refused_with_its_name(tmp_path):
    f = tmp_path / "bad.yaml"
    f.write_text("chase: [1, 2\n")
    with pytest.raises(ConfigError, match="bad.yaml: not valid YAML"):
        effective(None, f)
    with pytest.raises(ConfigError, match="does not exist"):
        effective(None, tmp_path / "missing.yaml")


def test_environment_variables_nest_on_double_underscores_only():
    assert from_environment({"CHASECAM_CONSENT__TAKEOFF": "true", "CHASECAM_X": "1"}) == {
        "consent": {"takeoff": True}
    }


def test_the_shipped_raspberry_pi_config_loads_and_consents_to_nothing():
    from pathlib import Path

    f = Path(__file__).resolve().parents[2] / "deploy" / "raspberry-pi.yaml"
    cfg, src = effective(None, f)
    assert cfg.connection.url == "/dev/ttyAMA0,921600"
    assert cfg.consent.commands() == frozenset()
    assert src["camera.uri"].startswith("file")
