# The bike scenario filmed from the side: the vantage 90° right of the cyclist's smoothed
# heading, at the cone's radius (planning/shots.py).
name: bike-side
description: "The bike loop, filmed from the cyclist's right (shot: side)."
duration_s: 90
seed: 1
world:
  ground: grass
  road: {kind: loop, radius_m: 100, wobble_m: 12, lobes: 5, width_m: 4, centre_n_m: 0,
         centre_e_m: -100}
actors:
  - {motion: cyclist, speed_m_s: 10.0, speed_spread_m_s: 2.0, brake_m_s2: 3.0, accel_m_s2: 1.5,
     lateral_accel_m_s2: 3.0, turn_interval_s: 8, start_road_m: 0, shirt: red, trousers: blue,
     is_subject: true}
camera: {fps: 30, hfov_deg: 75, k1: -0.05, noise_sigma: 3.0}
vehicle:
  params: {WPNAV_SPEED: 2000, WPNAV_ACCEL: 500}   # the side vantage outside a bend runs faster than the bike
chase: {altitude_m: 14, elevation_deg: 35, lead_s: 0.8, shot: side, shot_side: right,
        shot_change_speed_m_s: 6}
envelope: {fence_radius_m: 300, fence_margin_m: 5, alt_min_m: 4, alt_max_m: 100}
scoring: {warmup_s: 20}
