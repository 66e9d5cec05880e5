"""Who may see and who may fly: tokens, Host and Origin checks, rate limits (DESIGN §6).

- Two tokens are generated at start (``secrets.token_urlsafe``), as Jupyter does: the
  operator's (controls) and the viewer's (read-only: the page, the video and the
  telemetry, no commands). They travel in the URL's ``token`` query parameter or an
  ``Authorization: Bearer`` header and are compared in constant time. None: 401; a wrong
  one: 403.
- Host: only the names the server is reached by (loopback names, the bound address, any
  IP literal when bound to every interface, and names given with ``allowed_hosts``); any
  other ``Host`` is refused (400), which defeats DNS rebinding.
- Origin: a request that carries one (browsers do for every WebSocket and POST) must come
  from the page's own origin (403).
- Rate limits: token buckets, one for all requests (a flood is refused with 429 before
  any work) and one for commands.
"""

from __future__ import annotations

import hmac
import ipaddress
import secrets
import threading
import time
from dataclasses import dataclass, field

LOOPBACK_NAMES = frozenset({"127.0.0.1", "localhost", "::1", "[::1]"})


@dataclass
class Tokens:
    """The operator's and the viewer's tokens."""

    operator: str = field(default_factory=lambda: secrets.token_urlsafe(24))
    viewer: str = field(default_factory=lambda: secrets.token_urlsafe(24))

    def role(self, token: str | None) -> str | None:
        """ "operator", "viewer", or None for a wrong token (constant-time compares)."""
        if not token:
            return None
        t = token.encode("utf-8", errors="replace")
        op = hmac.compare_digest(t, self.operator.encode())
        view = hmac.compare_digest(t, self.viewer.encode())
        return "operator" if op else "viewer" if view else None


def split_host(host_header: str) -> str:
    """The host part of a Host header (without the port; IPv6 in brackets kept bare)."""
    h = host_header.strip().lower()
    if h.startswith("["):
        return h[1 : h.find("]")] if "]" in h else h
    return h.rsplit(":", 1)[0] if h.count(":") == 1 else h


def _is_ip(name: str) -> bool:
    try:
        ipaddress.ip_address(name)
    except ValueError:
        return False
    return True


@dataclass(frozen=True)
class HostPolicy:
    """Which Host headers and Origins are the page's own."""

    bind_host: str
    allowed_hosts: frozenset[str] = frozenset()

    def host_ok(self, host_header: str | None) -> bool:
        """Whether a request's Host header names this server."""
        if not host_header:
            return False
        name = split_host(host_header)
        if name in LOOPBACK_NAMES or name in self.allowed_hosts or name == self.bind_host:
            return True
        return self.bind_host in ("0.0.0.0", "::") and _is_ip(name)

    def origin_ok(self, origin: str | None, host_header: str | None) -> bool:
        """No Origin (not a browser), or exactly the page's own origin."""
        if origin is None:
            return True
        if not host_header:
            return False
        return origin.lower() in (f"http://{host_header}".lower(), f"https://{host_header}".lower())


class TokenBucket:
    """``rate_per_s`` sustained, ``burst`` at once; thread-safe; monotonic wall time."""

    def __init__(self, rate_per_s: float, burst: float) -> None:
        self.rate = rate_per_s
        self.burst = burst
        self._tokens = burst
        self._t = time.monotonic()
        self._lock = threading.Lock()
        self.refused = 0

    def take(self) -> bool:
        """One request: True if allowed."""
        with self._lock:
            now = time.monotonic()
            self._tokens = min(self.burst, self._tokens + (now - self._t) * self.rate)
            self._t = now
            if self._tokens >= 1.0:
                self._tokens -= 1.0
                return True
            self.refused += 1
            return False
