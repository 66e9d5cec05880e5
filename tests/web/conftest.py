"""A live chase for the page's tests: the crowd scenario (a subject and red look-alikes)
flown closed-loop at real-time pace on its own thread, with the page served on a free
loopback port, and Debian's headless Chromium driven by Playwright.

The simulator runs here only because this is a test (the companion and the page never
import it); everything the page sees comes over the bus as it would in ``chasecam fly``.
"""

from __future__ import annotations

import shutil
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest

from chasecam.app.realtime import PacedSim
from chasecam.app.scenario import load_scenario
from chasecam.web import WebServer, serve

CHROMIUM = "/usr/bin/chromium"
CHROMIUM_ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]
WARMUP_S = 24.0  # take-off and acquisition, in lockstep (as fast as the machine allows)


@dataclass
class Live:
    """The running chase and its page."""

    sim: PacedSim
    server: WebServer
    thread: threading.Thread

    @property
    def base(self) -> str:
        return f"http://127.0.0.1:{self.server.port}"

    @property
    def token(self) -> str:
        return self.server.tokens.operator

    @property
    def viewer(self) -> str:
        return self.server.tokens.viewer

    def wait(self, what: Callable[[], Any], timeout_s: float = 20.0, every_s: float = 0.1) -> Any:
        """Poll ``what`` until it is truthy (a live system runs on the wall clock)."""
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            v = what()
            if v:
                return v
            time.sleep(every_s)
        return what()

    def vehicle_mode(self) -> int:
        """The simulated vehicle's own mode number (its truth, not the link's view)."""
        return int(self.sim.loop.sim.vehicle.mode)


@pytest.fixture(scope="session")
def live() -> Iterator[Live]:
    sim = PacedSim(load_scenario("crowd"), 1, mode_changes=True)
    sim.operator.attach_camera("")
    sim.fast_forward(WARMUP_S)
    server = serve(sim.operator, sim.commands, "127.0.0.1:0")
    thread = threading.Thread(target=sim.run, args=(1e9, 1.0), name="pipeline", daemon=True)
    thread.start()
    yield Live(sim, server, thread)
    sim.stop()
    thread.join(5.0)
    server.stop()


def chromium_missing() -> str:
    """Why the browser tests cannot run here ('' if they can)."""
    if not Path(CHROMIUM).exists() and not shutil.which("chromium"):
        return f"Chromium not installed ({CHROMIUM}); .ci/run installs it: apt-get install chromium"
    try:
        import playwright.sync_api  # noqa: F401
    except ImportError:
        return "playwright not installed (pip install -e '.[test]')"
    return ""


@pytest.fixture(scope="session")
def browser_context(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Any]:
    why = chromium_missing()
    if why:
        pytest.skip(why)
    from playwright.sync_api import sync_playwright

    pw = sync_playwright().start()
    ctx = pw.chromium.launch_persistent_context(
        str(tmp_path_factory.mktemp("chromium-profile")),
        executable_path=CHROMIUM,
        headless=True,
        args=CHROMIUM_ARGS,
        viewport={"width": 1280, "height": 860},
    )
    yield ctx
    ctx.close()
    pw.stop()


@pytest.fixture
def page(browser_context: Any) -> Iterator[Any]:
    p = browser_context.new_page()
    yield p
    p.close()
