"""The operator in the simulator: a person who taps (or boxes) the subject on the video.

A scenario's ``operator:`` block says who chooses the subject and when. At
``select_at_s`` the operator taps the true subject's pixel as drawn in the frame (the
frame truth's projected centre) plus their own error (``pixel_sigma_px``, Gaussian, on
the run's own random stream), or drags a box round it (``box``: the subject's true box
with each edge off by that error), through the companion's ``select_subject``. While
the companion answers that nothing was chosen (None), they tap again each second, as a
person would; while the subject is out of the image they wait for it. With
``reselect_after_loss_s`` ≥ 0 they choose again once the companion has had no subject
for that long. ``select_at_s`` −1: no operator (the companion's own policy chooses).

The operator sees only what a person at the page would: the frame and whether the
companion says it follows someone (the TrackSet's subject flag); the simulator's truth
stands for their eyes.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from chasecam.bus import Bus
from chasecam.msgs import TrackSet
from chasecam.msgs import topics as T
from chasecam.msgs.truth import FrameTruth
from chasecam.schema import param

OPERATOR_STREAM = 0x0F3A  # the operator's random stream (other streams are unchanged by it)
RETRY_S = 1.0


@dataclass(frozen=True)
class OperatorConfig:
    """Who chooses the subject on the video, and when (``operator:`` in a scenario)."""

    select_at_s: float = param(
        -1.0,
        unit="s",
        lo=-1.0,
        hi=3600.0,
        doc="When the operator taps the subject; -1: no operator (the policy chooses).",
    )
    pixel_sigma_px: float = param(
        6.0, unit="px", lo=0.0, hi=200.0, doc="The operator's tap (or box edge) error, 1 σ."
    )
    box: bool = param(False, doc="Drag a box round the subject instead of tapping it.")
    reselect_after_loss_s: float = param(
        -1.0,
        unit="s",
        lo=-1.0,
        hi=3600.0,
        doc="Choose again once the companion has had no subject this long; -1: never.",
    )


Select = Callable[..., "int | None"]


class Operator:
    """Plays an :class:`OperatorConfig` against a companion's ``select_subject``.

    Subscribes to the frame truth and the tracks; :meth:`step` (once per physics step,
    after the frame's pipeline) taps when it is time.
    """

    def __init__(
        self, cfg: OperatorConfig, bus: Bus, select: Select, rng: np.random.Generator
    ) -> None:
        self.cfg = cfg
        self.select = select
        self.rng = rng
        self.frame: FrameTruth | None = None
        self.chosen: int | None = None
        self.taps: list[tuple[float, tuple[float, ...], int | None]] = []  # (t, tap, answer)
        self._next_s = cfg.select_at_s
        self._lost_since: float | None = None
        self._has_subject = False
        if cfg.select_at_s >= 0:
            bus.subscribe(T.TRUTH_FRAME, self._on_frame)
            bus.subscribe(T.TRACKS, self._on_tracks)

    def _on_frame(self, ft: FrameTruth) -> None:
        self.frame = ft

    def _on_tracks(self, ts: TrackSet) -> None:
        self._has_subject = ts.subject() is not None
        if self._has_subject:
            self._lost_since = None
        elif self._lost_since is None:
            self._lost_since = ts.stamp_s

    def step(self, t_s: float) -> None:
        """Tap if it is time: the first selection, a retry, or a re-selection."""
        c = self.cfg
        if c.select_at_s < 0 or t_s < c.select_at_s or self.frame is None:
            return
        if self.chosen is not None:
            lost = self._lost_since
            if c.reselect_after_loss_s < 0 or lost is None:
                return
            if t_s - lost < c.reselect_after_loss_s:
                return
            self.chosen = None  # the subject was lost long enough: choose again
            self._next_s = t_s
        if t_s < self._next_s:
            return
        subj = next((a for a in self.frame.actors if a.is_subject), None)
        if subj is None or not subj.in_image or subj.visible_fraction <= 0.0:
            return  # nothing to tap: wait for the subject to come into view
        self._next_s = t_s + RETRY_S
        s = c.pixel_sigma_px
        if c.box:
            x, y, w, h = (float(v) for v in subj.box_xywh_px)
            x0, y0, x1, y1 = np.array([x, y, x + w, y + h]) + self.rng.normal(0.0, s, 4)
            box = (min(x0, x1), min(y0, y1), abs(x1 - x0), abs(y1 - y0))
            self.chosen = self.select(box_xywh_px=box)
            self.taps.append((t_s, box, self.chosen))
        else:
            u, v = subj.centre_px + self.rng.normal(0.0, s, 2)
            self.chosen = self.select(pixel_xy=(float(u), float(v)))
            self.taps.append((t_s, (float(u), float(v)), self.chosen))
        if self.chosen is not None:
            self._lost_since = None
