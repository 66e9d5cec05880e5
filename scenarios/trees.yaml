# A walker in an orchard of trees: canopies hide it again and again for 1–3 s at a time.
name: trees
description: Walker at 2 m/s among trees; canopies hide it repeatedly for 1–3 s.
duration_s: 90
seed: 1
world:
  trees: {count: 90, radius_m: 70, height_m: 7, canopy_radius_m: 2.2, clear_radius_m: 6,
          at_ne_m: [[22, 6], [30, 14]]}
actors:
  - {motion: walker, speed_m_s: 2.0, turn_interval_s: 8, turn_max_deg: 45, roam_radius_m: 60,
     start_n_m: 15, heading_deg: 30, shirt: red, trousers: blue, is_subject: true}
camera: {fps: 30, hfov_deg: 70, noise_sigma: 3.0}
vehicle:
  params: {WPNAV_SPEED: 500, WPNAV_ACCEL: 500}   # ≥ 1.25 × 2 m/s
chase: {altitude_m: 14, elevation_deg: 35, lead_s: 0.6}
envelope: {fence_radius_m: 300, fence_margin_m: 5, alt_min_m: 4, alt_max_m: 100}
scoring: {warmup_s: 20}
# a person at the page taps the subject once it is in view (and again each second until chosen)
operator: {select_at_s: 5, pixel_sigma_px: 6}
