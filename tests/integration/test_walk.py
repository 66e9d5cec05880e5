"""Closed loop on the walk scenario, scored from ground truth; scenario and CLI errors."""

import dataclasses
import json
import subprocess
import sys

import pytest

from chasecam.app.cli import main
from chasecam.app.run_sim import run
from chasecam.app.scenario import ScoringConfig, load_scenario
from chasecam.schema import ConfigError

WALL_FIELDS = {"wall_s", "realtime_factor", "pipeline_ms_median"}


@pytest.fixture(scope="module")
def walk20():
    sc = dataclasses.replace(load_scenario("walk"), scoring=ScoringConfig(warmup_s=10.0))
    return sc, run(sc, seed=1, duration_s=20.0)[0]


def test_walk_for_20_s_keeps_the_subject_in_frame_inside_the_fence(walk20):
    _, m = walk20
    assert m.frames == 600
    assert m.in_frame_pct >= 95.0
    assert m.framing_error_median < 0.05
    assert m.standoff_error_rms_m < 2.0
    assert m.fence_violations == 0 and m.nonfinite_setpoints == 0
    assert m.setpoints_sent >= 100  # ≥ 5 Hz once following


def test_same_seed_gives_identical_metrics_except_wall_clock(walk20):
    sc, m1 = walk20
    m2 = run(sc, seed=1, duration_s=20.0)[0]
    a = {k: v for k, v in m1.as_dict().items() if k not in WALL_FIELDS}
    b = {k: v for k, v in m2.as_dict().items() if k not in WALL_FIELDS}
    assert a == b


def test_another_seed_gives_a_different_run(walk20):
    sc, m1 = walk20
    m3 = run(sc, seed=2, duration_s=20.0)[0]
    assert m3.standoff_error_rms_m != m1.standoff_error_rms_m


def test_cli_writes_metrics_json(tmp_path):
    out = tmp_path / "m.json"
    assert (
        main(
            [
                "sim",
                "--scenario",
                "walk",
                "--seed",
                "1",
                "--duration",
                "5",
                "--quiet",
                "--json",
                str(out),
            ]
        )
        == 0
    )
    m = json.loads(out.read_text())
    assert set(m) >= {
        "scenario",
        "mode",
        "seed",
        "sim_duration_s",
        "wall_s",
        "realtime_factor",
        "frames",
        "in_frame_pct",
        "framing_error_median",
        "standoff_error_rms_m",
        "fence_violations",
        "nonfinite_setpoints",
        "setpoints_sent",
        "pipeline_ms_median",
    }
    assert m["frames"] == 150 and m["scenario"] == "walk"


BAD = [
    ("name: x\nduration_s: 10\nbogus: 1\n", "bogus: unknown key"),
    ("name: x\nduration_s: ten\n", "duration_s: expected a number"),
    (
        "name: x\nactors:\n  - speed_m_s: -3\n",
        r"actors\[0\].speed_m_s: -3.0 \(m/s\) is out of range",
    ),
    ("name: x\nactors:\n  - shirt: plaid\n", "actors\\[0\\].shirt: 'plaid' is not one of"),
    ("name: x\nvehicle:\n  params: {WPNAV_SPED: 500}\n", "WPNAV_SPED"),
    ("name: x\nactors: []\n", "exactly one actor"),
    ("name: x\ncamera: {fps: 0}\n", "camera.fps"),
    ("name: [unclosed\n", "not valid YAML"),
    ("duration_s: 10\n", "name: required key is missing"),
]


@pytest.mark.parametrize(("text", "message"), BAD)
def test_bad_scenario_files_fail_with_a_message_naming_the_key(tmp_path, text, message):
    p = tmp_path / "bad.yaml"
    p.write_text(text)
    with pytest.raises(ConfigError, match=message):
        sc = load_scenario(str(p))
        run(sc, seed=1, duration_s=0.1)


def test_cli_reports_a_bad_scenario_as_one_error_line(tmp_path, capsys):
    p = tmp_path / "bad.yaml"
    p.write_text("name: x\nbogus: 1\n")
    assert main(["sim", "--scenario", str(p)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "bogus: unknown key" in err[0] and str(p) in err[0]


def test_cli_names_known_scenarios_when_one_is_unknown(capsys):
    assert main(["sim", "--scenario", "nope"]) == 2
    err = capsys.readouterr().err
    assert "known: " in err and "walk" in err.split("known: ", 1)[1]


@pytest.mark.parametrize("args", [["--help"], ["sim", "--help"], ["scenarios", "--help"]])
def test_help_explains_every_option(args):
    r = subprocess.run(
        [sys.executable, "-m", "chasecam.app.cli", *args],
        capture_output=True,
        text=True,
        check=True,
    )
    assert "usage: chasecam" in r.stdout
    if args[0] == "sim":
        for opt in ("--scenario", "--seed", "--duration", "--json", "--quiet"):
            assert opt in r.stdout


@pytest.mark.slow
def test_full_walk_geolocates_the_subject_within_a_metre_with_honest_uncertainty():
    m = run(load_scenario("walk"), seed=1)[0]
    assert m.in_frame_pct >= 95.0 and m.fence_violations == 0 and m.nonfinite_setpoints == 0
    assert m.geolocation_rmse_m <= 1.0
    assert m.velocity_rmse_m_s <= 0.4
    # Honest, not tuned (docs/uncertainty.md, "Correlated errors"): one run's NEES is set by
    # a few slow draws (the vehicle's GPS error wanders over 20 s, the subject's height is
    # drawn once), so single seeds scatter widely — 0.7 to 8.2 over seeds 1-20, mean 2.53 —
    # and seed 1 measures 0.87. The synthetic test in tests/tracking/test_common_mode.py
    # checks the mean of 3 over many runs; here the bounds catch a gross regression either
    # way (independent fusion of 30 frames/s was over-confident by 5-10x).
    assert 0.6 <= m.nees_mean <= 2.2
    assert 0.7 <= m.nees6_mean <= 4.4
