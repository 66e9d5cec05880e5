"""The simulated camera: lens model and distortion, ground textures, the OpenCV renderer."""

from chasecam.sim.render.lens import Lens, camera_from_config, load_calibration
from chasecam.sim.render.renderer import Renderer

__all__ = ["Lens", "Renderer", "camera_from_config", "load_calibration"]
