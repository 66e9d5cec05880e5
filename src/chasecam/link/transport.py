"""Byte pipes to the flight controller, named by connection strings as users write them.

==================================  ===================================================
connection string                   what it does
==================================  ===================================================
``/dev/ttyAMA0,921600``             serial port at that baud (default 57600); a port
                                    that is missing or unplugged is reopened every second
``serial:/dev/ttyACM0:115200``      the same, pymavlink's older spelling
``udpin:0.0.0.0:14550``             listen for UDP; reply to whoever last sent to us
                                    (MAVProxy ``--out``, mavlink-router, ArduPilot SITL)
``udpout:127.0.0.1:14550``          send UDP to that address and read its replies
``udp:…``                           pymavlink's legacy alias of ``udpin:``
``tcp:127.0.0.1:5760``              TCP client; reconnects after the link drops
``tcpin:0.0.0.0:5760``              TCP server; takes the newest client
==================================  ===================================================

A transport moves whole MAVLink packets: :meth:`Transport.write` sends one UDP datagram
per packet (as ArduPilot does) and :meth:`Transport.read` returns whatever bytes arrived.
Neither ever raises for a link that went away: the transport says so once on ``log``,
drops what it cannot send, and reconnects by itself. :func:`parse_connection` turns a
bad string into a :class:`ConnectionStringError` that says what is allowed.

Signing keys (:func:`load_signing_key`): a file holding the 32-byte key as 64 hex
digits, 32 raw bytes, or a passphrase whose SHA-256 is the key (MAVProxy's
``signing setup PASSPHRASE``).
"""

from __future__ import annotations

import errno
import hashlib
import os
import socket
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

RECONNECT_S = 1.0
MAX_READ = 65536


class ConnectionStringError(ValueError):
    """A connection string that cannot be understood; the message lists the forms."""


FORMS = (
    "/dev/ttyAMA0,921600 (serial), udpin:0.0.0.0:14550, udpout:HOST:PORT, "
    "tcp:HOST:PORT, tcpin:0.0.0.0:PORT"
)


@dataclass(frozen=True)
class Endpoint:
    """A parsed connection string."""

    kind: str  # serial, udpin, udpout, tcp, tcpin
    host: str = ""
    port: int = 0
    device: str = ""
    baud: int = 57600

    def __str__(self) -> str:
        if self.kind == "serial":
            return f"{self.device},{self.baud}"
        return f"{self.kind}:{self.host}:{self.port}"


def _host_port(rest: str, text: str) -> tuple[str, int]:
    host, sep, port = rest.rpartition(":")
    if not sep or not port.isdigit() or not 0 < int(port) < 65536:
        raise ConnectionStringError(f"connection {text!r}: expected HOST:PORT; use {FORMS}")
    return host or "0.0.0.0", int(port)


def parse_connection(text: str, baud: int = 57600) -> Endpoint:
    """``text`` → :class:`Endpoint`; ConnectionStringError naming the forms allowed."""
    t = text.strip()
    if not t:
        raise ConnectionStringError(f"empty connection string; use {FORMS}")
    for kind in ("udpin", "udpout", "tcpin", "tcp", "udp"):
        if t.startswith(kind + ":"):
            host, port = _host_port(t[len(kind) + 1 :], text)
            return Endpoint("udpin" if kind == "udp" else kind, host, port)
    if t.startswith("serial:"):
        dev, _, b = t[7:].rpartition(":")
        if not dev:
            dev, b = t[7:], ""
        t = f"{dev},{b}" if b else dev
    if t.startswith(("/", "COM")) or t.startswith("."):
        dev, _, b = t.partition(",")
        if b:
            if not b.isdigit() or int(b) <= 0:
                raise ConnectionStringError(f"connection {text!r}: baud {b!r} is not a number")
            baud = int(b)
        return Endpoint("serial", device=dev, baud=baud)
    raise ConnectionStringError(f"connection {text!r} not understood; use {FORMS}")


def load_signing_key(path: str | Path) -> bytes:
    """The 32-byte MAVLink2 signing key in ``path`` (hex, raw, or a passphrase)."""
    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"signing key file {p} does not exist")
    data = p.read_bytes()
    text = data.strip()
    if len(text) == 64:
        try:
            return bytes.fromhex(text.decode("ascii"))
        except (UnicodeDecodeError, ValueError):
            pass
    if len(data) == 32:
        return data
    if not text:
        raise ValueError(f"signing key file {p} is empty")
    return hashlib.sha256(text).digest()


class Transport:
    """One link to the flight controller (see the module docstring).

    Parameters
    ----------
    endpoint : Endpoint or str
        Where to connect.
    log : callable, optional
        Receives one line per change of the link's state (connected, lost, reopened).
    """

    def __init__(self, endpoint: Endpoint | str, log: Callable[[str], None] | None = None) -> None:
        self.endpoint = parse_connection(endpoint) if isinstance(endpoint, str) else endpoint
        self.log = log or (lambda _line: None)
        self.connected = False
        self.rx_bytes = 0
        self.tx_packets = 0
        self.tx_dropped = 0
        self.reconnects = 0
        self._sock: socket.socket | None = None
        self._listen: socket.socket | None = None
        self._serial: object | None = None
        self._peer: tuple[str, int] | None = None
        self._retry_at = 0.0
        self._said = ""
        self._open()

    # ----------------------------------------------------------- state
    def _say(self, text: str) -> None:
        if text != self._said:
            self._said = text
            self.log(f"link {self.endpoint}: {text}")

    def _down(self, why: str) -> None:
        if self.connected:
            self.reconnects += 1
        self.connected = False
        self._close_conn()
        self._retry_at = time.monotonic() + RECONNECT_S
        self._say(f"{why}; retrying every {RECONNECT_S:.0f} s")

    def _close_conn(self) -> None:
        ep = self.endpoint
        if ep.kind in ("tcp", "tcpin") and self._sock is not None:
            try:
                self._sock.close()
            except OSError:
                pass
            self._sock = None
        if ep.kind == "serial" and self._serial is not None:
            try:
                self._serial.close()  # type: ignore[attr-defined]
            except Exception:  # noqa: BLE001 - an unplugged adapter may fail to close
                pass
            self._serial = None

    def _open(self) -> None:
        ep = self.endpoint
        try:
            if ep.kind == "udpin":
                if self._sock is None:
                    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
                    s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
                    s.bind((ep.host, ep.port))
                    s.setblocking(False)
                    self._sock = s
                self.connected = True
                self._say("listening")
            elif ep.kind == "udpout":
                if self._sock is None:
                    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
                    s.setblocking(False)
                    self._sock = s
                self._peer = (ep.host, ep.port)
                self.connected = True
                self._say("sending")
            elif ep.kind == "tcp":
                s = socket.create_connection((ep.host, ep.port), timeout=0.5)
                s.setblocking(False)
                s.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
                self._sock = s
                self.connected = True
                self._say("connected")
            elif ep.kind == "tcpin":
                if self._listen is None:
                    s = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
                    s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
                    s.bind((ep.host, ep.port))
                    s.listen(1)
                    s.setblocking(False)
                    self._listen = s
                self._say("waiting for a TCP client")
            else:
                import serial  # pyserial, as pymavlink uses it

                if not os.path.exists(ep.device):
                    raise OSError(errno.ENOENT, f"{ep.device} does not exist (unplugged?)")
                self._serial = serial.Serial(ep.device, ep.baud, timeout=0, write_timeout=0.1)
                self.connected = True
                self._say(f"serial port open at {ep.baud} baud")
        except OSError as exc:
            self._down(f"cannot open: {exc.strerror or exc}")
        except Exception as exc:  # noqa: BLE001 - pyserial's SerialException and the like
            self._down(f"cannot open: {exc}")

    def _maintain(self) -> None:
        ep = self.endpoint
        if ep.kind == "tcpin" and self._listen is not None:
            try:
                conn, addr = self._listen.accept()
            except (BlockingIOError, InterruptedError):
                return
            except OSError:
                return
            conn.setblocking(False)
            conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            self._close_conn()
            self._sock = conn
            self.connected = True
            self._say(f"TCP client {addr[0]}:{addr[1]} connected")
            return
        if not self.connected and time.monotonic() >= self._retry_at:
            self._open()

    # ----------------------------------------------------------- bytes
    def fileno(self) -> int | None:
        """A descriptor to wait on (socket links), or None."""
        s = self._sock if self._sock is not None else self._listen
        return s.fileno() if s is not None else None

    def read(self) -> bytes:
        """Whatever bytes have arrived (b'' if none); never blocks, never raises."""
        self._maintain()
        if not self.connected:
            return b""
        ep = self.endpoint
        chunks: list[bytes] = []
        try:
            if ep.kind in ("udpin", "udpout"):
                assert self._sock is not None
                for _ in range(500):
                    try:
                        data, addr = self._sock.recvfrom(MAX_READ)
                    except (BlockingIOError, InterruptedError):
                        break
                    except ConnectionRefusedError:
                        break  # udpout before the other end listens
                    if ep.kind == "udpin":
                        self._peer = addr
                    chunks.append(data)
            elif ep.kind in ("tcp", "tcpin"):
                assert self._sock is not None
                while True:
                    try:
                        data = self._sock.recv(MAX_READ)
                    except (BlockingIOError, InterruptedError):
                        break
                    if not data:
                        self._down("connection closed by the other end")
                        break
                    chunks.append(data)
            else:
                n = self._serial.in_waiting  # type: ignore[attr-defined]
                if n:
                    chunks.append(self._serial.read(n))  # type: ignore[attr-defined]
        except OSError as exc:
            self._down(f"connection lost: {exc.strerror or exc}")
        except Exception as exc:  # noqa: BLE001 - pyserial raises SerialException on unplug
            self._down(f"connection lost: {exc}")
        out = b"".join(chunks)
        self.rx_bytes += len(out)
        return out

    def write(self, packets: list[bytes]) -> None:
        """Send ``packets`` (one datagram each over UDP); dropped while the link is down."""
        if not packets:
            return
        ep = self.endpoint
        if not self.connected or (ep.kind == "udpin" and self._peer is None):
            self.tx_dropped += len(packets)
            return
        try:
            if ep.kind in ("udpin", "udpout"):
                assert self._sock is not None and self._peer is not None
                for p in packets:
                    try:
                        self._sock.sendto(p, self._peer)
                    except (BlockingIOError, ConnectionRefusedError):
                        self.tx_dropped += 1
                        continue
                    self.tx_packets += 1
            elif ep.kind in ("tcp", "tcpin"):
                assert self._sock is not None
                self._sock.sendall(b"".join(packets))
                self.tx_packets += len(packets)
            else:
                self._serial.write(b"".join(packets))  # type: ignore[attr-defined]
                self.tx_packets += len(packets)
        except OSError as exc:
            self.tx_dropped += len(packets)
            self._down(f"connection lost: {exc.strerror or exc}")
        except Exception as exc:  # noqa: BLE001 - pyserial's SerialTimeoutException
            self.tx_dropped += len(packets)
            self._down(f"connection lost: {exc}")

    def close(self) -> None:
        """Close everything (idempotent)."""
        self._close_conn()
        for s in (self._sock, self._listen):
            if s is not None:
                try:
                    s.close()
                except OSError:
                    pass
        self._sock = self._listen = None
        self.connected = False
