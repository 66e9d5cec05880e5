# A skier carving S-turns at 10–15 m/s down a 20° snow slope; auto-exposure swings on snow.
# The companion has a terrain map of the slope (surveyed from the world into a .npz file):
# it localises on it and flies 15 m above the snow under the vantage, far below home.
name: ski
description: Skier carving at 10–15 m/s down a 20° snow slope; exposure changes on the snow.
duration_s: 60
seed: 1
world: {terrain: slope, slope_deg: 20, downhill_deg: 0, slope_start_m: 0, ground: snow}
actors:
  - {motion: skier, speed_m_s: 12.5, speed_spread_m_s: 2.5, accel_m_s2: 2.0, carve_deg: 45,
     carve_period_s: 4, turn_interval_s: 6, start_n_m: 15, shirt: red, trousers: black,
     is_subject: true}
camera: {fps: 30, hfov_deg: 75, noise_sigma: 3.0, exposure_change: 0.15, exposure_interval_s: 5}
vehicle:
  # ≥ 1.25 × 15 m/s; the skier sinks ~4 m/s: descend at up to 5 m/s (ArduPilot's maximum)
  params: {WPNAV_SPEED: 2000, WPNAV_ACCEL: 500, WPNAV_SPEED_DN: 500, WPNAV_SPEED_UP: 500,
           WPNAV_ACCEL_Z: 250}
chase: {altitude_m: 15, elevation_deg: 35, lead_s: 0.8}
# Carving S-turns (±45° every 4 s at 10–15 m/s) is acceleration of several m/s² most of the
# time: the default white-acceleration σ of 1.5 m/s² (a walker's) leaves the velocity
# 3.6 m/s wrong and claims a tenth of that. 2.5 m/s² is where the velocity's own NEES is
# 3.3 ≈ its 3 degrees of freedom (replayed observations of seeds 1–2; docs/planning.md).
tracker: {accel_sigma_m_s2: 2.5}
envelope: {fence_radius_m: 1000, fence_margin_m: 5, alt_min_m: 6, alt_max_m: 60,
           alt_reference: terrain}
companion: {terrain_file: world, terrain_sigma_m: 0.5, terrain_spacing_m: 5}
scoring: {warmup_s: 20}
