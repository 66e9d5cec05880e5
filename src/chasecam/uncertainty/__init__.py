"""chasecam.uncertainty."""
