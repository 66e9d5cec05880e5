"""The ``--record`` options shared by ``chasecam fly``, ``sim`` and ``replay``."""

from __future__ import annotations

import argparse
from typing import Any

from chasecam.schema import ConfigError


def add_record_args(p: argparse.ArgumentParser, video_default: str) -> None:
    """Add ``--record DIR``, ``--record-max-gb``, ``--record-video``."""
    p.add_argument(
        "--record",
        metavar="DIR",
        default=None,
        help="record the flight into a new folder under DIR: flight.tlog (MAVLink), video, "
        "every bus message as MCAP, the config (docs/recording.md)",
    )
    p.add_argument(
        "--record-max-gb",
        type=float,
        default=0.0,
        metavar="GB",
        help="quota of the recording: past it the oldest video, then MCAP segments are "
        "deleted (warning at 90 %%; default: none)",
    )
    p.add_argument(
        "--record-video",
        choices=("jpeg", "lossless", "both", "none"),
        default=video_default,
        help="jpeg: a viewable MJPEG stream; lossless: the exact pixels (zstd, ~18 MB/s at "
        "640x480 30 fps; replay is then bit for bit); both; none "
        f"(default: {video_default})",
    )


def record_options(args: argparse.Namespace) -> Any:
    """The recording options (:class:`~chasecam.record.RecordOptions`), or None without
    ``--record``."""
    from chasecam.record import RecordOptions

    if not getattr(args, "record", None):
        return None
    if not args.record_max_gb >= 0:
        raise ConfigError(f"--record-max-gb must be ≥ 0, got {args.record_max_gb}")
    return RecordOptions(video=args.record_video, max_gb=args.record_max_gb)
