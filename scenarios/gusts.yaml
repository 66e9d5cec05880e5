# 10 m/s wind from the west. Once the vehicle honours it, SIM_WIND_TURB makes it gust.
name: gusts
description: Runner chased in a 10 m/s westerly wind (SIM_WIND_SPD/DIR).
duration_s: 90
seed: 1
actors:
  - {motion: runner, speed_m_s: 4.5, speed_spread_m_s: 0.5, turn_interval_s: 8, turn_max_deg: 60,
     turn_rate_deg_s: 45, start_n_m: 15, heading_deg: 60, shirt: red, trousers: blue,
     is_subject: true}
camera: {fps: 30, hfov_deg: 70, noise_sigma: 3.0, motion_blur: true, exposure_s: 0.01}
vehicle:
  params: {WPNAV_SPEED: 700, WPNAV_ACCEL: 500, SIM_WIND_SPD: 10.0, SIM_WIND_DIR: 270.0,
           SIM_WIND_TURB: 4.0}
chase: {altitude_m: 12, elevation_deg: 35, lead_s: 0.6}
envelope: {fence_radius_m: 300, fence_margin_m: 5, alt_min_m: 4, alt_max_m: 100}
scoring: {warmup_s: 20}
