"""chasecam.bus."""
