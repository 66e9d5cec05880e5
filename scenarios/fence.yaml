# The subject walks straight out of an 80 m geofence; the drone must stop at the fence.
name: fence
description: Walker heading straight out of an 80 m geofence at 2 m/s.
duration_s: 90
seed: 1
actors:
  - {motion: walker, speed_m_s: 2.0, turn_interval_s: 600, turn_max_deg: 0, roam_radius_m: 5000,
     start_n_m: 15, heading_deg: 45, shirt: red, trousers: blue, is_subject: true}
camera: {fps: 30, hfov_deg: 70, noise_sigma: 3.0}
vehicle:
  params: {WPNAV_SPEED: 500, WPNAV_ACCEL: 500, FENCE_ENABLE: 1, FENCE_RADIUS: 80,
           FENCE_MARGIN: 2}
chase: {altitude_m: 12, elevation_deg: 35, lead_s: 0.6}
envelope: {fence_radius_m: 80, fence_margin_m: 5, alt_min_m: 4, alt_max_m: 100}
scoring: {warmup_s: 20}
