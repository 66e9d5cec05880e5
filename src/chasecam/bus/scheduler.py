"""Periodic tasks driven by a clock (lockstep or real time)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass


@dataclass
class _Task:
    period_s: float
    next_s: float
    fn: Callable[[float], None]
    name: str


class Scheduler:
    """Runs callbacks at fixed periods on whatever clock the caller advances.

    ``run_due(now_s)`` calls each task whose time has come, once, with the current time.
    Tasks run in the order they were added, so runs are deterministic.
    """

    def __init__(self) -> None:
        self._tasks: list[_Task] = []

    def every(
        self, period_s: float, fn: Callable[[float], None], *, start_s: float = 0.0, name: str = ""
    ) -> None:
        """Run ``fn(now_s)`` every ``period_s`` seconds, first at ``start_s``."""
        if not period_s > 0.0:
            raise ValueError(f"Scheduler.every: period_s must be > 0, got {period_s}")
        self._tasks.append(_Task(period_s, start_s, fn, name or getattr(fn, "__name__", "task")))

    def run_due(self, now_s: float) -> int:
        """Run every task that is due at ``now_s``; return how many ran."""
        ran = 0
        for task in self._tasks:
            if now_s + 1e-9 >= task.next_s:
                task.fn(now_s)
                ran += 1
                # Skip missed periods rather than bursting to catch up.
                task.next_s += task.period_s * max(
                    1, int((now_s - task.next_s) // task.period_s) + 1
                )
        return ran

    def next_due_s(self) -> float:
        """Earliest time any task is due, s (inf when there are none)."""
        return min((t.next_s for t in self._tasks), default=float("inf"))

    def pull(self, name: str, now_s: float, within_s: float) -> bool:
        """Run task ``name`` now if it is due within ``within_s``, and count its period
        from now (a live pipeline aligns its control with the frame just processed)."""
        for task in self._tasks:
            if task.name == name and now_s + within_s + 1e-9 >= task.next_s:
                task.fn(now_s)
                task.next_s = now_s + task.period_s
                return True
        return False

    def defer(self, name: str, until_s: float) -> None:
        """Let task ``name`` wait until ``until_s`` if it was due sooner (a live pipeline
        holds its control for the next frame rather than plan from the last one)."""
        for task in self._tasks:
            if task.name == name and task.next_s < until_s:
                task.next_s = until_s
