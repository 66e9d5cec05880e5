# A cyclist at 8–12 m/s on a winding road loop, braking at 3 m/s² for bends and hazards.
name: bike
description: Cyclist at 8–12 m/s on a winding road loop, braking at 3 m/s² for bends and hazards.
duration_s: 90
seed: 1
world:
  ground: grass
  road: {kind: loop, radius_m: 100, wobble_m: 12, lobes: 5, width_m: 4, centre_n_m: 0,
         centre_e_m: -100}
actors:
  - {motion: cyclist, speed_m_s: 10.0, speed_spread_m_s: 2.0, brake_m_s2: 3.0, accel_m_s2: 1.5,
     lateral_accel_m_s2: 3.0, turn_interval_s: 8, start_road_m: 0, shirt: red, trousers: blue,
     is_subject: true}
camera: {fps: 30, hfov_deg: 75, k1: -0.05, noise_sigma: 3.0}
vehicle:
  params: {WPNAV_SPEED: 1600, WPNAV_ACCEL: 500}   # ≥ 1.25 × 12 m/s
chase: {altitude_m: 14, elevation_deg: 35, lead_s: 0.8}
envelope: {fence_radius_m: 300, fence_margin_m: 5, alt_min_m: 4, alt_max_m: 100}
scoring: {warmup_s: 20}
# a person at the page taps the subject once it is in view (and again each second until chosen)
operator: {select_at_s: 5, pixel_sigma_px: 6}
