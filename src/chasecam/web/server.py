"""The operator's web page: a FastAPI app served by uvicorn on a background thread.

Endpoints (token = the operator's or the viewer's, see :mod:`chasecam.web.security`):

=====================  =========  ==============================================
``GET /``              token      the page (HTML; its script and style under /static)
``GET /static/…``      none       the page's own JS and CSS (package files)
``GET /video.mjpg``    token      MJPEG of the companion's frames, ≤ ``video_fps``
``GET /frame.jpg``     token      the newest frame
``GET /api/state``     token      the telemetry once (JSON)
``POST /api/command``  operator   one command (:mod:`chasecam.web.commands`)
``WS /ws``             token      telemetry at 10 Hz; the operator may send commands
=====================  =========  ==============================================

Every request: Host checked (400), a foreign Origin refused (403), a global rate limit
(429) before any work, security headers (CSP 'self', no referrer: the token is in the
URL, no caching). Commands: operator token only (a viewer's 403), validated (400), rate
limited (429), handed to the pipeline thread through the command queue (503 when it is
full), answered with the pipeline's result (200 done, 409 refused, 504 no answer).
"""

from __future__ import annotations

import asyncio
import json
import logging
import socket
import threading
from importlib import resources
from typing import Any

import uvicorn
from fastapi import FastAPI, Request, WebSocket, WebSocketDisconnect
from fastapi.responses import HTMLResponse, JSONResponse, Response, StreamingResponse
from starlette.staticfiles import StaticFiles

from chasecam.companion.operator import CommandQueue
from chasecam.web.commands import MAX_BODY_BYTES, CommandError, parse
from chasecam.web.security import HostPolicy, TokenBucket, Tokens
from chasecam.web.telemetry import WebState

log = logging.getLogger("chasecam.web")
STATIC = resources.files("chasecam.web") / "static"
TELEMETRY_PERIOD_S = 0.1
COMMAND_TIMEOUT_S = 3.0
MAX_VIDEO_CLIENTS = 4
WS_MAX_ERRORS = 20
TARPIT_S = 0.01
MAX_REFUSED = 20  # refusals a connection may collect before it is closed
CSP = (
    "default-src 'self'; img-src 'self' data: blob:; connect-src 'self'; "
    "script-src 'self'; style-src 'self'; frame-ancestors 'none'; base-uri 'none'"
)
NO_TOKEN_PAGE = (
    "<!doctype html><title>chasecam</title><p>This page needs its token: open the URL "
    "that <code>chasecam fly --web</code> printed (…/?token=…).</p>"
)


def _token(request_or_ws: Request | WebSocket) -> str | None:
    q = request_or_ws.query_params.get("token")
    if q:
        return q
    auth = request_or_ws.headers.get("authorization", "")
    return auth[7:].strip() if auth.lower().startswith("bearer ") else None


SECURITY_HEADERS = [
    (b"content-security-policy", CSP.encode()),
    (b"referrer-policy", b"no-referrer"),
    (b"x-content-type-options", b"nosniff"),
    (b"x-frame-options", b"DENY"),
]


class Guard:
    """Pure ASGI middleware in front of everything HTTP: Host (400), the global rate limit
    (429) and a foreign Origin on anything but GET (403) are refused before any routing;
    every response gets the security headers (and no-store unless it says otherwise)."""

    def __init__(self, app: Any, policy: HostPolicy, flood: TokenBucket) -> None:
        self.app, self.policy, self.flood = app, policy, flood
        self.refused: dict[Any, int] = {}  # refusals per connection (client address)

    async def __call__(self, scope: Any, receive: Any, send: Any) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        headers = {k: v for k, v in scope["headers"] if k in (b"host", b"origin")}
        host = headers.get(b"host", b"").decode("latin-1") or None
        origin = headers.get(b"origin")
        why = None
        if not self.policy.host_ok(host):
            why = (400, b"unknown Host")
        elif not self.flood.take():
            # a tarpit: a client that ignores 429 is slowed down, and the loop, idle
            # meanwhile, leaves the interpreter to the pipeline
            await asyncio.sleep(TARPIT_S)
            why = (429, b"too many requests")
        elif scope["method"] not in ("GET", "HEAD") and not self.policy.origin_ok(
            None if origin is None else origin.decode("latin-1"), host
        ):
            why = (403, b"foreign Origin")
        client = scope.get("client")
        if why is not None:
            n = self.refused.get(client, 0) + 1
            if len(self.refused) > 1024:
                self.refused.clear()
            self.refused[client] = n
            body = b'{"ok": false, "text": "' + why[1] + b'"}'
            extra = []
            if n >= MAX_REFUSED:  # a client that ignores 429s loses its connection
                extra = [(b"connection", b"close")]
                self.refused.pop(client, None)
            await send(
                {
                    "type": "http.response.start",
                    "status": why[0],
                    "headers": [
                        (b"content-type", b"application/json"),
                        (b"content-length", str(len(body)).encode()),
                        *SECURITY_HEADERS,
                        *extra,
                    ],
                }
            )
            await send({"type": "http.response.body", "body": body})
            return

        async def send_with_headers(msg: Any) -> None:
            if msg["type"] == "http.response.start":
                hs = list(msg.get("headers", []))
                names = {k.lower() for k, _ in hs}
                hs += [h for h in SECURITY_HEADERS if h[0] not in names]
                if b"cache-control" not in names:
                    hs.append((b"cache-control", b"no-store"))
                msg = {**msg, "headers": hs}
            await send(msg)

        await self.app(scope, receive, send_with_headers)


def make_app(
    state: WebState,
    commands: CommandQueue,
    tokens: Tokens,
    policy: HostPolicy,
    video_fps: float = 15.0,
    requests_per_s: float = 50.0,
    commands_per_s: float = 5.0,
) -> Any:
    """The page's ASGI app behind its :class:`Guard` (see the module docstring)."""
    app = FastAPI(docs_url=None, redoc_url=None, openapi_url=None)
    flood = TokenBucket(requests_per_s, 2 * requests_per_s)
    cmd_bucket = TokenBucket(commands_per_s, 2 * commands_per_s)
    video_clients = [0]
    cam = state.operator.camera

    def err(status: int, text: str) -> JSONResponse:
        return JSONResponse({"ok": False, "text": text}, status_code=status)

    def role_or_error(request: Request) -> str | Response:
        tok = _token(request)
        if not tok:
            return err(401, "token required")
        role = tokens.role(tok)
        return role if role else err(403, "wrong token")

    @app.get("/", response_model=None)
    async def index(request: Request) -> Response:
        tok = _token(request)
        if not tok:
            return HTMLResponse(NO_TOKEN_PAGE, status_code=401)
        if tokens.role(tok) is None:
            return HTMLResponse(NO_TOKEN_PAGE, status_code=403)
        return HTMLResponse((STATIC / "index.html").read_text(encoding="utf-8"))

    @app.get("/api/state", response_model=None)
    async def api_state(request: Request) -> Response:
        role = role_or_error(request)
        if isinstance(role, Response):
            return role
        return Response(state.snapshot_json(role), media_type="application/json")

    @app.get("/frame.jpg", response_model=None)
    async def frame(request: Request) -> Response:
        role = role_or_error(request)
        if isinstance(role, Response):
            return role
        j = state.jpeg()
        if j is None:
            return err(503, "no camera frame yet")
        return Response(j[1], media_type="image/jpeg", headers={"X-Frame-Seq": str(j[0])})

    @app.get("/video.mjpg", response_model=None)
    async def video(request: Request) -> Response:
        role = role_or_error(request)
        if isinstance(role, Response):
            return role
        if video_clients[0] >= MAX_VIDEO_CLIENTS:
            return err(503, f"at most {MAX_VIDEO_CLIENTS} video viewers")
        period = 1.0 / video_fps

        async def parts() -> Any:
            video_clients[0] += 1
            last = None
            try:
                while True:
                    j = state.jpeg()
                    if j is not None and j[0] != last:
                        last = j[0]
                        head = (
                            f"--frame\r\nContent-Type: image/jpeg\r\nContent-Length: "
                            f"{len(j[1])}\r\nX-Frame-Seq: {j[0]}\r\n\r\n"
                        ).encode()
                        yield head + j[1] + b"\r\n"
                    await asyncio.sleep(period)
            finally:
                video_clients[0] -= 1

        return StreamingResponse(parts(), media_type="multipart/x-mixed-replace; boundary=frame")

    async def run_command(name: str, args: dict[str, float]) -> tuple[int, dict[str, Any]]:
        if not cmd_bucket.take():
            return 429, {"ok": False, "text": "too many commands"}
        try:
            fut = commands.put(name, args)
        except Exception:  # noqa: BLE001 - queue.Full
            return 503, {"ok": False, "text": "the pipeline is busy"}
        try:
            res = await asyncio.wait_for(asyncio.wrap_future(fut), COMMAND_TIMEOUT_S)
        except TimeoutError:
            return 504, {"ok": False, "text": "the pipeline did not answer"}
        return (200 if res.get("ok") else 409), res

    @app.post("/api/command", response_model=None)
    async def command(request: Request) -> Response:
        role = role_or_error(request)
        if isinstance(role, Response):
            return role
        if role != "operator":
            return err(403, "read-only viewer: no commands")
        ctype = request.headers.get("content-type", "").split(";")[0].strip().lower()
        if ctype != "application/json":
            return err(415, "send application/json")
        length = request.headers.get("content-length")
        if length is not None and (not length.isdigit() or int(length) > MAX_BODY_BYTES):
            return err(413, f"at most {MAX_BODY_BYTES} bytes")
        body = b""
        async for chunk in request.stream():
            body += chunk
            if len(body) > MAX_BODY_BYTES:
                return err(413, f"at most {MAX_BODY_BYTES} bytes")
        try:
            name, args = parse(body, cam.width_px, cam.height_px)
        except CommandError as exc:
            return err(400, str(exc))
        status, res = await run_command(name, args)
        return JSONResponse(res, status_code=status)

    @app.websocket("/ws")
    async def ws(websocket: WebSocket) -> None:
        host = websocket.headers.get("host")
        role = tokens.role(_token(websocket))
        if (
            not policy.host_ok(host)
            or not policy.origin_ok(websocket.headers.get("origin"), host)
            or role is None
            or not flood.take()
        ):
            await websocket.close(code=1008)  # before accept: the handshake gets 403
            return
        await websocket.accept()
        errors = [0]

        async def sender() -> None:
            while True:
                await websocket.send_text(state.snapshot_json(role))
                await asyncio.sleep(TELEMETRY_PERIOD_S)

        async def reply(obj: dict[str, Any]) -> None:
            await websocket.send_text(json.dumps(obj))

        task = asyncio.create_task(sender())
        try:
            while True:
                msg = await websocket.receive()
                if msg["type"] == "websocket.disconnect":
                    break
                text = msg.get("text")
                if text is None:
                    await reply({"type": "error", "text": "text frames only"})
                    errors[0] += 1
                elif role != "operator":
                    await reply({"type": "error", "text": "read-only viewer: no commands"})
                    errors[0] += 1
                else:
                    try:
                        name, args = parse(text, cam.width_px, cam.height_px)
                    except CommandError as exc:
                        await reply({"type": "error", "text": str(exc)})
                        errors[0] += 1
                    else:
                        status, res = await run_command(name, args)
                        await reply({"type": "result", "cmd": name, "status": status, **res})
                if errors[0] >= WS_MAX_ERRORS:
                    await websocket.close(code=1008)
                    break
        except (WebSocketDisconnect, RuntimeError):
            pass
        finally:
            task.cancel()

    app.mount("/static", StaticFiles(directory=str(STATIC)), name="static")
    return Guard(app, policy, flood)


class WebServer:
    """The page on a background thread (uvicorn), bound to ``host:port``.

    Parameters
    ----------
    state : WebState
        What the page shows.
    commands : CommandQueue
        Where its commands go (drained by the pipeline thread).
    host, port : str, int
        Where to listen; 127.0.0.1 unless told otherwise (DESIGN §6); port 0: any free.
    allowed_hosts : iterable of str
        Host names (beyond the loopback names and the bound address) the page may be
        reached by, e.g. the companion's DNS name on the field network.
    video_fps : float
        The video's frame-rate cap (JPEG encoding happens on the server thread).
    """

    def __init__(
        self,
        state: WebState,
        commands: CommandQueue,
        host: str = "127.0.0.1",
        port: int = 8080,
        allowed_hosts: tuple[str, ...] = (),
        video_fps: float = 15.0,
        tokens: Tokens | None = None,
    ) -> None:
        self.tokens = tokens or Tokens()
        self.host = host
        self.policy = HostPolicy(host, frozenset(h.lower() for h in allowed_hosts))
        self.app = make_app(state, commands, self.tokens, self.policy, video_fps)
        fam = socket.AF_INET6 if ":" in host else socket.AF_INET
        self.sock = socket.socket(fam, socket.SOCK_STREAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        self.sock.bind((host, port))
        self.port = int(self.sock.getsockname()[1])
        config = uvicorn.Config(
            self.app,
            log_level="warning",
            access_log=False,
            lifespan="off",
            limit_concurrency=64,
            timeout_keep_alive=5,
            ws_max_size=4 * MAX_BODY_BYTES,
            h11_max_incomplete_event_size=16 * 1024,
            server_header=False,
            timeout_graceful_shutdown=1,
        )
        self.server = uvicorn.Server(config)
        self._thread = threading.Thread(
            target=self.server.run, kwargs={"sockets": [self.sock]}, name="web", daemon=True
        )

    def _base(self) -> str:
        h = "127.0.0.1" if self.host in ("0.0.0.0", "::") else self.host
        h = f"[{h}]" if ":" in h else h
        return f"http://{h}:{self.port}"

    @property
    def url(self) -> str:
        """The operator's URL, with the token."""
        return f"{self._base()}/?token={self.tokens.operator}"

    @property
    def viewer_url(self) -> str:
        """The read-only viewer's URL."""
        return f"{self._base()}/?token={self.tokens.viewer}"

    @property
    def stream_url(self) -> str:
        """The MJPEG stream for a ground station (viewer token)."""
        return f"{self._base()}/video.mjpg?token={self.tokens.viewer}"

    def start(self, timeout_s: float = 10.0) -> None:
        """Start serving; returns once the server listens."""
        self._thread.start()
        waited = 0.0
        while not self.server.started and waited < timeout_s and self._thread.is_alive():
            threading.Event().wait(0.02)
            waited += 0.02
        if not self.server.started:
            raise RuntimeError(f"web server did not start on {self.host}:{self.port}")

    def stop(self) -> None:
        """Stop serving (open streams are closed)."""
        self.server.should_exit = True
        self._thread.join(5.0)
        self.sock.close()
