"""chasecam.app."""
