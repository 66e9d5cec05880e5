"""chasecam.sim."""
