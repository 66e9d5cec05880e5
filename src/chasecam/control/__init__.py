"""The supervisor: modes, failsafe yield, and the setpoint stream (DESIGN §4 control)."""

from chasecam.control.consent import ConsentConfig
from chasecam.control.supervisor import Supervisor

__all__ = ["ConsentConfig", "Supervisor"]
