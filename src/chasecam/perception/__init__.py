"""chasecam.perception."""
