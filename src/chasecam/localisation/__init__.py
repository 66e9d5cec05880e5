"""chasecam.localisation."""
