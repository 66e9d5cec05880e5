"""Replay: a recording's inputs through a fresh companion, on the recorded clock.

The recorder journals every input of the companion in order (``replay/input``): the
bytes received from the flight controller, each camera frame, and each time the
periodic tasks ran, all at their exact pipeline times. :func:`replay` feeds them to a new
:class:`~chasecam.companion.pipeline.Companion` on a :class:`SimClock` set to those times,
as fast as the machine goes. The pipeline's stages are pure (DESIGN §1), so with the
recorded config and the exact frames (video ``lossless`` or ``both``) the tracks come out
identical, bit for bit; with another config or detector, :func:`diff` says what changed.

What the companion sends is not fed anywhere (the flight controller's answers are in the
recording already); it can itself be recorded (``--record OUT``).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from chasecam.bus import Bus
from chasecam.clock import SimClock
from chasecam.companion.config import DeploymentConfig
from chasecam.companion.pipeline import Companion
from chasecam.geometry import PinholeCamera
from chasecam.geometry.camera_io import load_camera
from chasecam.msgs import Frame, Setpoint, SupervisorState, TrackSet
from chasecam.msgs import topics as T
from chasecam.record import Recorder, Recording
from chasecam.schema import load


def recorded_config(rec: Recording) -> DeploymentConfig:
    """The deployment config a recording was made with (its terrain map beside it)."""
    data = dict(rec.config_data)
    comp = dict(data.get("companion", {}))
    tf = comp.get("terrain_file", "")
    if tf and not Path(tf).is_absolute():
        comp["terrain_file"] = str(rec.folder / tf)
        data["companion"] = comp
    return load(DeploymentConfig, data)


def recorded_camera(rec: Recording, config: DeploymentConfig) -> PinholeCamera:
    """The camera model the recording's pipeline used."""
    p = rec.folder / "camera.yaml"
    if p.is_file():
        return load_camera(p)
    c = config.camera
    return PinholeCamera.from_hfov(c.width_px, c.height_px, c.hfov_deg)


@dataclass
class ReplayResult:
    """What the replayed companion produced."""

    tracks: list[TrackSet] = field(default_factory=list)
    setpoints: list[Setpoint] = field(default_factory=list)
    states: list[SupervisorState] = field(default_factory=list)
    inputs: int = 0
    frames: int = 0
    missing_frames: int = 0
    exact_frames: bool = True


def replay(
    rec: Recording,
    config: DeploymentConfig | None = None,
    detector_name: str | None = None,
    record_to: Callable[[Bus, SimClock, DeploymentConfig, PinholeCamera], Recorder] | None = None,
    progress: Callable[[float], None] | None = None,
) -> ReplayResult:
    """Feed ``rec``'s inputs through a new companion.

    Parameters
    ----------
    rec : Recording
    config : DeploymentConfig, optional
        Default: the recorded one.
    detector_name : str, optional
        Overrides ``companion.detector``.
    record_to : callable, optional
        Makes a recorder of the replay (called with its bus, clock, config and camera).
    progress : callable, optional
        Called with each input's pipeline time, s.
    """
    import dataclasses

    cfg = config if config is not None else recorded_config(rec)
    if detector_name:
        cfg = dataclasses.replace(
            cfg, companion=dataclasses.replace(cfg.companion, detector=detector_name)
        )
    camera = recorded_camera(rec, cfg)
    bus, clock = Bus(), SimClock()
    comp = Companion(bus, clock, camera, cfg)
    out = ReplayResult(exact_frames=rec.has_exact_frames())
    bus.subscribe(T.TRACKS, out.tracks.append)
    bus.subscribe(T.SETPOINT, out.setpoints.append)
    bus.subscribe(T.SUPERVISOR, out.states.append)
    recorder = record_to(bus, clock, cfg, camera) if record_to is not None else None
    link, sched = comp.link, comp.scheduler
    try:
        for inp, data in rec.inputs():
            clock.set(inp.t_s)
            out.inputs += 1
            if inp.kind == "rx":
                if recorder is not None:
                    recorder.mavlink_in(data)
                link.receive(data)
            elif inp.kind == "frame":
                img = rec.frame_image(inp.seq)
                if img is None:
                    out.missing_frames += 1
                    continue
                out.frames += 1
                bus.publish(T.FRAME, Frame(inp.stamp_s, img, inp.seq, inp.camera_id or "main"))
            elif inp.kind == "tick":
                if sched.run_due(inp.t_s) and recorder is not None:
                    recorder.tick(inp.t_s)
            elif inp.kind == "pull":
                if sched.pull("control", inp.t_s, inp.within_s) and recorder is not None:
                    recorder.pull(inp.t_s, inp.within_s)
            packets = link.drain_packets()
            if recorder is not None:
                recorder.mavlink_out(packets)
            if progress is not None:
                progress(inp.t_s)
        bus.raise_errors()
    finally:
        if recorder is not None:
            recorder.close({"replay_of": str(rec.folder)})
    return out


def recorded_outputs(rec: Recording) -> ReplayResult:
    """The tracks, setpoints and supervisor states a recording holds."""
    out = ReplayResult()
    want = {T.TRACKS.name: out.tracks, T.SETPOINT.name: out.setpoints}
    want[T.SUPERVISOR.name] = out.states  # type: ignore[assignment]
    for topic, _, msg in rec.messages(set(want)):
        want[topic].append(msg)
    return out


def _track_key(ts: TrackSet) -> tuple[Any, ...]:
    return (
        ts.stamp_s,
        tuple(
            (t.track_id, t.status, t.is_subject, t.state.tobytes(), t.cov.tobytes())
            for t in ts.tracks
        ),
    )


def identical_tracks(a: list[TrackSet], b: list[TrackSet]) -> bool:
    """Same track sets: stamps, ids, statuses, subject flags, states and covariances,
    bit for bit."""
    return len(a) == len(b) and all(
        _track_key(x) == _track_key(y) for x, y in zip(a, b, strict=True)
    )


def _subject_changes(tracks: list[TrackSet]) -> list[tuple[float, int | None]]:
    out: list[tuple[float, int | None]] = []
    for ts in tracks:
        s = ts.subject()
        sid = s.track_id if s is not None else None
        if not out or out[-1][1] != sid:
            out.append((ts.stamp_s, sid))
    return out


def diff(recorded: ReplayResult, replayed: ReplayResult) -> list[str]:
    """A short summary of what the replay changed (empty when nothing did)."""
    lines: list[str] = []
    if identical_tracks(recorded.tracks, replayed.tracks):
        lines.append(f"tracks: identical ({len(recorded.tracks)} track sets, bit for bit)")
    else:
        first = next(
            (
                x.stamp_s
                for x, y in zip(recorded.tracks, replayed.tracks, strict=False)
                if _track_key(x) != _track_key(y)
            ),
            None,
        )
        ids_a = {t.track_id for ts in recorded.tracks for t in ts.tracks}
        ids_b = {t.track_id for ts in replayed.tracks for t in ts.tracks}
        lines.append(
            f"tracks: differ from t={first if first is not None else math.nan:.2f} s; "
            f"{len(recorded.tracks)} → {len(replayed.tracks)} track sets, "
            f"{len(ids_a)} → {len(ids_b)} track ids"
        )
        err = []
        rec_by_t = {ts.stamp_s: ts for ts in recorded.tracks}
        for ts in replayed.tracks:
            a = rec_by_t.get(ts.stamp_s)
            sa, sb = (a.subject() if a else None), ts.subject()
            if sa is not None and sb is not None:
                err.append(float(np.linalg.norm(sa.pos_ned_m - sb.pos_ned_m)))
        if err:
            lines.append(
                f"subject position: differs by median {np.median(err):.3f} m, "
                f"max {max(err):.3f} m over {len(err)} common frames"
            )
    ca, cb = _subject_changes(recorded.tracks), _subject_changes(replayed.tracks)
    if ca != cb:
        lines.append(
            f"subject id: {len(ca) - 1} → {len(cb) - 1} changes; recorded "
            f"{[i for _, i in ca][:8]}, replayed {[i for _, i in cb][:8]}"
        )
    n_a, n_b = len(recorded.setpoints), len(replayed.setpoints)
    d = [
        float(np.linalg.norm(a.pos_ned_m - b.pos_ned_m))
        for a, b in zip(recorded.setpoints, replayed.setpoints, strict=False)
    ]
    if n_a != n_b or any(x > 0 for x in d):
        worst = max(d) if d else math.nan
        lines.append(f"setpoints: {n_a} → {n_b}; position differs by up to {worst:.3f} m")
    else:
        lines.append(f"setpoints: identical ({n_a})")
    sa = [s.state for s in recorded.states]
    sb = [s.state for s in replayed.states]
    if sa != sb:
        lines.append(f"supervisor: {' → '.join(sa[:6])} became {' → '.join(sb[:6])}")
    return lines
