"""chasecam.tracking."""
