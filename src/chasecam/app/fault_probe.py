"""Ground-truth samples of a run, for metrics over time windows (fault scenarios).

The scorer's metrics cover a whole run; a fault scenario asks about windows — "during the
glitch", "after recovery". :class:`TruthProbe` subscribes to the ``truth/*`` topics (and
to the supervisor's state for the window edges) and keeps time-stamped samples; its
methods compute the window metrics from ground truth only.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from chasecam.bus import Bus
from chasecam.msgs import SupervisorState
from chasecam.msgs import topics as T
from chasecam.msgs.truth import FrameTruth, SetpointReceived, WorldTruth


class TruthProbe:
    """Time-stamped truth samples of one run.

    Parameters
    ----------
    bus : Bus
        The run's bus; subscribe before the run starts.
    ground_fn : callable, optional
        The world's true ground height above home (up, m) at (n, e).
    """

    def __init__(self, bus: Bus, ground_fn: Callable[[float, float], float] | None = None):
        self.ground_fn = ground_fn or (lambda n, e: 0.0)
        self.frames: list[tuple[float, bool]] = []
        self.world: list[tuple[float, np.ndarray, np.ndarray]] = []  # t, vehicle, subject
        self.setpoints: list[tuple[float, np.ndarray]] = []
        self.states: list[tuple[float, str]] = []
        bus.subscribe(T.TRUTH_FRAME, self._on_frame)
        bus.subscribe(T.TRUTH_WORLD, self._on_world)
        bus.subscribe(T.TRUTH_SETPOINT_RX, self._on_setpoint)
        bus.subscribe(T.SUPERVISOR, self._on_state)

    def _on_frame(self, ft: FrameTruth) -> None:
        subj = next((a for a in ft.actors if a.is_subject), None)
        self.frames.append((ft.stamp_s, subj is not None and subj.in_image))

    def _on_world(self, wt: WorldTruth) -> None:
        subj = next((a for a in wt.actors if a.is_subject), None)
        if subj is not None:
            self.world.append((wt.stamp_s, wt.vehicle_pos_ned_m.copy(), subj.centre_ned_m.copy()))

    def _on_setpoint(self, sp: SetpointReceived) -> None:
        if sp.pos_ned_m is not None:
            self.setpoints.append((sp.stamp_s, np.asarray(sp.pos_ned_m, float).copy()))

    def _on_state(self, s: SupervisorState) -> None:
        self.states.append((s.stamp_s, s.state))

    # ----------------------------------------------------------------- metrics
    def in_frame_pct(self, t0_s: float, t1_s: float = math.inf) -> float:
        """Share of frames in [t0, t1) with the subject's true centre in the image, %."""
        sel = [ok for t, ok in self.frames if t0_s <= t < t1_s]
        return 100.0 * sum(sel) / len(sel) if sel else math.nan

    def subject_at(self, t_s: float) -> np.ndarray:
        """The subject's true centre (NED m) at the truth sample nearest ``t_s``."""
        ts = np.array([w[0] for w in self.world])
        return self.world[int(np.argmin(np.abs(ts - t_s)))][2]

    def max_setpoint_distance_m(self, t0_s: float, t1_s: float) -> float:
        """Largest horizontal distance of a decoded setpoint from the true subject, m."""
        d = [
            float(np.hypot(*(p[:2] - self.subject_at(t)[:2])))
            for t, p in self.setpoints
            if t0_s <= t < t1_s
        ]
        return max(d) if d else math.nan

    def max_vehicle_distance_m(self, t0_s: float, t1_s: float) -> float:
        """Largest true horizontal vehicle–subject distance in the window, m."""
        d = [float(np.hypot(*(v[:2] - s[:2]))) for t, v, s in self.world if t0_s <= t < t1_s]
        return max(d) if d else math.nan

    def vehicle_travel_m(self, t0_s: float, t1_s: float) -> float:
        """How far the true vehicle moved horizontally between t0 and t1 (straight line), m."""
        pts = [v for t, v, _ in self.world if t0_s <= t <= t1_s]
        return float(np.hypot(*(pts[-1][:2] - pts[0][:2]))) if len(pts) > 1 else math.nan

    def min_height_above_terrain_m(self, t0_s: float = 0.0) -> float:
        """Lowest true height of the vehicle above the true ground after ``t0_s``, m."""
        h = [-v[2] - self.ground_fn(v[0], v[1]) for t, v, _ in self.world if t >= t0_s]
        return float(min(h)) if h else math.nan

    def min_setpoint_above_terrain_m(self) -> float:
        """Lowest decoded setpoint above the true ground under it, m."""
        h = [-p[2] - self.ground_fn(p[0], p[1]) for _, p in self.setpoints]
        return float(min(h)) if h else math.nan

    def state_times(self, state: str) -> list[float]:
        """When the supervisor entered ``state``, s."""
        return [t for t, s in self.states if s == state]
