"""Record a run's observation sequence, with ground truth, so other trackers get the same data.

A :class:`Recorder` subscribes to a bus: every ObservationSet becomes one
:class:`RecordedStep` holding the observations as arrays (positions, covariances,
descriptors, pixel boxes) and the truth at that moment (actor ids, centres, velocities,
whether each is in the image, which is the subject). :func:`save` writes a recording
to one ``.npz`` file (ragged arrays flattened with offsets; no pickles), :func:`load`
reads it back. :func:`synthetic_recording` makes a recording without rendering, from
the simulator's walkers observed with Gaussian noise (and optional clutter), for
tracker benchmarks at 10 or 100 targets.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from chasecam.bus import Bus
from chasecam.msgs import ObservationSet
from chasecam.msgs import topics as T
from chasecam.msgs.core import COMMON_SOURCES
from chasecam.msgs.truth import FrameTruth, WorldTruth
from chasecam.sim.config import ActorConfig
from chasecam.sim.world import World
from chasecam.tracking import MultiTargetTracker
from chasecam.tracking.tracker import StepReport

FloatArray = NDArray[np.float64]
DESC_DIM = 8


@dataclass(frozen=True)
class RecordedStep:
    """One observation set and the truth at its time.

    Attributes
    ----------
    stamp_s : float
    z_m : (M, 3) observed NED positions;  R_m2 : (M, 3, 3) their covariances.
    desc : (M, D) descriptors (NaN rows: none);  box_px : (M, 4) pixel boxes (NaN: none).
    truth_ids : (K,) actor ids;  truth_pos_m : (K, 3) centres;  truth_vel_m_s : (K, 3).
    truth_visible : (K,) bool, in the image this frame;  subject_id : int.
    truth_vis_frac : (K,) share of each actor's silhouette seen this frame (inside the
        image and not hidden by a nearer actor or a tree), 0–1; None: not recorded.
    common_m : (M, 3, len(COMMON_SOURCES)) the observations' common-mode factors L
        (``Observation.common_ned_m``; zeros for an observation without one); None: not
        recorded (the tracker then treats all of R as independent).
    """

    stamp_s: float
    z_m: FloatArray
    R_m2: FloatArray
    desc: FloatArray
    box_px: FloatArray
    truth_ids: NDArray[np.int64]
    truth_pos_m: FloatArray
    truth_vel_m_s: FloatArray
    truth_visible: NDArray[np.bool_]
    subject_id: int
    truth_vis_frac: FloatArray | None = None
    common_m: FloatArray | None = None

    def visible_fraction(self) -> FloatArray:
        """(K,) visible fractions (1 where in the image, 0 elsewhere, if not recorded)."""
        if self.truth_vis_frac is not None:
            return self.truth_vis_frac
        return self.truth_visible.astype(np.float64)

    def descriptors(self) -> list[FloatArray | None]:
        """Descriptors as the tracker takes them (None where absent)."""
        return [None if not np.all(np.isfinite(d)) else d for d in self.desc]

    def feed(self, tracker: MultiTargetTracker) -> StepReport:
        """Give this step's observations to ``tracker`` exactly as the companion did."""
        return tracker.step_arrays(
            self.stamp_s, self.z_m, self.R_m2, self.desc, self.box_px, self.common_m
        )


class Recorder:
    """Collects :class:`RecordedStep` from a bus (observations + truth topics)."""

    def __init__(self, bus: Bus) -> None:
        self.steps: list[RecordedStep] = []
        self._world: WorldTruth | None = None
        self._visible: dict[int, bool] = {}
        self._vis_frac: dict[int, float] = {}
        bus.subscribe(T.TRUTH_WORLD, self._on_world)
        bus.subscribe(T.TRUTH_FRAME, self._on_frame_truth)
        bus.subscribe(T.OBSERVATIONS, self._on_obs)

    def _on_world(self, w: WorldTruth) -> None:
        self._world = w

    def _on_frame_truth(self, f: FrameTruth) -> None:
        self._visible = {a.actor_id: bool(a.in_image) for a in f.actors}
        self._vis_frac = {a.actor_id: float(a.visible_fraction) for a in f.actors}

    def _on_obs(self, obs: ObservationSet) -> None:
        if self._world is None:
            return
        m = len(obs.observations)
        z = np.array([o.pos_ned_m for o in obs.observations]).reshape(m, 3)
        R = np.array([o.cov_ned_m2 for o in obs.observations]).reshape(m, 3, 3)
        desc = np.full((m, DESC_DIM), np.nan)
        box = np.full((m, 4), np.nan)
        common = np.zeros((m, 3, len(COMMON_SOURCES)))
        for i, o in enumerate(obs.observations):
            if o.common_ned_m is not None:
                common[i] = o.common_ned_m
            if o.detection is not None:
                box[i] = o.detection.box_xywh_px
                if o.detection.descriptor.shape == (DESC_DIM,):
                    desc[i] = o.detection.descriptor
        actors = self._world.actors
        subject = next((a.actor_id for a in actors if a.is_subject), -1)
        self.steps.append(
            RecordedStep(
                obs.stamp_s,
                z,
                R,
                desc,
                box,
                np.array([a.actor_id for a in actors], dtype=np.int64),
                np.array([a.centre_ned_m for a in actors]).reshape(-1, 3),
                np.array([a.vel_ned_m_s for a in actors]).reshape(-1, 3),
                np.array([self._visible.get(a.actor_id, False) for a in actors], dtype=bool),
                subject,
                np.array([self._vis_frac.get(a.actor_id, 0.0) for a in actors]),
                common,
            )
        )


def save(steps: list[RecordedStep], path: str | Path) -> None:
    """Write ``steps`` to ``path`` (.npz)."""

    def ragged(name: str) -> tuple[NDArray[np.int64], FloatArray]:
        parts = [getattr(s, name) for s in steps]
        off = np.cumsum([0] + [len(p) for p in parts]).astype(np.int64)
        return off, (np.concatenate(parts) if parts else np.zeros(0))

    out: dict[str, NDArray[np.generic]] = {
        "stamp_s": np.array([s.stamp_s for s in steps]),
        "subject_id": np.array([s.subject_id for s in steps], dtype=np.int64),
    }
    for name in ("z_m", "R_m2", "desc", "box_px"):
        out["obs_off"], out[name] = ragged(name)
    for name in ("truth_ids", "truth_pos_m", "truth_vel_m_s", "truth_visible"):
        out["truth_off"], out[name] = ragged(name)
    if steps and all(s.truth_vis_frac is not None for s in steps):
        out["truth_off"], out["truth_vis_frac"] = ragged("truth_vis_frac")
    if steps and all(s.common_m is not None for s in steps):
        out["obs_off"], out["common_m"] = ragged("common_m")
    np.savez_compressed(Path(path), **out)  # type: ignore[arg-type]


def load(path: str | Path) -> list[RecordedStep]:
    """Read a recording written by :func:`save`.

    Raises
    ------
    ValueError
        If the file is not a chasecam recording (names the missing array).
    """
    with np.load(Path(path), allow_pickle=False) as f:
        need = ("stamp_s", "obs_off", "truth_off", "z_m", "R_m2", "truth_ids")
        missing = [k for k in need if k not in f.files]
        if missing:
            raise ValueError(f"{path}: not a chasecam recording (missing {', '.join(missing)})")
        d = {k: f[k] for k in f.files}
    oo, to = d["obs_off"], d["truth_off"]
    k = len(COMMON_SOURCES)
    steps = []
    for i, t in enumerate(d["stamp_s"]):
        a, b, c, e = oo[i], oo[i + 1], to[i], to[i + 1]
        steps.append(
            RecordedStep(
                float(t),
                d["z_m"][a:b].reshape(-1, 3),
                d["R_m2"][a:b].reshape(-1, 3, 3),
                d["desc"][a:b].reshape(-1, DESC_DIM),
                d["box_px"][a:b].reshape(-1, 4),
                d["truth_ids"][c:e],
                d["truth_pos_m"][c:e].reshape(-1, 3),
                d["truth_vel_m_s"][c:e].reshape(-1, 3),
                d["truth_visible"][c:e].astype(bool),
                int(d["subject_id"][i]),
                d["truth_vis_frac"][c:e] if "truth_vis_frac" in d else None,
                d["common_m"][a:b].reshape(-1, 3, k) if "common_m" in d else None,
            )
        )
    return steps


def synthetic_recording(
    n_targets: int,
    n_steps: int,
    rng: np.random.Generator,
    rate_hz: float = 10.0,
    sigma_m: float = 0.3,
    p_detect: float = 1.0,
    clutter_per_step: int = 0,
    spacing_m: float = 6.0,
) -> list[RecordedStep]:
    """Walkers of the simulator observed directly with Gaussian position noise.

    ``n_targets`` walkers start on a grid ``spacing_m`` apart with random headings;
    each step each is detected with probability ``p_detect`` at its true centre plus
    N(0, σ² I); ``clutter_per_step`` false observations fall uniformly over the area.
    """
    side = int(np.ceil(np.sqrt(n_targets)))
    actors = []
    for k in range(n_targets):
        actors.append(
            ActorConfig(
                start_n_m=spacing_m * (k // side),
                start_e_m=spacing_m * (k % side),
                heading_deg=float(rng.uniform(-180, 180)),
                speed_m_s=float(rng.uniform(0.8, 2.0)),
                is_subject=(k == 0),
                roam_radius_m=5000.0,
            )
        )
    world = World(actors, rng)
    dt = 1.0 / rate_hz
    R = np.eye(3) * sigma_m**2
    extent = spacing_m * side
    steps = []
    for i in range(n_steps):
        world.step(dt)
        truth = world.truth()
        pos = np.array([a.centre_ned_m for a in truth])
        det = rng.random(n_targets) < p_detect
        z = pos[det] + rng.normal(0.0, sigma_m, (int(det.sum()), 3))
        if clutter_per_step:
            cl = np.column_stack(
                [
                    rng.uniform(-5, extent + 5, (clutter_per_step, 2)),
                    np.full(clutter_per_step, pos[0, 2]),
                ]
            )
            z = np.vstack([z, cl])
        z = z[rng.permutation(len(z))]
        m = len(z)
        steps.append(
            RecordedStep(
                (i + 1) * dt,
                z,
                np.broadcast_to(R, (m, 3, 3)).copy(),
                np.full((m, DESC_DIM), np.nan),
                np.full((m, 4), np.nan),
                np.array([a.actor_id for a in truth], dtype=np.int64),
                pos,
                np.array([a.vel_ned_m_s for a in truth]),
                np.ones(n_targets, dtype=bool),
                1,
            )
        )
    return steps
