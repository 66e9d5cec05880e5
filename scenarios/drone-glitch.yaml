# The drone's own GPS is poor (SIM_GPS1_NOISE 2 m, wandering) and glitches 20 m north for
# 15 s at t = 40 s, set in flight as a tester does in ArduPilot SITL (param set
# SIM_GPS1_GLTCH_X). The EKF refuses the glitched fixes (GPS_GLITCHING, "GPS Glitch or
# Compass error"), resets onto them after 7 s (the position jumps 20 m), and back again
# 7 s after the glitch ends. See docs/scenarios-faults.md.
name: drone-glitch
description: Walker; the drone's GPS is noisy (2 m) and glitches 20 m north from 40 to 55 s.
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
faults:
  - {at_s: 40, param: SIM_GPS1_GLTCH_X, value: 0.00018}   # degrees of latitude: ~20 m north
  - {at_s: 55, param: SIM_GPS1_GLTCH_X, value: 0.0}
scoring: {warmup_s: 20}
