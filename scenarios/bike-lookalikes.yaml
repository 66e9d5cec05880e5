# Two riders in the same red club jersey on an open mountain-bike trail with switchbacks:
# the subject (blue shorts, white helmet) keeps a 6 m gap to the rider ahead or overtakes,
# the look-alike (black shorts, black helmet) is faster and overtakes the subject again and
# again; at the trail's ends both turn round and meet head on.
name: bike-lookalikes
description: Two riders in the same red jersey on a switchback trail, overtaking each other.
duration_s: 90
seed: 1
world:
  ground: grass
  road: {kind: trail, legs: 4, leg_length_m: 120, switchback_radius_m: 10, width_m: 3,
         heading_deg: 90, centre_n_m: 15, centre_e_m: -110}
actors:
  - {motion: cyclist, speed_m_s: 7.5, speed_spread_m_s: 1.5, brake_m_s2: 3.0, accel_m_s2: 1.5,
     lateral_accel_m_s2: 3.0, turn_interval_s: 8, start_road_m: 50, lane_m: 0.5, gap_m: 6,
     overtake: true, shirt: red, trousers: blue, head: white, is_subject: true}
  - {motion: cyclist, speed_m_s: 9.0, speed_spread_m_s: 1.5, brake_m_s2: 3.0, accel_m_s2: 1.5,
     lateral_accel_m_s2: 3.0, turn_interval_s: 8, start_road_m: 0, lane_m: 0.5, gap_m: 6,
     overtake: true, shirt: red, trousers: black, head: black, is_subject: false}
camera: {fps: 30, hfov_deg: 75, k1: -0.05, noise_sigma: 3.0}
vehicle:
  params: {WPNAV_SPEED: 1400, WPNAV_ACCEL: 500}   # ≥ 1.25 × 10.5 m/s
chase: {altitude_m: 14, elevation_deg: 35, lead_s: 0.8}
envelope: {fence_radius_m: 300, fence_margin_m: 5, alt_min_m: 4, alt_max_m: 100}
scoring: {warmup_s: 20}
# a person at the page taps the subject once it is in view (and again each second until chosen)
operator: {select_at_s: 5, pixel_sigma_px: 6}
