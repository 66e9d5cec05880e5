"""The companion's own inputs beyond its stages' configs: terrain map, beacon, EKF resets."""

from __future__ import annotations

from dataclasses import dataclass

from chasecam.schema import param


@dataclass(frozen=True)
class CompanionConfig:
    """The companion's own inputs: terrain map, the subject's beacon, EKF resets."""

    terrain_file: str = param(
        "",
        doc="Terrain map (.npz: height_amsl_m, origin_lat_deg, origin_lon_deg, spacing_m); "
        "'world': the simulator surveys the scenario's terrain into one first; empty: flat "
        "ground at home's height.",
    )
    terrain_sigma_m: float = param(
        0.5, unit="m", lo=0.0, hi=50.0, doc="One-sigma height error of the terrain map."
    )
    terrain_spacing_m: float = param(
        5.0, unit="m", lo=0.5, hi=100.0, doc="Grid step of a map surveyed from the world."
    )
    beacon_sysid: int = param(
        0, lo=-1, hi=255, doc="MAVLink system id of the subject's phone; 0 any other; -1 none."
    )
    beacon_h_acc_m: float = param(
        5.0, unit="m", lo=0.1, hi=1000.0, doc="Accuracy assumed for fixes that carry none."
    )
    beacon_gate_prob: float = param(
        0.999, lo=0.5, hi=0.999999, doc="χ² gate of a fix against the subject's prediction."
    )
    beacon_speed_max_m_s: float = param(
        20.0,
        unit="m/s",
        lo=0.5,
        hi=100.0,
        doc="With no recent track, a fix farther from the last good one than this speed "
        "allows (plus 3σ) is refused.",
    )
    split_merged_blobs: bool = param(
        True,
        doc="Cut a colour blob that looks like several people into one detection each "
        "(perception/blobsplit.py; look-alikes in a crowd). Off for a subject wearing a "
        "marker on the shirt: the marker's hole makes the splitter cut the subject itself "
        "(run, seed 1, 40 s: the column rule fired on 125 of 994 blobs, the notch rule on 106).",
    )
    position_jump_m: float = param(
        5.0,
        unit="m",
        lo=0.5,
        hi=1000.0,
        doc="A vehicle position step this far beyond its velocity is an EKF reset.",
    )
