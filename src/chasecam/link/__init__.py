"""MAVLink to the flight controller: the only package that imports pymavlink."""

from chasecam.link.link import MavLinkCore

__all__ = ["MavLinkCore"]
