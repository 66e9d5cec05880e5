"""chasecam.bench."""
