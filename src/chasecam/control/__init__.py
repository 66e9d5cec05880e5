"""chasecam.control."""
