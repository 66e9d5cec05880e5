"""chasecam.planning."""
