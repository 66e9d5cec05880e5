"""The commands the page may send, and their validation (only these, each checked).

A command is a JSON object ``{"cmd": NAME, "args": {...}}`` of at most
``MAX_BODY_BYTES``. Arguments are numbers (never booleans, never NaN or infinite) within
the ranges below; a missing, extra or out-of-range argument refuses the whole command
with a message saying what was wrong. Image coordinates are pixels of the camera image
(the page converts from the size it displays).
"""

from __future__ import annotations

import json
import math
from typing import Any

MAX_BODY_BYTES = 2048

#: optional arguments: the frame the operator saw (its sequence number, from the telemetry)
OPTIONAL: dict[str, tuple[str, ...]] = {"select": ("seq",), "select_box": ("seq",)}
#: name → (argument names, what it does)
COMMANDS: dict[str, tuple[tuple[str, ...], str]] = {
    "select": (("u", "v"), "the track under this pixel of the video becomes the subject"),
    "select_box": (
        ("x", "y", "w", "h"),
        "the track in this box becomes the subject; else its appearance is learnt",
    ),
    "engage": ((), "start the chase (GUIDED)"),
    "stop": ((), "stop the chase: hold where the vehicle is, stop commanding"),
    "hold": ((), "BRAKE: stop and stay (needs consent.mode_changes)"),
    "rtl": ((), "return to launch (needs consent.mode_changes)"),
    "land": ((), "land where it is (needs consent.mode_changes)"),
}
FLIGHT_COMMANDS = ("engage", "stop", "hold", "rtl", "land")


class CommandError(ValueError):
    """A command that is refused before it reaches the pipeline (HTTP 400)."""


def parse(body: bytes | str, width_px: int, height_px: int) -> tuple[str, dict[str, float]]:
    """Validate one command; returns (name, args) or raises :class:`CommandError`."""
    if len(body) > MAX_BODY_BYTES:
        raise CommandError(f"command larger than {MAX_BODY_BYTES} bytes")
    try:
        obj = json.loads(body)
    except (ValueError, UnicodeDecodeError) as exc:
        raise CommandError(f"not JSON: {exc}") from None
    return validate(obj, width_px, height_px)


def validate(obj: Any, width_px: int, height_px: int) -> tuple[str, dict[str, float]]:
    """Validate an already decoded command object."""
    if not isinstance(obj, dict):
        raise CommandError('a command is a JSON object {"cmd": NAME, "args": {...}}')
    extra = set(obj) - {"cmd", "args"}
    if extra:
        raise CommandError(f"unknown field(s) {sorted(extra)}")
    name = obj.get("cmd")
    if not isinstance(name, str) or name not in COMMANDS:
        raise CommandError(f"unknown command {str(name)[:40]!r}; known: {', '.join(COMMANDS)}")
    args = obj.get("args", {})
    if not isinstance(args, dict):
        raise CommandError("args must be an object")
    want = COMMANDS[name][0]
    opt = OPTIONAL.get(name, ())
    if not set(want) <= set(args) <= set(want) | set(opt):
        raise CommandError(
            f"{name} takes {list(want)}{' and optionally ' + str(list(opt)) if opt else ''}, "
            f"got {sorted(map(str, args))[:8]}"
        )
    out: dict[str, float] = {}
    for k in [*want, *(o for o in opt if o in args)]:
        v = args[k]
        if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
            raise CommandError(f"{name}.{k} must be a finite number")
        out[k] = float(v)
    if "seq" in out and not (out["seq"] == int(out["seq"]) and -1 <= out["seq"] < 2**53):
        raise CommandError(f"{name}.seq must be a frame number")
    W, H = float(width_px), float(height_px)
    if name == "select" and not (0 <= out["u"] <= W and 0 <= out["v"] <= H):
        raise CommandError(f"select: pixel outside the {width_px}×{height_px} image")
    if name == "select_box":
        x, y, w, h = out["x"], out["y"], out["w"], out["h"]
        if not (0 <= x and 0 <= y and w >= 4 and h >= 4 and x + w <= W and y + h <= H):
            raise CommandError(f"select_box: box not inside the {width_px}×{height_px} image")
    return name, out
