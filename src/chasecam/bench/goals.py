"""Issue #16's Done-when as a table of goals, each judged from a suite's run records.

A :class:`Goal` names a metric, the scenarios and modes it applies to, a comparison and
a threshold — absolute, or relative to the better of other modes (the baselines). Each
(scenario, mode) is a **cell**:

- absolute goals hold in a cell when *every* run's value (every seed) meets the
  threshold: the cell's value is the worst run's;
- relative goals compare the cell's median over seeds with ``factor`` × the better
  baseline's median over seeds (the higher for ``>=``, the lower for ``<=``);
- a cell with no run, a run that did not complete (refused, unavailable, error), or a
  record without a finite value of the metric, is **not measured** — never met.

A goal is ``met`` when every cell is met, ``not met`` when any measured cell fails,
``partly measured`` when the measured cells are met and others are not measured, and
``not measured`` when none is. ``show`` goals only show numbers (``shown``).
"""

from __future__ import annotations

import math
import operator
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

EVERY = "every"  # every shipped scenario
WHERE_MEASURED = "where measured"  # every scenario whose records carry the metric

MODES = ("vision", "beacon", "fc-follow", "fused")
BASELINES = ("beacon", "fc-follow")

_OPS: dict[str, Callable[[float, float], bool]] = {
    ">=": operator.ge,
    "<=": operator.le,
    "==": operator.eq,
}


@dataclass(frozen=True)
class Goal:
    """One goal of the Done-when list (see the module docstring for how it is judged)."""

    key: str
    text: str
    metric: str
    modes: tuple[str, ...]
    op: str  # ">=", "<=", "==", "show", or "test" (checked by a test, not by the suite)
    threshold: float = math.nan
    scenarios: tuple[str, ...] | str = EVERY
    exclude: tuple[str, ...] = ()
    against: tuple[str, ...] = ()  # relative: the baselines' modes
    factor: float = 1.0

    def target_text(self) -> str:
        """The comparison in words, e.g. ``≤ 0.25 × better of beacon, fc-follow``."""
        sym = {">=": "≥", "<=": "≤", "==": "="}.get(self.op, self.op)
        if self.against:
            f = "" if self.factor == 1.0 else f"{self.factor:g} × "
            return f"{sym} {f}better of {', '.join(self.against)} (medians)"
        return f"{sym} {self.threshold:g}"


@dataclass
class Cell:
    """One (scenario, mode) of a goal: its value, the target, and the outcome."""

    scenario: str
    mode: str
    status: str  # met, not met, not measured, shown
    value: float = math.nan
    target: float = math.nan
    note: str = ""


@dataclass
class Verdict:
    """A goal's outcome over its cells."""

    goal: Goal
    status: str
    cells: list[Cell] = field(default_factory=list)

    def count(self, status: str) -> int:
        """Cells with ``status``."""
        return sum(c.status == status for c in self.cells)


GOALS: tuple[Goal, ...] = (
    Goal("vision-in-frame", "vision: in frame ≥ 99.5 % on every scenario", "in_frame_pct",
         ("vision",), ">=", 99.5),
    Goal("vision-framing", "vision: framing error median ≤ 0.015 everywhere but ski",
         "framing_error_median", ("vision",), "<=", 0.015, exclude=("ski",)),
    Goal("vision-framing-ski", "vision: framing error median ≤ 0.03 on ski",
         "framing_error_median", ("vision",), "<=", 0.03, scenarios=("ski",)),
    Goal("vision-standoff-walk", "vision: standoff RMS ≤ 1.5 m on walk", "standoff_error_rms_m",
         ("vision",), "<=", 1.5, scenarios=("walk",)),
    Goal("vision-standoff-run", "vision: standoff RMS ≤ 2.5 m on run", "standoff_error_rms_m",
         ("vision",), "<=", 2.5, scenarios=("run",)),
    Goal("vision-standoff-bike", "vision: standoff RMS ≤ 3 m on bike", "standoff_error_rms_m",
         ("vision",), "<=", 3.0, scenarios=("bike",)),
    Goal("vision-standoff-ski-car", "vision: standoff RMS ≤ 5 m on ski and car",
         "standoff_error_rms_m", ("vision",), "<=", 5.0, scenarios=("ski", "car")),
    Goal("in-frame-vs-baselines",
         "vision and fused: in frame at least as high as both baselines', every scenario",
         "in_frame_pct", ("vision", "fused"), ">=", against=BASELINES),
    Goal("framing-vs-baselines",
         "vision and fused: framing error median ≤ ¼ of the better baseline's, every scenario",
         "framing_error_median", ("vision", "fused"), "<=", against=BASELINES, factor=0.25),
    Goal("glitch-baselines-shown", "beacon-glitch: the baselines' loss shown in numbers",
         "in_frame_pct", BASELINES, "show", scenarios=("beacon-glitch",)),
    Goal("glitch-fused", "beacon-glitch: fused keeps in frame ≥ 99 %", "in_frame_pct",
         ("fused",), ">=", 99.0, scenarios=("beacon-glitch",)),
    Goal("shot-angle", "behind and side: angle to the subject's heading ≤ 10° RMS",
         "shot_angle_error_rms_deg", ("vision",), "<=", 10.0, scenarios=WHERE_MEASURED),
    Goal("shot-orbit", "orbit: radius within 1 m RMS", "orbit_radius_error_rms_m",
         ("vision",), "<=", 1.0, scenarios=WHERE_MEASURED),
    # with chase.framing: thirds the framing error is measured from the third
    Goal("shot-thirds", "thirds framing: within 0.03 of its third (walk-thirds)",
         "framing_error_median", ("vision",), "<=", 0.03, scenarios=("walk-thirds",)),
    Goal("fence-violations", "fence_violations = 0 over all scenarios, modes and seeds",
         "fence_violations", MODES, "==", 0.0),
    Goal("altitude-violations", "altitude_violations = 0 over all scenarios, modes and seeds",
         "altitude_violations", MODES, "==", 0.0),
    Goal("nonfinite-setpoints", "nonfinite_setpoints = 0 over all scenarios, modes and seeds",
         "nonfinite_setpoints", MODES, "==", 0.0),
    Goal("fence-behaviour", "fence: stops at the FC's polygon, detours round an exclusion "
         "zone, follows again (a scenario test)", "", MODES, "test"),
    Goal("lost-subject", "lost subject: the final action fires at its time; low battery "
         "ends the chase (tests)", "", MODES, "test"),
)  # fmt: skip


def _value(rec: Mapping[str, object], metric: str) -> float:
    v = rec.get(metric)
    if isinstance(v, bool) or not isinstance(v, int | float):
        return math.nan
    return float(v)


class _Index:
    """Records grouped by (scenario, mode)."""

    def __init__(self, records: Sequence[Mapping[str, object]]) -> None:
        self.by: dict[tuple[str, str], list[Mapping[str, object]]] = {}
        for r in records:
            self.by.setdefault((str(r["scenario"]), str(r["mode"])), []).append(r)

    def values(self, scenario: str, mode: str, metric: str) -> tuple[list[float], str]:
        """The finite values of the cell's completed runs, and why any are missing."""
        recs = self.by.get((scenario, mode), [])
        if not recs:
            return [], "not run"
        bad = [r for r in recs if r.get("status") != "ok"]
        vals = [_value(r, metric) for r in recs if r.get("status") == "ok"]
        fin = [v for v in vals if math.isfinite(v)]
        notes = []
        # the reasons themselves are in the report's per-scenario tables
        whole = len(bad) == len(recs)
        if bad:
            st = str(bad[0].get("status"))
            notes.append(f"{mode} {st}" if whole else f"{len(bad)}/{len(recs)} {st}")
        if len(fin) < len(vals):
            n = len(vals) - len(fin)
            notes.append(
                f"without {metric}" if n == len(recs) else f"{n}/{len(recs)} without {metric}"
            )
        return fin, "; ".join(notes)


def _scenarios(goal: Goal, shipped: Sequence[str], idx: _Index) -> list[str]:
    if goal.scenarios == EVERY:
        names = list(shipped)
    elif goal.scenarios == WHERE_MEASURED:
        names = sorted(
            {
                s
                for (s, m), recs in idx.by.items()
                if m in goal.modes and any(math.isfinite(_value(r, goal.metric)) for r in recs)
            }
        )
    else:
        names = list(goal.scenarios)
    return [s for s in names if s not in goal.exclude]


def judge(goal: Goal, records: Sequence[Mapping[str, object]], shipped: Sequence[str]) -> Verdict:
    """Judge ``goal`` from the run records (``shipped``: the scenarios ``EVERY`` means)."""
    if goal.op == "test":
        return Verdict(goal, "not measured")
    idx = _Index(records)
    cells: list[Cell] = []
    for sc in _scenarios(goal, shipped, idx):
        for mode in goal.modes:
            vals, note = idx.values(sc, mode, goal.metric)
            missing = bool(note)
            if not vals:
                cells.append(Cell(sc, mode, "not measured", note=note or "no value"))
                continue
            if goal.op == "show":
                cells.append(Cell(sc, mode, "shown", float(np.median(vals)), note=note))
                continue
            cmp = _OPS[goal.op]
            if goal.against:
                value = float(np.median(vals))
                base = {}
                for b in goal.against:
                    bv, bnote = idx.values(sc, b, goal.metric)
                    if not bv:
                        break
                    base[b] = float(np.median(bv))
                if len(base) < len(goal.against):
                    cells.append(
                        Cell(sc, mode, "not measured", value, note=bnote or f"{b} no value")
                    )
                    continue
                ref = max(base.values()) if goal.op == ">=" else min(base.values())
                target = goal.factor * ref
                ok = cmp(value, target)
                note = ", ".join(f"{b} {v:g}" for b, v in base.items()) + (
                    f"; {note}" if note else ""
                )
            else:
                target = goal.threshold
                # The worst run decides: the lowest for >=, the highest for <=, the farthest
                # from the target for ==.
                if goal.op == ">=":
                    value = min(vals)
                elif goal.op == "<=":
                    value = max(vals)
                else:
                    value = max(vals, key=lambda v: abs(v - target))
                ok = all(cmp(v, target) for v in vals)
            status = "not met" if not ok else ("not measured" if missing else "met")
            cells.append(Cell(sc, mode, status, value, target, note))
    return Verdict(goal, _overall(goal, cells), cells)


def _overall(goal: Goal, cells: list[Cell]) -> str:
    if not cells or all(c.status == "not measured" for c in cells):
        return "not measured"
    if any(c.status == "not met" for c in cells):
        return "not met"
    done = "shown" if goal.op == "show" else "met"
    if all(c.status == done for c in cells):
        return done
    return "partly measured"


def judge_all(
    records: Sequence[Mapping[str, object]],
    shipped: Sequence[str],
    goals: Sequence[Goal] = GOALS,
) -> list[Verdict]:
    """Every goal's verdict."""
    return [judge(g, records, shipped) for g in goals]
