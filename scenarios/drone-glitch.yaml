# The drone's own GPS is poor: noisy and wandering (SIM_GPS1_NOISE). Once the vehicle
# honours them, this scenario adds SIM_GPS1_GLTCH_X/Y (a 20 m glitch) — see docs/world.md.
name: drone-glitch
description: Walker chased by a drone whose GPS is noisy and wanders (SIM_GPS1_NOISE 2 m).
duration_s: 90
seed: 1
actors:
  - {motion: walker, speed_m_s: 1.5, speed_spread_m_s: 0.5, turn_interval_s: 5, turn_max_deg: 60,
     start_n_m: 15, heading_deg: 30, shirt: red, trousers: blue, is_subject: true}
camera: {fps: 30, hfov_deg: 70, noise_sigma: 3.0}
vehicle:
  params: {WPNAV_SPEED: 500, WPNAV_ACCEL: 500, SIM_GPS1_NOISE: 2.0}
chase: {altitude_m: 12, elevation_deg: 35, lead_s: 0.6}
envelope: {fence_radius_m: 300, fence_margin_m: 5, alt_min_m: 4, alt_max_m: 100}
scoring: {warmup_s: 20}
