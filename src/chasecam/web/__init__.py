"""The operator's web page (DESIGN §4 web): video with overlays, a map, the HUD and the
controls, served from the companion by FastAPI + uvicorn on a background thread.

The page is a bus subscriber (:class:`~chasecam.web.telemetry.WebState`); its commands
reach the single-threaded pipeline only through the
:class:`~chasecam.companion.operator.CommandQueue` the pipeline drains.
"""

from chasecam.web.server import WebServer
from chasecam.web.telemetry import WebState

__all__ = ["WebServer", "WebState"]


def parse_hostport(spec: str, default_port: int = 8080) -> tuple[str, int]:
    """``HOST:PORT``, ``HOST``, ``PORT`` or ``[V6]:PORT`` → (host, port); ValueError if not."""
    s = spec.strip()
    if s.isdigit():
        host, port = "127.0.0.1", int(s)
    elif s.startswith("["):
        end = s.find("]")
        if end < 0:
            raise ValueError(f"--web {spec!r}: unclosed '['")
        host, rest = s[1:end], s[end + 1 :]
        port = int(rest[1:]) if rest.startswith(":") and rest[1:].isdigit() else default_port
    elif s.count(":") == 1:
        host, p = s.split(":")
        if not p.isdigit():
            raise ValueError(f"--web {spec!r}: the port must be a number")
        port = int(p)
    else:
        host, port = s, default_port
    if not 0 <= port <= 65535 or not host:
        raise ValueError(f"--web {spec!r}: give HOST:PORT, e.g. 127.0.0.1:8080")
    return host, port


def serve(
    operator: object,
    commands: object,
    spec: str,
    allowed_hosts: tuple[str, ...] = (),
    video_fps: float = 15.0,
) -> WebServer:
    """Start the page for ``operator``/``commands`` on ``spec`` (HOST:PORT); tells a ground
    station's camera component the page's MJPEG unless an RTSP URL is configured."""
    from chasecam.companion.operator import CommandQueue, Operator

    assert isinstance(operator, Operator) and isinstance(commands, CommandQueue)
    host, port = parse_hostport(spec)
    server = WebServer(WebState(operator), commands, host, port, allowed_hosts, video_fps)
    server.start()
    cam = operator.companion.link.camera
    if cam is not None and not cam.stream_uri:
        cam.stream_uri = server.stream_url
    return server
