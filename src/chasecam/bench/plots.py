"""The suite's figures (PNG, matplotlib's Agg backend): one set per scenario, modes overlaid.

- ``<scenario>-topdown.png``: north-east trajectories, one panel per mode — the true
  vehicle, the true subject, the companion's estimate of the subject, its setpoints;
- ``<scenario>-framing.png``: framing error (image widths, log scale) and the share of
  the last second's frames with the subject in the image, over time, per mode;
- ``<scenario>-uncertainty.png``: the subject track's 1σ and 2σ horizontal ellipses
  about its estimate beside the true subject, at equal intervals, a row per mode.

Each figure shows one seed (the lowest that ran) of each mode.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from .suite import Series

COLOURS = {
    "vision": "tab:blue",
    "beacon": "tab:orange",
    "fc-follow": "tab:green",
    "fused": "tab:red",
}


def _plt():  # type: ignore[no-untyped-def]
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _ellipse_xy(mean: np.ndarray, cov: np.ndarray, k: float, n: int = 64) -> np.ndarray:
    """Points (n, 2) of the k-σ ellipse of a 2-D Gaussian (north, east)."""
    w, v = np.linalg.eigh(0.5 * (cov + cov.T))
    w = np.clip(w, 0.0, None)
    a = np.linspace(0.0, 2 * math.pi, n)
    circle = np.stack([np.cos(a), np.sin(a)], axis=1)
    return mean + k * (circle * np.sqrt(w)) @ v.T


def _gapped(t: np.ndarray, xy: np.ndarray, gap_s: float = 1.0) -> np.ndarray:
    """``xy`` (n, 2) with a NaN row wherever consecutive samples are over ``gap_s`` apart, so
    a line is not drawn across a time without an estimate."""
    if len(t) < 2:
        return xy
    cut = np.flatnonzero(np.diff(t) > gap_s) + 1
    return np.insert(xy.astype(float), cut, np.nan, axis=0)


def plot_scenario(scenario: str, runs: Mapping[str, Series], out_dir: Path) -> list[Path]:
    """Write the scenario's three figures for ``runs`` (mode → series); their paths."""
    if not runs:
        return []
    plt = _plt()
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = [
        _topdown(plt, scenario, runs, out_dir / f"{scenario}-topdown.png"),
        _framing(plt, scenario, runs, out_dir / f"{scenario}-framing.png"),
        _uncertainty(plt, scenario, runs, out_dir / f"{scenario}-uncertainty.png"),
    ]
    return paths


def _topdown(plt, scenario: str, runs: Mapping[str, Series], path: Path) -> Path:  # type: ignore[no-untyped-def]
    n = len(runs)
    fig, axes = plt.subplots(1, n, figsize=(5.2 * n, 5.0), squeeze=False)
    for ax, (mode, s) in zip(axes[0], runs.items(), strict=True):
        # east to the right, north up
        ax.plot(s.subject_ne[:, 1], s.subject_ne[:, 0], color="k", lw=1.5, label="subject (truth)")
        if len(s.est_ne):
            est = _gapped(s.est_t, s.est_ne)
            ax.plot(est[:, 1], est[:, 0], color="tab:purple", lw=1.0, ls="--",
                    label="subject (estimate)")  # fmt: skip
        ax.plot(s.vehicle_ne[:, 1], s.vehicle_ne[:, 0], color=COLOURS.get(mode, "tab:gray"),
                lw=1.2, label="vehicle (truth)")  # fmt: skip
        if len(s.sp_ne):
            ax.plot(s.sp_ne[:, 1], s.sp_ne[:, 0], ".", ms=1.5, color="0.6", label="setpoints")
        if len(s.world_t):
            ax.plot(s.subject_ne[0, 1], s.subject_ne[0, 0], "o", color="k", ms=4)
            ax.plot(s.vehicle_ne[0, 1], s.vehicle_ne[0, 0], "o", ms=4,
                    color=COLOURS.get(mode, "tab:gray"))  # fmt: skip
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_xlabel("east (m)")
        ax.set_ylabel("north (m)")
        ax.set_title(f"{scenario}: {mode}")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="best")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def _in_frame_share(s: Series, window_s: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """The share (%) of the frames in the trailing ``window_s`` with the subject in the image."""
    t = s.frame_t
    if not len(t):
        return t, t
    c = np.concatenate([[0], np.cumsum(s.in_image.astype(float))])
    lo = np.searchsorted(t, t - window_s, side="right")
    idx = np.arange(len(t)) + 1
    return t, 100.0 * (c[idx] - c[lo]) / np.maximum(idx - lo, 1)


def _framing(plt, scenario: str, runs: Mapping[str, Series], path: Path) -> Path:  # type: ignore[no-untyped-def]
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(10, 6), sharex=True)
    for mode, s in runs.items():
        c = COLOURS.get(mode, "tab:gray")
        err = np.where(np.isfinite(s.framing_err), s.framing_err, np.nan)
        a1.plot(s.frame_t, np.clip(err, 1e-4, None), lw=0.7, color=c, label=mode)
        t, share = _in_frame_share(s)
        a2.plot(t, share, lw=1.0, color=c, label=mode)
    warm = [s.warmup_s for s in runs.values() if math.isfinite(s.warmup_s)]
    if warm:
        for ax in (a1, a2):
            ax.axvspan(0.0, warm[0], color="0.9", zorder=0, label="warm-up (not scored)")
    a1.set_yscale("log")
    a1.set_ylabel("framing error (image widths)")
    a1.set_title(f"{scenario}: framing error and in-frame share over time")
    a1.grid(alpha=0.3, which="both")
    a1.legend(fontsize=8)
    a2.set_ylabel("in frame, last 1 s (%)")
    a2.set_ylim(-5, 105)
    a2.set_xlabel("simulated time (s)")
    a2.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def _uncertainty(  # type: ignore[no-untyped-def]
    plt, scenario: str, runs: Mapping[str, Series], path: Path, n_snap: int = 6
) -> Path:
    rows = len(runs)
    fig, axes = plt.subplots(rows, n_snap, figsize=(2.3 * n_snap, 2.5 * rows), squeeze=False)
    for r, (mode, s) in enumerate(runs.items()):
        for k in range(n_snap):
            ax = axes[r, k]
            ax.set_xticks([])
            ax.set_yticks([])
            if k == 0:
                ax.set_ylabel(mode)
            if not len(s.est_t):
                ax.text(0.5, 0.5, "no subject track", ha="center", va="center", fontsize=8,
                        transform=ax.transAxes)  # fmt: skip
                continue
            # equal intervals of time over the track's life, the nearest estimate to each
            t0, t1 = s.est_t[0], s.est_t[-1]
            i = int(np.argmin(np.abs(s.est_t - (t0 + k * (t1 - t0) / max(n_snap - 1, 1)))))
            t, m, cov = s.est_t[i], s.est_ne[i], s.est_cov_ne[i]
            j = int(np.argmin(np.abs(s.world_t - t))) if len(s.world_t) else -1
            half = 3.0 * math.sqrt(max(float(np.max(np.linalg.eigvalsh(cov))), 0.0)) + 1.0
            for sig, ls in ((1.0, "-"), (2.0, "--")):
                xy = _ellipse_xy(m, cov, sig)
                ax.plot(xy[:, 1], xy[:, 0], ls, color="tab:purple", lw=1.0)
            ax.plot(m[1], m[0], "+", color="tab:purple")
            if j >= 0:
                tru = s.subject_ne[j]
                ax.plot(tru[1], tru[0], "o", color="k", ms=3)
                half = max(half, 1.2 * float(np.max(np.abs(tru - m))))
            ax.set_xlim(m[1] - half, m[1] + half)
            ax.set_ylim(m[0] - half, m[0] + half)
            ax.set_aspect("equal")
            ax.set_title(f"t={t:.0f} s, ±{half:.1f} m", fontsize=8)
    fig.suptitle(
        f"{scenario}: subject track, 1σ/2σ horizontal ellipses (purple) and truth (black)",
        fontsize=10,
    )
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path
