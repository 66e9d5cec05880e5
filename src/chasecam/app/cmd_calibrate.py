"""``chasecam calibrate``: camera intrinsics and distortion from chessboard images."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from chasecam.schema import ConfigError


def _board(text: str) -> tuple[int, int]:
    try:
        cols, rows = (int(x) for x in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"--board wants COLSxROWS inner corners, e.g. 9x6; got {text!r}"
        ) from None
    if cols < 2 or rows < 2:
        raise argparse.ArgumentTypeError("--board needs at least 2x2 inner corners")
    return cols, rows


def _cmd(args: argparse.Namespace) -> int:
    from chasecam.geometry.calibration import calibrate, read_images
    from chasecam.geometry.camera_io import save_ros_yaml

    if not args.square > 0:
        raise ConfigError(f"--square must be a positive length in metres, got {args.square}")
    try:
        images = read_images(args.images)
        total = len(images)
        done = [0]

        def tick(name: str) -> None:
            done[0] += 1
            if sys.stderr.isatty():
                print(
                    f"\r  finding corners {done[0]}/{total}: {name[:40]:40s}",
                    end="",
                    file=sys.stderr,
                    flush=True,
                )

        res = calibrate(images, *args.board, args.square, progress=tick)
    except ValueError as exc:
        raise ConfigError(str(exc)) from exc
    if sys.stderr.isatty():
        print(file=sys.stderr)
    c = res.camera
    print(
        f"calibrated from {len(res.used)} of {total} images ({len(res.rejected)} without a board"
        + (f": {', '.join(res.rejected)})" if res.rejected else ")")
    )
    print(f"  image       {c.width_px} x {c.height_px} px")
    print(f"  fx, fy      {c.fx_px:.2f}, {c.fy_px:.2f} px")
    print(f"  cx, cy      {c.cx_px:.2f}, {c.cy_px:.2f} px")
    print(
        f"  distortion  k1 {c.dist[0]:.5f} k2 {c.dist[1]:.5f} p1 {c.dist[2]:.5f} "
        f"p2 {c.dist[3]:.5f} k3 {c.dist[4]:.5f}"
    )
    print(f"  reprojection error RMS {res.rms_px:.3f} px (worst image {max(res.per_image_px):.3f})")
    save_ros_yaml(c, args.out)
    print(f"written to {args.out} (ROS camera_info YAML)")
    return 0


def register(sub: Any) -> None:
    """Add the ``calibrate`` subcommand."""
    p = sub.add_parser(
        "calibrate",
        help="calibrate the camera from chessboard images (cv2.calibrateCamera)",
        description="Find a chessboard in every image of a folder, calibrate intrinsics and "
        "distortion with OpenCV, report the reprojection error and save a ROS camera_info "
        "YAML that chasecam (and ROS) can load.",
    )
    p.add_argument("--images", required=True, metavar="DIR", help="folder of board images")
    p.add_argument(
        "--board",
        type=_board,
        default=(9, 6),
        metavar="COLSxROWS",
        help="inner corners of the board (default 9x6)",
    )
    p.add_argument(
        "--square",
        type=float,
        default=0.025,
        metavar="METRES",
        help="side of one square, m (default 0.025)",
    )
    p.add_argument(
        "--out",
        default="camera.yaml",
        metavar="FILE",
        help="where to write the calibration (default camera.yaml)",
    )
    p.set_defaults(func=_cmd)
