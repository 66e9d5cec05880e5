"""Stanford Drone Dataset (SDD) annotations as real trajectories for actors.

The annotation format (one line per object per video frame, ~30 fps)::

    track_id xmin ymin xmax ymax frame lost occluded generated "Label"

Box centres × the video's scale (``estimated_scales.yaml``: metres per pixel) give
ground-plane metres in the overhead image's axes (x right, y down). A track is read
without its ``lost`` samples, interpolated onto the simulation's time grid, smoothed with
a Gaussian of ``smooth_s`` (annotation jitter is a few pixels per frame, i.e. several m/s
of fake speed if differentiated raw), and placed in the world by a :class:`Placement`:
the video's centre at (origin_n, origin_e), its "up" rotated clockwise from north.

The data's licence (CC BY-NC-SA) keeps it out of the repository: it is read from a path
(default ``../shared/data/sdd`` beside the repository), and a missing folder is a clear
:class:`SddDataMissing` error, which tests turn into a skip.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np
import yaml
from numpy.typing import NDArray
from scipy.ndimage import gaussian_filter1d

from chasecam.schema import ConfigError
from chasecam.sim.world.actors import RecordedPath

VIDEO_FPS = 30.0
DEFAULT_DIR = Path(__file__).resolve().parents[3].parent / "shared" / "data" / "sdd"


class SddDataMissing(ConfigError):
    """The SDD annotations are not where they were looked for."""


@dataclass(frozen=True)
class Placement:
    """Where a video's ground plane lies in the world: centre (n, e) m, rotation deg."""

    origin_n_m: float = 0.0
    origin_e_m: float = 0.0
    rotation_deg: float = 0.0

    def to_ne(self, xy_m: NDArray[np.float64]) -> NDArray[np.float64]:
        """Image-axis metres about the video's centre (x right, y down) → (n, e), (N, 2)."""
        n0, e0 = -xy_m[:, 1], xy_m[:, 0]
        a = math.radians(self.rotation_deg)
        c, s = math.cos(a), math.sin(a)
        return np.stack(
            [self.origin_n_m + c * n0 - s * e0, self.origin_e_m + s * n0 + c * e0], axis=1
        )


@dataclass
class SddTrack:
    """One annotated object: frames (N,), box centres (N, 2) px, label."""

    track_id: int
    label: str
    frames: NDArray[np.int64]
    centre_px: NDArray[np.float64]

    @property
    def duration_s(self) -> float:
        """Time from the first to the last kept frame, s."""
        return float(self.frames[-1] - self.frames[0]) / VIDEO_FPS


class SddVideo:
    """The tracks of one video and its scale (m/px)."""

    def __init__(self, name: str, tracks: dict[int, SddTrack], scale_m_per_px: float) -> None:
        self.name = name
        self.tracks = tracks
        self.scale_m_per_px = scale_m_per_px
        allpx = np.concatenate([t.centre_px for t in tracks.values()])
        self.centre_px = 0.5 * (allpx.min(axis=0) + allpx.max(axis=0))

    def label(self, track_id: int) -> str:
        """The label of a track."""
        return self._get(track_id).label

    def _get(self, track_id: int) -> SddTrack:
        if track_id not in self.tracks:
            raise ConfigError(
                f"SDD {self.name}: no track {track_id} (ids {min(self.tracks)}–{max(self.tracks)})"
            )
        return self.tracks[track_id]

    def longest(self, label: str) -> int:
        """Id of the longest track with this label."""
        cands = [t for t in self.tracks.values() if t.label == label]
        if not cands:
            raise ConfigError(f"SDD {self.name}: no track labelled {label!r}")
        return max(cands, key=lambda t: (t.duration_s, -t.track_id)).track_id

    def busy_tracks(
        self, labels: list[str], start_s: float, count: int, exclude: set[int]
    ) -> list[int]:
        """Up to ``count`` track ids with these labels present longest after ``start_s``."""
        f0 = start_s * VIDEO_FPS

        def after(t: SddTrack) -> float:
            return float(max(0.0, t.frames[-1] - max(f0, t.frames[0])))

        cands = [
            t
            for t in self.tracks.values()
            if t.label in labels and t.track_id not in exclude and after(t) > 0
        ]
        cands.sort(key=lambda t: (-after(t), t.track_id))
        return [t.track_id for t in cands[:count]]

    def path(
        self, track_id: int, placement: Placement, rate_hz: float, smooth_s: float, start_s: float
    ) -> RecordedPath:
        """The track in world metres, resampled at ``rate_hz`` and smoothed.

        World time 0 corresponds to ``start_s`` into the video.
        """
        t = self._get(track_id)
        ts = t.frames / VIDEO_FPS
        grid = np.arange(ts[0], ts[-1] + 1e-9, 1.0 / rate_hz)
        if len(grid) < 2:
            grid = np.array([ts[0], ts[0] + 1.0 / rate_hz])
        xy = np.stack([np.interp(grid, ts, t.centre_px[:, k]) for k in (0, 1)], axis=1)
        if smooth_s > 0:
            xy = gaussian_filter1d(xy, sigma=smooth_s * rate_hz, axis=0, mode="nearest")
        xy_m = (xy - self.centre_px) * self.scale_m_per_px
        return RecordedPath(float(grid[0]) - start_s, 1.0 / rate_hz, placement.to_ne(xy_m))


def parse_annotations(path: Path) -> dict[int, SddTrack]:
    """Read an SDD ``annotations.txt``; ``lost`` samples are dropped.

    Raises
    ------
    ConfigError
        Naming the file and line of a malformed row.
    """
    rows: dict[int, tuple[list[int], list[tuple[float, float]], str]] = {}
    with path.open(encoding="utf-8") as f:
        for n, line in enumerate(f, start=1):
            parts = line.split()
            if not parts:
                continue
            try:
                tid, x0, y0, x1, y1, frame, lost = (int(v) for v in parts[:7])
                label = parts[9].strip('"')
            except (ValueError, IndexError) as exc:
                raise ConfigError(
                    f"{path}:{n}: not an SDD annotation row ({exc}): {line.strip()[:60]!r}"
                ) from exc
            if lost:
                continue
            fr, xy, _ = rows.setdefault(tid, ([], [], label))
            fr.append(frame)
            xy.append((0.5 * (x0 + x1), 0.5 * (y0 + y1)))
    out = {}
    for tid, (fr, xy, label) in rows.items():
        order = np.argsort(fr, kind="stable")
        frames = np.asarray(fr, dtype=np.int64)[order]
        keep = np.concatenate([[True], np.diff(frames) > 0])
        if keep.sum() >= 2:
            out[tid] = SddTrack(tid, label, frames[keep], np.asarray(xy, float)[order][keep])
    return out


def resolve_data_dir(data_dir: str | Path | None) -> Path:
    """The SDD folder: ``data_dir`` if given, else ``../shared/data/sdd`` beside the repo."""
    return Path(data_dir) if data_dir else DEFAULT_DIR


def load_scales(root: Path) -> dict[str, float]:
    """``scene/video`` → metres per pixel, from ``estimated_scales.yaml``."""
    p = root / "estimated_scales.yaml"
    if not p.is_file():
        raise SddDataMissing(
            f"Stanford Drone Dataset not found: {p} does not exist. The data's licence keeps "
            f"it out of the repository; give its folder with --sdd-dir or world.sdd.data_dir "
            f"(it holds estimated_scales.yaml and <scene>/<video>/annotations.txt)"
        )
    data = yaml.safe_load(p.read_text()) or {}
    out = {}
    for scene, vids in data.items():
        for vid, d in (vids or {}).items():
            out[f"{scene}/{vid}"] = float(d["scale"])
    return out


@lru_cache(maxsize=8)
def _load_cached(root: str, video: str) -> SddVideo:
    r = Path(root)
    scales = load_scales(r)
    if video not in scales:
        raise ConfigError(
            f"SDD video {video!r} has no scale in {r / 'estimated_scales.yaml'} "
            f"(known: {', '.join(sorted(scales))})"
        )
    p = r / video / "annotations.txt"
    if not p.is_file():
        raise SddDataMissing(
            f"SDD annotations {p} not found; give the data folder with "
            f"--sdd-dir or world.sdd.data_dir"
        )
    tracks = parse_annotations(p)
    if not tracks:
        raise ConfigError(f"{p}: no tracks")
    return SddVideo(video, tracks, scales[video])


def load_video(root: str | Path, video: str) -> SddVideo:
    """Tracks and scale of ``scene/video`` under the SDD folder ``root`` (cached)."""
    return _load_cached(str(Path(root).resolve()), video)


def available(root: str | Path | None = None) -> bool:
    """Whether the SDD folder with its scales file exists."""
    return (resolve_data_dir(root) / "estimated_scales.yaml").is_file()
