"""The operator's commands reach `chasecam fly`'s single-threaded loop only through its
queue, drained once a pass by LiveRunner.step()."""

from __future__ import annotations

import socket
import threading

from chasecam.companion.config import CameraSetup, ConnectionConfig, DeploymentConfig
from chasecam.companion.live import LiveRunner


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def test_a_command_queued_from_another_thread_is_run_by_step_on_the_loops_thread() -> None:
    cfg = DeploymentConfig(
        connection=ConnectionConfig(url=f"udpin:127.0.0.1:{free_port()}"),
        camera=CameraSetup(uri="sim:"),
    )
    runner = LiveRunner(cfg)
    ran_on: list[str] = []
    run = runner.operator.run

    def spy(name, args):  # type: ignore[no-untyped-def]
        ran_on.append(threading.current_thread().name)
        return run(name, args)

    runner.operator.run = spy  # type: ignore[method-assign]
    futures = []
    t = threading.Thread(target=lambda: futures.append(runner.commands.put("rtl", {})), name="web")
    t.start()
    t.join()
    assert not futures[0].done()  # nothing happens until the loop runs
    runner.step(wait_s=0.0)
    res = futures[0].result(timeout=1)
    assert ran_on == [threading.current_thread().name]
    assert res == {"ok": False, "text": "RTL is not allowed: consent.mode_changes is off"}
    assert runner.companion.link.camera is not None  # answers ground stations as a camera
    runner.transport.close()
