"""chasecam.link."""
