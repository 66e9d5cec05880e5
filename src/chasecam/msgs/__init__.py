"""chasecam.msgs."""
