# A red car at 15–25 m/s on a winding road loop; motion blur on.
name: car
description: Red car at 15–25 m/s on a winding road loop, slowing for bends; motion blur.
duration_s: 90
seed: 1
world:
  road: {kind: loop, radius_m: 120, wobble_m: 8, lobes: 4, width_m: 7, centre_n_m: 0,
         centre_e_m: -120}
actors:
  - {motion: car, speed_m_s: 20.0, speed_spread_m_s: 5.0, accel_m_s2: 2.5, brake_m_s2: 4.0,
     lateral_accel_m_s2: 4.0, turn_interval_s: 10, shirt: red, trousers: black,
     is_subject: true}
camera: {fps: 30, hfov_deg: 80, noise_sigma: 3.0, motion_blur: true, exposure_s: 0.008}
vehicle:
  params: {WPNAV_SPEED: 3200, WPNAV_ACCEL: 500}   # ≥ 1.25 × 25 m/s
chase: {altitude_m: 18, elevation_deg: 35, lead_s: 1.0}
ground: {target_height_m: 0.8}
envelope: {fence_radius_m: 300, fence_margin_m: 5, alt_min_m: 4, alt_max_m: 100}
scoring: {warmup_s: 20}
