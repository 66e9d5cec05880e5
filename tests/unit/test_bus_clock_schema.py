"""Bus, clock, scheduler and the strict config loader."""

from dataclasses import dataclass

import pytest

from chasecam.bus import Bus, Scheduler, Topic
from chasecam.clock import SimClock
from chasecam.schema import ConfigError, load, param


@dataclass(frozen=True)
class _Inner:
    speed_m_s: float = param(1.0, unit="m/s", lo=0.0, hi=10.0)


@dataclass(frozen=True)
class _Outer:
    name: str = param("x", choices=("x", "y"))
    inner: _Inner = param(default_factory=_Inner)
    items: list[_Inner] = param(default_factory=list)
    count: int = param(1, lo=0, hi=5)


def test_publish_delivers_to_subscribers_in_order():
    bus, got = Bus(), []
    topic = Topic("a", int)
    bus.subscribe(topic, lambda m: got.append(("first", m)))
    bus.subscribe(topic, lambda m: got.append(("second", m)))
    bus.publish(topic, 7)
    assert got == [("first", 7), ("second", 7)]


def test_publishing_the_wrong_type_is_refused():
    bus = Bus()
    with pytest.raises(TypeError, match="carries int"):
        bus.publish(Topic("a", int), "seven")


def test_one_topic_name_cannot_carry_two_types():
    bus = Bus()
    bus.subscribe(Topic("a", int), lambda m: None)
    with pytest.raises(TypeError):
        bus.subscribe(Topic("a", str), lambda m: None)


def test_a_failing_subscriber_does_not_stop_delivery_to_the_others():
    bus, got = Bus(), []
    topic = Topic("a", int)
    bus.subscribe(topic, lambda m: 1 / 0)
    bus.subscribe(topic, got.append)
    bus.publish(topic, 3)
    assert got == [3]
    with pytest.raises(RuntimeError, match="ZeroDivisionError"):
        bus.raise_errors()


def test_sim_clock_moves_only_forward():
    c = SimClock()
    c.advance(0.5)
    assert c.now_s() == 0.5
    with pytest.raises(ValueError):
        c.set(0.1)
    with pytest.raises(ValueError):
        c.advance(float("nan"))


def test_scheduler_runs_each_task_at_its_period():
    s, ran = Scheduler(), []
    s.every(0.1, lambda t: ran.append(round(t, 3)))
    t = 0.0
    for _ in range(31):
        s.run_due(t)
        t += 0.01
    assert ran == [0.0, 0.1, 0.2, 0.3]


def test_loader_builds_nested_configs():
    cfg = load(_Outer, {"name": "y", "inner": {"speed_m_s": 2}, "items": [{"speed_m_s": 3.5}]})
    assert cfg.inner.speed_m_s == 2.0 and cfg.items[0].speed_m_s == 3.5 and cfg.name == "y"


@pytest.mark.parametrize(
    ("data", "message"),
    [
        ({"nmae": "x"}, "nmae: unknown key"),
        ({"inner": {"speed_m_s": "fast"}}, "inner.speed_m_s: expected a number"),
        ({"inner": {"speed_m_s": 11}}, "inner.speed_m_s: 11.0 \\(m/s\\) is out of range"),
        ({"items": [{}, {"speed": 1}]}, "items\\[1\\].speed: unknown key"),
        ({"name": "z"}, "name: 'z' is not one of x, y"),
        ({"count": 1.5}, "count: expected a whole number"),
        ({"count": True}, "count: expected a number"),
        ({"inner": {"speed_m_s": float("nan")}}, "inner.speed_m_s: must be finite"),
        ([1, 2], "expected a mapping"),
    ],
)
def test_loader_rejects_bad_values_naming_the_key(data, message):
    with pytest.raises(ConfigError, match=message):
        load(_Outer, data)
