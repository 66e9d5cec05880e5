"""The message bus: typed topics, in-process publish/subscribe, and a periodic scheduler.

A topic is a name bound to one message type; publishing anything else is an error. Delivery
is synchronous and in subscription order, so a lockstep run is deterministic. The same
topic names can later be carried between processes (Eclipse Zenoh) without the stages
noticing.
"""

from chasecam.bus.bus import Bus, Topic
from chasecam.bus.scheduler import Scheduler

__all__ = ["Bus", "Scheduler", "Topic"]
