"""``chasecam bench --suite``: a tiny matrix through the CLI, in two spawned workers."""

import json

import pytest

from chasecam.app.cli import main
from chasecam.bench.goals import GOALS, judge

# fmt: off
ARGV = ["bench", "--suite", "quick", "--scenarios", "walk", "--modes", "vision", "beacon",
        "--seeds", "1", "--jobs", "2", "--suite-duration", "10", "--warmup", "6", "--quiet"]
# fmt: on


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    out = tmp_path_factory.mktemp("suite")
    assert main([*ARGV, "--out", str(out)]) == 0
    return out


def test_the_suite_writes_one_record_per_run_a_report_and_the_plots(tiny):
    data = json.loads((tiny / "metrics.json").read_text())
    runs = {r["mode"]: r for r in data["runs"]}
    assert set(runs) == {"vision", "beacon"} and len(data["runs"]) == 2
    v = runs["vision"]
    assert v["status"] == "ok" and v["scenario"] == "walk" and v["seed"] == 1
    assert v["sim_duration_s"] == 10.0 and v["frames"] == 300
    assert 0.0 <= v["in_frame_pct"] <= 100.0 and v["framing_error_p95"] >= v["framing_error_median"]
    # beacon is refused with its reason until it is built, then it runs
    assert runs["beacon"]["status"] in ("ok", "refused") and (
        runs["beacon"]["status"] == "ok" or "beacon" in runs["beacon"]["reason"]
    )
    for kind in ("topdown", "framing", "uncertainty"):
        png = tiny / "plots" / f"walk-{kind}.png"
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 5000
    report = (tiny / "report.md").read_text()
    assert "### walk" in report and "plots/walk-topdown.png" in report


def test_the_reports_goals_are_computed_from_the_runs_numbers(tiny):
    data = json.loads((tiny / "metrics.json").read_text())
    vision = next(r for r in data["runs"] if r["mode"] == "vision")
    goal = next(g for g in GOALS if g.key == "vision-standoff-walk")
    expect = "met" if vision["standoff_error_rms_m"] <= 1.5 else "not met"
    assert judge(goal, data["runs"], ["walk"]).status == expect
    report = (tiny / "report.md").read_text()
    row = next(r for r in report.splitlines() if r.startswith("| vision: standoff RMS ≤ 1.5 m"))
    assert f"**{expect}**" in row
    if expect == "not met":
        assert f"walk/vision {vision['standoff_error_rms_m']:g} vs 1.5" in row
    # the table's numbers are the record's
    line = next(r for r in report.splitlines() if r.startswith("| vision | 1/1 |"))
    assert f"| {vision['in_frame_pct']:.1f} | {vision['framing_error_median']:.4f} |" in line


def test_resume_takes_the_stored_runs_and_rebuilds_the_same_report(tiny, capsys):
    before = json.loads((tiny / "metrics.json").read_text())
    (tiny / "plots" / "walk-framing.png").unlink()
    assert main([*ARGV, "--out", str(tiny), "--resume"]) == 0
    assert "2 of the 2 runs" in capsys.readouterr().out
    after = json.loads((tiny / "metrics.json").read_text())
    assert after["runs"] == before["runs"] and after["suite"]["resumed_runs"] == 2
    assert (tiny / "plots" / "walk-framing.png").stat().st_size > 5000
    # a different job (another duration) is not taken from the store
    assert main([*ARGV[:-4], "4", "--warmup", "2", "--quiet", "--out", str(tiny), "--resume"]) == 0
    assert "0 of the 2 runs" in capsys.readouterr().out
