"""MAVSDK-Python (gRPC, ``mavsdk<4``, its bundled mavsdk_server) flies ``chasecam sitl``.

It must connect (heartbeats from compid 1, autopilot 3; AUTOPILOT_VERSION and
HOME_POSITION by REQUEST_MESSAGE), report health (SYS_STATUS sensor bits, GPS fix, home),
arm, take off (GUIDED + NAV_TAKEOFF), fly an offboard velocity (velocity targets at
20 Hz), and land and disarm. Like a user of ArduPilot without a ground station, the
vehicle's SR0_* stream rates are set in a .parm file, since Copter's default is 0.
"""

from __future__ import annotations

import asyncio
import subprocess
import warnings

import pytest
from sitl_harness import CHASECAM, ROOT, free_tcp_port, free_udp_port

with warnings.catch_warnings():
    warnings.simplefilter("ignore", FutureWarning)  # "renamed to mavsdk-grpc" notice
    mavsdk = pytest.importorskip("mavsdk")
from mavsdk.offboard import VelocityNedYaw  # noqa: E402

SR_PARM = "SR0_EXT_STAT 2\nSR0_POSITION 5\nSR0_EXTRA1 10\nSR0_EXTRA2 4\nSR0_EXTRA3 2\n"


async def _first(stream, cond, timeout: float):
    async def run():
        async for item in stream:
            if cond(item):
                return item

    return await asyncio.wait_for(run(), timeout)


async def _fly(port: int) -> dict[str, object]:
    drone = mavsdk.System(port=free_tcp_port())
    await asyncio.wait_for(drone.connect(system_address=f"udpin://0.0.0.0:{port}"), 30)
    await _first(drone.core.connection_state(), lambda s: s.is_connected, 30)
    health = await _first(
        drone.telemetry.health(),
        lambda h: h.is_global_position_ok and h.is_home_position_ok and h.is_armable,
        40,
    )
    await drone.action.set_takeoff_altitude(8.0)
    await drone.action.arm()
    await drone.action.takeoff()
    climbed = await _first(drone.telemetry.position(), lambda p: p.relative_altitude_m > 7.0, 60)
    await drone.offboard.set_velocity_ned(VelocityNedYaw(0.0, 0.0, 0.0, 0.0))
    await drone.offboard.start()
    await drone.offboard.set_velocity_ned(VelocityNedYaw(3.0, 0.0, 0.0, 0.0))
    moving = await _first(drone.telemetry.velocity_ned(), lambda v: v.north_m_s > 2.5, 40)
    await drone.offboard.stop()
    await drone.action.land()
    await _first(drone.telemetry.armed(), lambda a: not a, 90)
    landed = await _first(drone.telemetry.position(), lambda p: True, 10)
    return {"health": health, "climbed": climbed, "moving": moving, "landed": landed}


def test_mavsdk_connects_reports_health_arms_takes_off_flies_offboard_and_lands(tmp_path):
    parm = tmp_path / "streams.parm"
    parm.write_text(SR_PARM)
    port = free_udp_port()
    sitl = subprocess.Popen(
        [
            *CHASECAM,
            "sitl",
            "--quiet",
            "--speedup",
            "2",
            "--params",
            str(parm),
            "--out",
            f"udpout:127.0.0.1:{port}",
        ],
        cwd=ROOT,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", FutureWarning)
            r = asyncio.run(asyncio.wait_for(_fly(port), 200))
    finally:
        sitl.kill()
        sitl.wait(timeout=10)
    h = r["health"]
    assert h.is_gyrometer_calibration_ok and h.is_accelerometer_calibration_ok
    assert h.is_local_position_ok and h.is_global_position_ok and h.is_home_position_ok
    assert r["climbed"].relative_altitude_m > 7.0
    assert r["moving"].north_m_s > 2.5
    # on the ground the published altitude follows the GPS (vertical sigma 0.45 m, no baro)
    assert abs(r["landed"].relative_altitude_m) < 1.5
