"""In-process typed publish/subscribe."""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Generic, TypeVar

T = TypeVar("T")


@dataclass(frozen=True, slots=True)
class Topic(Generic[T]):
    """A named channel carrying messages of one type.

    Parameters
    ----------
    name : str
        Slash-separated name, e.g. ``"vehicle/state"``; ``truth/...`` is reserved for the
        simulator's ground truth.
    msg_type : type
        The only type that may be published on it.
    """

    name: str
    msg_type: type[T]


class Bus:
    """Synchronous in-process bus.

    Subscribers are called in the order they subscribed, inside ``publish``. A subscriber
    that raises does not stop delivery to the others: the exception is recorded in
    ``errors`` (and re-raised by ``raise_errors``), so one broken stage cannot silence the
    supervisor.
    """

    def __init__(self) -> None:
        self._subs: dict[str, list[Callable[[Any], None]]] = defaultdict(list)
        self._types: dict[str, type] = {}
        self.counts: dict[str, int] = defaultdict(int)
        self.errors: list[tuple[str, BaseException]] = []

    def _register(self, topic: Topic[Any]) -> None:
        known = self._types.setdefault(topic.name, topic.msg_type)
        if known is not topic.msg_type:
            raise TypeError(
                f"topic {topic.name!r} carries {known.__name__}, not {topic.msg_type.__name__}"
            )

    def subscribe(self, topic: Topic[T], callback: Callable[[T], None]) -> None:
        """Call ``callback(msg)`` for every message published on ``topic``."""
        self._register(topic)
        self._subs[topic.name].append(callback)

    def publish(self, topic: Topic[T], msg: T) -> None:
        """Deliver ``msg`` to every subscriber of ``topic``."""
        self._register(topic)
        if not isinstance(msg, topic.msg_type):
            raise TypeError(
                f"topic {topic.name!r} carries {topic.msg_type.__name__}, got {type(msg).__name__}"
            )
        self.counts[topic.name] += 1
        for cb in self._subs.get(topic.name, ()):
            try:
                cb(msg)
            except Exception as exc:  # noqa: BLE001 - isolate subscribers from each other
                self.errors.append((topic.name, exc))

    def raise_errors(self) -> None:
        """Re-raise the first subscriber exception recorded, if any."""
        if self.errors:
            name, exc = self.errors[0]
            raise RuntimeError(f"subscriber of {name!r} failed: {exc!r}") from exc
