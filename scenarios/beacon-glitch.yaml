# The subject's phone GPS (a beacon): 3 m noise, then a 500 m jump for 5 s at t = 40 s.
# The phone sends FOLLOW_TARGET at 1 Hz over the radio from its own system id (42); the
# companion gates each fix against the subject's track. See docs/scenarios-faults.md.
name: beacon-glitch
description: Walker whose phone GPS beacon has 3 m noise and a 500 m jump for 5 s at 40 s.
duration_s: 90
seed: 1
world:
  beacon: {enabled: true, noise_m: 3.0, rate_hz: 1.0, glitch_start_s: 40, glitch_duration_s: 5,
           glitch_offset_m: 500}
companion: {beacon_sysid: 42}
actors:
  - {motion: walker, speed_m_s: 1.5, speed_spread_m_s: 0.5, turn_interval_s: 5, turn_max_deg: 60,
     start_n_m: 15, heading_deg: 30, shirt: red, trousers: blue, is_subject: true}
camera: {fps: 30, hfov_deg: 70, noise_sigma: 3.0}
vehicle:
  params: {WPNAV_SPEED: 500, WPNAV_ACCEL: 500}
chase: {altitude_m: 12, elevation_deg: 35, lead_s: 0.6}
envelope: {fence_radius_m: 300, fence_margin_m: 5, alt_min_m: 4, alt_max_m: 100}
scoring: {warmup_s: 20}
