# The subject plus three look-alikes in the same red shirt that cross its path again and again.
name: crowd
description: Red-shirted walker plus three red look-alikes crossing its path.
duration_s: 90
seed: 1
actors:
  - {motion: walker, speed_m_s: 1.5, speed_spread_m_s: 0.3, turn_interval_s: 6, turn_max_deg: 60,
     start_n_m: 15, heading_deg: 30, shirt: red, trousers: blue, is_subject: true}
  - {motion: crosser, speed_m_s: 2.2, start_s: 8, cross_pass_m: 8, start_n_m: 30,
     start_e_m: 12, heading_deg: 200, shirt: red, trousers: blue, is_subject: false}
  - {motion: crosser, speed_m_s: 2.0, start_s: 15, cross_pass_m: 8, start_n_m: 12,
     start_e_m: 18, heading_deg: 270, shirt: red, trousers: blue, is_subject: false}
  - {motion: crosser, speed_m_s: 2.4, start_s: 25, cross_pass_m: 8, start_n_m: 32,
     start_e_m: -10, heading_deg: 120, shirt: red, trousers: black, is_subject: false}
camera: {fps: 30, hfov_deg: 70, noise_sigma: 3.0}
vehicle:
  params: {WPNAV_SPEED: 500, WPNAV_ACCEL: 500}   # ≥ 1.25 × 1.8 m/s
chase: {altitude_m: 12, elevation_deg: 35, lead_s: 0.6}
envelope: {fence_radius_m: 300, fence_margin_m: 5, alt_min_m: 4, alt_max_m: 100}
scoring: {warmup_s: 20}
# a person at the page taps the subject once it is in view (and again each second until chosen)
operator: {select_at_s: 5, pixel_sigma_px: 6}
