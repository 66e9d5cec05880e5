"""chasecam: vision-driven chase-cam for ArduPilot multirotors."""

__version__ = "0.1.0"
