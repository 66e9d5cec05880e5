"""The simulated ArduPilot Copter: airframe dynamics, gimbal, autopilot and MAVLink server."""

from chasecam.sim.vehicle.vehicle import Home, SimVehicle

__all__ = ["Home", "SimVehicle"]
