"""The operator's page in a real headless Chromium against a live simulated chase."""

from __future__ import annotations

import math
import time
from pathlib import Path
from typing import Any

import pytest

pytestmark = pytest.mark.browser

GALLERY = Path(__file__).resolve().parents[2] / "docs" / "gallery" / "web.png"
BRAKE, RTL, GUIDED = 17, 6, 4


def open_page(page: Any, live: Any, token: str | None = None) -> Any:
    resp = page.goto(f"{live.base}/?token={token or live.token}")
    assert resp.status == 200
    until(page, "window.chasecam && window.chasecam.frames > 2", 20)
    return resp


def until(page: Any, js: str, timeout_s: float = 20.0) -> None:
    """Poll a JS expression in the page until it is true (the page's CSP forbids the
    eval that Playwright's wait_for_function uses; evaluate goes through DevTools)."""
    end = time.monotonic() + timeout_s
    while not page.evaluate(js):
        assert time.monotonic() < end, f"timed out waiting for {js}"
        time.sleep(0.1)


def telemetry(page: Any) -> dict:
    return page.evaluate("window.chasecam.last()")


def to_page(page: Any, u: float, v: float) -> tuple[float, float]:
    """Image pixel → page coordinates of the overlay canvas."""
    b = page.locator("#overlay").bounding_box()
    im = telemetry(page)["image"]
    return b["x"] + u / im["w"] * b["width"], b["y"] + v / im["h"] * b["height"]


def tracks_in_view(page: Any) -> list[dict]:
    im = telemetry(page)["image"]
    return [
        t
        for t in im["tracks"]
        if t["status"] == "confirmed" and 20 < t["u"] < im["w"] - 20 and 30 < t["v"] < im["h"] - 30
    ]


def slide(page: Any, name: str) -> None:
    """Drag a slide-to-confirm thumb all the way right, as a finger would."""
    track = page.locator(f"#slide-{name}")
    thumb = track.locator(".thumb")
    until(page, f"!document.querySelector('#slide-{name}').classList.contains('disabled')", 15)
    tb, bb = thumb.bounding_box(), track.bounding_box()
    y = tb["y"] + tb["height"] / 2
    page.mouse.move(tb["x"] + tb["width"] / 2, y)
    page.mouse.down()
    page.mouse.move(bb["x"] + bb["width"] - 4, y, steps=8)
    page.mouse.up()


def test_the_page_is_refused_without_its_token_and_loads_with_it(page, live) -> None:
    assert page.goto(f"{live.base}/").status == 401
    assert page.goto(f"{live.base}/?token=not-the-token").status == 403
    open_page(page, live)
    assert page.locator("#hud-role").inner_text() == "operator"
    assert page.locator("#slide-stop").is_visible()


def test_video_frames_arrive_and_change(page, live) -> None:
    open_page(page, live)
    until(page, "document.getElementById('video').naturalWidth === 640")
    img = page.locator("#video")
    first = img.screenshot()
    seq0 = telemetry(page)["image"]["seq"]
    live.wait(lambda: telemetry(page)["image"]["seq"] > seq0 + 10, 10)
    second = img.screenshot()
    assert first != second
    assert telemetry(page)["image"]["seq"] > seq0 + 10


def test_the_hud_shows_the_simulated_vehicles_mode_and_altitude(page, live) -> None:
    open_page(page, live)
    until(page, "document.getElementById('hud-mode').textContent === 'GUIDED'")
    assert live.vehicle_mode() == GUIDED
    shown = float(page.locator("#hud-alt").inner_text())
    true_alt = -float(live.sim.loop.sim.vehicle.body.state.pos_ned_m[2])
    assert abs(shown - true_alt) < 1.5, (shown, true_alt)
    assert page.locator("#hud-armed").inner_text() == "ARMED"
    assert "3D" in page.locator("#hud-gps").inner_text()


def test_touching_a_track_on_the_video_selects_it_and_a_box_round_a_look_alike_switches(
    page, live
) -> None:
    open_page(page, live)

    def apart() -> list[dict] | None:
        """People in view, with a look-alike at least 80 px from everyone else."""
        ts = tracks_in_view(page)
        ok = [
            t
            for t in ts
            if not t["subject"]
            and all(math.hypot(t["u"] - o["u"], t["v"] - o["v"]) > 80 for o in ts if o is not t)
        ]
        return ts if ok and len(ts) >= 2 else None

    two = live.wait(apart, 60)
    assert two, "two people in view, apart"
    subject = next((t for t in two if t["subject"]), None)
    other = min(
        (
            t
            for t in two
            if not t["subject"]
            and all(math.hypot(t["u"] - o["u"], t["v"] - o["v"]) > 80 for o in two if o is not t)
        ),
        key=lambda t: abs(t["u"] - 320) + abs(t["v"] - 240),
    )
    # touch the look-alike: the tracker takes that track, the chase follows it (a person
    # who missed, on a loaded machine, taps again where it is now)
    for _ in range(3):
        now = next((t for t in tracks_in_view(page) if t["id"] == other["id"]), None)
        if now is None:
            break
        page.mouse.click(*to_page(page, now["u"], now["v"]))
        if live.wait(lambda: telemetry(page)["chasecam"]["subject_id"] == other["id"], 4):
            break
    chosen = telemetry(page)["chasecam"]["subject_id"]
    assert chosen == other["id"], page.locator("#result").inner_text()
    assert live.sim.companion.supervisor.subject.track_id == other["id"]

    # drag a box round the first one once the camera has turned to the new subject
    def framed() -> bool:
        s = next((t for t in telemetry(page)["image"]["tracks"] if t["subject"]), None)
        return s is not None and abs(s["u"] - 320) < 60 and abs(s["v"] - 240) < 60

    assert live.wait(framed, 20), "the camera turned to the new subject"
    back_id = subject["id"] if subject else None

    def find_back() -> dict | None:
        """Someone other than the new subject in view — the first one if it is there —
        and still in the image (the camera not slewing)."""

        def pick() -> dict | None:
            cands = [t for t in tracks_in_view(page) if t["id"] != other["id"]]
            first = next((t for t in cands if t["id"] == back_id), None)
            return first or (cands[0] if cands else None)

        a = pick()
        time.sleep(0.3)
        b = pick()
        if a is None or b is None or a["id"] != b["id"]:
            return None
        return b if math.hypot(a["u"] - b["u"], a["v"] - b["v"]) < 12 else None

    now = live.wait(find_back, 30)
    assert now, "another person in view"
    back = now
    x0, y0 = to_page(page, now["u"] - 30, now["v"] - 45)
    x1, y1 = to_page(page, now["u"] + 30, now["v"] + 45)
    page.mouse.move(x0, y0)
    page.mouse.down()
    page.mouse.move(x1, y1, steps=6)
    page.mouse.up()
    ok = live.wait(lambda: telemetry(page)["chasecam"]["subject_id"] == back["id"], 5)
    assert ok, (page.locator("#result").inner_text(), now)
    assert live.wait(
        lambda: live.sim.companion.supervisor.reason == f"following track {back['id']}", 10
    ), live.sim.companion.supervisor.reason
    page.wait_for_timeout(600)  # let the overlay catch up before the picture
    GALLERY.parent.mkdir(parents=True, exist_ok=True)
    page.screenshot(path=str(GALLERY))
    assert GALLERY.stat().st_size > 20_000


def test_a_tap_on_empty_ground_changes_nothing_and_says_why(page, live) -> None:
    open_page(page, live)
    before = live.sim.companion.supervisor.subject.track_id
    tracks = telemetry(page)["image"]["tracks"]
    corners = [(20.0, 460.0), (620.0, 460.0), (20.0, 20.0), (620.0, 20.0)]
    u, v = max(
        corners,
        key=lambda c: min([999] + [math.hypot(c[0] - t["u"], c[1] - t["v"]) for t in tracks]),
    )
    page.mouse.click(*to_page(page, u, v))
    live.wait(lambda: "no track" in page.locator("#result").inner_text(), 20)
    assert "no track" in page.locator("#result").inner_text(), page.locator("#result").inner_text()
    assert live.sim.companion.supervisor.subject.track_id == before


def test_the_viewer_link_shows_everything_but_the_controls(page, live) -> None:
    open_page(page, live, live.viewer)
    assert page.locator("#hud-role").inner_text() == "viewer (read-only)"
    assert not page.locator("#controls").is_visible()
    status = page.evaluate(
        """async (tok) => (await fetch('/api/command', {method: 'POST',
            headers: {'Content-Type': 'application/json', Authorization: 'Bearer ' + tok},
            body: JSON.stringify({cmd: 'rtl'})})).status""",
        live.viewer,
    )
    assert status == 403


def test_the_page_is_usable_at_phone_width(browser_context, live) -> None:
    p = browser_context.new_page()
    p.set_viewport_size({"width": 390, "height": 844})
    try:
        open_page(p, live)
        assert p.evaluate("document.documentElement.scrollWidth") <= 390
        vb = p.locator("#video-box").bounding_box()
        assert 360 <= vb["width"] <= 390
        assert p.locator("#slide-stop").bounding_box()["width"] <= 390
    finally:
        p.close()


def test_hold_engage_and_rtl_change_the_simulated_vehicles_mode(page, live) -> None:
    open_page(page, live)
    assert live.vehicle_mode() == GUIDED
    slide(page, "hold")
    assert live.wait(lambda: live.vehicle_mode() == BRAKE, 10)
    assert live.wait(lambda: live.sim.companion.supervisor.state == "YIELD", 5)
    until(page, "document.getElementById('hud-mode').textContent === 'BRAKE'")
    slide(page, "engage")
    assert live.wait(lambda: live.vehicle_mode() == GUIDED, 10)
    assert live.wait(
        lambda: live.sim.companion.supervisor.state in ("ACQUIRE", "FOLLOW", "LOST"), 5
    )
    slide(page, "rtl")
    assert live.wait(lambda: live.vehicle_mode() == RTL, 10)
    until(page, "document.getElementById('hud-mode').textContent === 'RTL'")
    # leave the chase running for whoever comes next
    slide(page, "engage")
    assert live.wait(lambda: live.vehicle_mode() == GUIDED, 10)
