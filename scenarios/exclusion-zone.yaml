# A building the drone must not fly over (an exclusion zone in the companion's config and in
# the flight controller's fence) stands across the subject's path: the subject walks past
# it (through its gate), the drone detours round it, there and back.
name: exclusion-zone
description: Walker passes a 24 × 16 m no-fly zone on its path, there and back; the drone detours round it.
duration_s: 120
seed: 1
home: {lat_deg: -31.9804, lon_deg: 115.8175, alt_amsl_m: 20.0, heading_deg: 0}
actors:
  - {motion: walker, speed_m_s: 2.0, speed_spread_m_s: 0.0, turn_interval_s: 600,
     turn_max_deg: 0, roam_radius_m: 115, start_n_m: 15, heading_deg: 0,
     shirt: red, trousers: blue, height_spread_m: 0.07, is_subject: true}
camera: {width_px: 640, height_px: 480, fps: 30, hfov_deg: 70, noise_sigma: 3.0}
vehicle:
  params: {WPNAV_SPEED: 500, WPNAV_ACCEL: 500, FENCE_ENABLE: 1, FENCE_TYPE: 7,
           FENCE_ACTION: 1, FENCE_RADIUS: 200, FENCE_MARGIN: 2}
  fence:
    - kind: polygon_exclusion
      frame: ned
      vertices: [[62, -10], [62, 14], [78, 14], [78, -10]]
ground: {attitude_sigma_deg: 0.2, gimbal_sigma_deg: 0.1, target_height_sigma_m: 0.046}
chase: {altitude_m: 12, elevation_deg: 35, lead_s: 0.6, setpoint_hz: 10}
envelope:
  fence_radius_m: 190
  fence_margin_m: 5
  alt_min_m: 4
  alt_max_m: 95
  fc_fence: check
  # setpoint limits far above a walk: they act on jumps (a detour corner, a state change)
  speed_max_h_m_s: 40
  speed_max_up_m_s: 10
  speed_max_down_m_s: 10
  accel_max_h_m_s2: 30
  accel_max_v_m_s2: 20
  exclusions:
    - {kind: polygon, frame: ned, vertices: [[62, -10], [62, 14], [78, 14], [78, -10]]}
tracker: {accel_sigma_m_s2: 0.3, vehicle_position_error_smoothing_s: 0.46,
          detection_error_white_share: 0.01}
scoring: {warmup_s: 20}
