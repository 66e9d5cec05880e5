# A runner on a trail through woods: rows of trees overhang two stretches of the trail and
# hide the runner for seconds at a time; a look-alike in the same red shirt (other trousers,
# other head) crosses the runner's path in each stretch, while it is hidden.
name: trail-run
description: Runner on a wooded trail; a red look-alike crosses during each occlusion.
duration_s: 90
seed: 1
world:
  ground: gravel
  road: {kind: trail, legs: 3, leg_length_m: 140, switchback_radius_m: 8, width_m: 2,
         heading_deg: 90, centre_n_m: 15, centre_e_m: -20}
  trees: {count: 40, radius_m: 90, centre_n_m: 30, centre_e_m: 50, height_m: 7,
          canopy_radius_m: 2.2, clear_radius_m: 8,
          at_ne_m: [[13.5, 72], [16.5, 77], [13.5, 82], [16.5, 87], [13.5, 92],
                    [29.5, 62], [32.5, 57], [29.5, 52], [32.5, 47], [29.5, 42]]}
actors:
  - {motion: runner, on_road: true, speed_m_s: 3.5, speed_spread_m_s: 0.4, accel_m_s2: 1.5,
     lateral_accel_m_s2: 2.0, turn_interval_s: 10, start_road_m: 0, shirt: red,
     trousers: blue, is_subject: true}
  - {motion: crosser, speed_m_s: 2.5, start_s: 24, cross_pass_m: 10, cross_miss_min_m: 0.8,
     cross_miss_max_m: 1.5, turn_max_deg: 10, start_n_m: 2, start_e_m: 84, heading_deg: 90,
     shirt: red, trousers: black, head: brown, is_subject: false}
  - {motion: crosser, speed_m_s: 2.5, start_s: 58, cross_pass_m: 10, cross_miss_min_m: 0.8,
     cross_miss_max_m: 1.5, turn_max_deg: 10, start_n_m: 44, start_e_m: 66, heading_deg: 90,
     shirt: red, trousers: grey, head: black, is_subject: false}
camera: {fps: 30, hfov_deg: 70, noise_sigma: 3.0}
vehicle:
  params: {WPNAV_SPEED: 500, WPNAV_ACCEL: 500}   # ≥ 1.25 × 3.9 m/s
chase: {altitude_m: 14, elevation_deg: 35, lead_s: 0.6}
envelope: {fence_radius_m: 300, fence_margin_m: 5, alt_min_m: 4, alt_max_m: 100}
scoring: {warmup_s: 20}
# a person at the page taps the subject once it is in view (and again each second until chosen)
operator: {select_at_s: 5, pixel_sigma_px: 6}
