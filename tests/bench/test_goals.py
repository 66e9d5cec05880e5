"""Issue #16's goals judged from run records (bench/goals.py) and the report's writers."""

import pytest

from chasecam.bench.goals import GOALS, judge, judge_all
from chasecam.bench.report import README_BEGIN, README_END, goal_table, update_readme
from chasecam.schema import ConfigError

GOAL = {g.key: g for g in GOALS}
SHIPPED = ["walk", "beacon-glitch"]


def rec(scenario, mode, seed, status="ok", **m):
    return {"scenario": scenario, "mode": mode, "seed": seed, "status": status, "reason": "", **m}


def test_an_absolute_goal_is_judged_on_the_worst_seed():
    g = GOAL["vision-standoff-walk"]
    runs = [rec("walk", "vision", 1, standoff_error_rms_m=1.2)]
    assert judge(g, runs, SHIPPED).status == "met"
    runs.append(rec("walk", "vision", 2, standoff_error_rms_m=1.6))
    v = judge(g, runs, SHIPPED)
    assert v.status == "not met"
    assert v.cells[0].value == 1.6 and v.cells[0].target == 1.5


def test_a_cell_not_run_refused_or_without_the_metric_is_not_measured_never_met():
    g = GOAL["vision-in-frame"]
    runs = [rec("walk", "vision", 1, in_frame_pct=100.0)]
    v = judge(g, runs, SHIPPED)  # beacon-glitch not run
    assert v.status == "partly measured" and v.count("met") == 1
    runs.append(rec("beacon-glitch", "vision", 1, status="refused"))
    assert judge(g, runs, SHIPPED).cells[1].status == "not measured"
    assert judge(GOAL["altitude-violations"], runs, SHIPPED).status == "not measured"
    assert judge(g, [], SHIPPED).status == "not measured"
    # a failure anywhere is a failure, whatever is missing
    runs.append(rec("walk", "vision", 2, in_frame_pct=99.0))
    assert judge(g, runs, SHIPPED).status == "not met"


def test_a_relative_goal_compares_with_the_better_baselines_median():
    g = GOAL["framing-vs-baselines"]
    runs = [
        rec("walk", "beacon", 1, framing_error_median=0.08),
        rec("walk", "fc-follow", 1, framing_error_median=0.04),
        rec("walk", "vision", 1, framing_error_median=0.0099),
        rec("walk", "fused", 1, framing_error_median=0.011),
    ]
    v = judge(g, runs, ["walk"])
    by_mode = {c.mode: c for c in v.cells}
    assert by_mode["vision"].status == "met" and by_mode["vision"].target == pytest.approx(0.01)
    assert by_mode["fused"].status == "not met"
    assert v.status == "not met"
    # without one baseline the comparison is not made
    v = judge(g, [r for r in runs if r["mode"] != "fc-follow"], ["walk"])
    assert v.status == "not measured"


def test_in_frame_must_be_at_least_the_higher_baseline():
    g = GOAL["in-frame-vs-baselines"]
    runs = [
        rec("walk", "beacon", 1, in_frame_pct=90.0),
        rec("walk", "fc-follow", 1, in_frame_pct=99.0),
        rec("walk", "vision", 1, in_frame_pct=98.0),
        rec("walk", "fused", 1, in_frame_pct=100.0),
    ]
    cells = {c.mode: c.status for c in judge(g, runs, ["walk"]).cells}
    assert cells == {"vision": "not met", "fused": "met"}


def test_the_goal_table_shows_each_goal_with_its_computed_status():
    runs = [rec("walk", m, 1, fence_violations=0, nonfinite_setpoints=0) for m in
            ("vision", "beacon", "fc-follow", "fused")]  # fmt: skip
    table = goal_table(judge_all(runs, ["walk"]))
    row = next(r for r in table.splitlines() if "`fence_violations`" in r)
    assert "**met**" in row and "4/4" in row
    runs[1]["fence_violations"] = 2
    row = next(r for r in goal_table(judge_all(runs, ["walk"])).splitlines()
               if "`fence_violations`" in r)  # fmt: skip
    assert "**not met**" in row and "walk/beacon 2 vs 0" in row


def test_the_readme_writer_replaces_only_the_text_between_its_markers(tmp_path):
    p = tmp_path / "README.md"
    p.write_text(f"# x\n\nbefore\n{README_BEGIN}\nold table\n{README_END}\nafter\n")
    update_readme(p, "| new |")
    assert p.read_text() == f"# x\n\nbefore\n{README_BEGIN}\n| new |\n{README_END}\nafter\n"
    update_readme(p, "| newer |")
    assert "| new |" not in p.read_text() and "| newer |" in p.read_text()
    p.write_text("no markers\n")
    with pytest.raises(ConfigError, match="markers"):
        update_readme(p, "x")
