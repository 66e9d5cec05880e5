# A poor link: 30% of MAVLink packets lost each way, two 2 s radio outages, and a camera
# dropping 20% of its frames with 8 ms timing jitter.
name: lossy
description: Walker; 30% MAVLink loss, 2 s outages, 20% dropped frames, 8 ms jitter.
duration_s: 90
seed: 1
actors:
  - {motion: walker, speed_m_s: 1.5, speed_spread_m_s: 0.5, turn_interval_s: 5, turn_max_deg: 60,
     start_n_m: 15, heading_deg: 30, shirt: red, trousers: blue, is_subject: true}
camera: {fps: 30, hfov_deg: 70, noise_sigma: 3.0, drop_pct: 20, jitter_ms: 8}
vehicle:
  params: {WPNAV_SPEED: 500, WPNAV_ACCEL: 500}
  radio_loss_pct: 30
  radio_outages_s: [[35, 37], [60, 62]]
chase: {altitude_m: 12, elevation_deg: 35, lead_s: 0.6}
envelope: {fence_radius_m: 300, fence_margin_m: 5, alt_min_m: 4, alt_max_m: 100}
scoring: {warmup_s: 20}
