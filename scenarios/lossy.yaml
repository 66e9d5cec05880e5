# A poor camera link: 20% of frames dropped and 8 ms timing jitter. (30% MAVLink loss and
# 2 s outages need link-loss parameters the vehicle does not honour yet; see docs/world.md.)
name: lossy
description: Walker filmed with 20% dropped frames and 8 ms frame timing jitter.
duration_s: 90
seed: 1
actors:
  - {motion: walker, speed_m_s: 1.5, speed_spread_m_s: 0.5, turn_interval_s: 5, turn_max_deg: 60,
     start_n_m: 15, heading_deg: 30, shirt: red, trousers: blue, is_subject: true}
camera: {fps: 30, hfov_deg: 70, noise_sigma: 3.0, drop_pct: 20, jitter_ms: 8}
vehicle:
  params: {WPNAV_SPEED: 500, WPNAV_ACCEL: 500}
chase: {altitude_m: 12, elevation_deg: 35, lead_s: 0.6}
envelope: {fence_radius_m: 300, fence_margin_m: 5, alt_min_m: 4, alt_max_m: 100}
scoring: {warmup_s: 20}
