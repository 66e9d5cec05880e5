# The flight controller's polygon fence (uploaded by the ground station before the flight):
# the subject walks 25 m out of it and back; the drone stops at the fence, keeps the camera
# on the subject, and follows again when the subject comes back in.
name: fence-polygon
description: Walker leaves the flight controller's polygon fence by 25 m and comes back; the companion adopts the FC's fence.
duration_s: 100
seed: 1
home: {lat_deg: -31.9804, lon_deg: 115.8175, alt_amsl_m: 20.0, heading_deg: 0}
actors:
  - {motion: walker, speed_m_s: 2.0, speed_spread_m_s: 0.0, turn_interval_s: 600,
     turn_max_deg: 0, roam_radius_m: 70, start_n_m: 15, heading_deg: 5,
     shirt: red, trousers: blue, height_spread_m: 0.07, is_subject: true}
camera: {width_px: 640, height_px: 480, fps: 30, hfov_deg: 70, noise_sigma: 3.0}
vehicle:
  params: {WPNAV_SPEED: 500, WPNAV_ACCEL: 500, FENCE_ENABLE: 1, FENCE_TYPE: 5,
           FENCE_ACTION: 1, FENCE_MARGIN: 2, FENCE_ALT_MAX: 100}
  fence:   # as drawn in a ground station: a hexagon, 45 m north of home at its nearest edge
    - kind: polygon_inclusion
      frame: ned
      vertices: [[45, -50], [45, 50], [-20, 70], [-110, 40], [-110, -40], [-20, -70]]
ground: {attitude_sigma_deg: 0.2, gimbal_sigma_deg: 0.1, target_height_sigma_m: 0.046}
chase: {altitude_m: 12, elevation_deg: 35, lead_s: 0.6, setpoint_hz: 10}
# The site's setpoint limits: far above a walk, they act on jumps (a detour corner, a
# state change), which the setpoints then approach at ≤ 30 m/s² and ≤ 40 m/s.
envelope: {fence_radius_m: 300, fence_margin_m: 5, alt_min_m: 4, alt_max_m: 95,
           fc_fence: adopt, speed_max_h_m_s: 40, speed_max_up_m_s: 10,
           speed_max_down_m_s: 10, accel_max_h_m_s2: 30, accel_max_v_m_s2: 20}
tracker: {accel_sigma_m_s2: 0.3, vehicle_position_error_smoothing_s: 0.46,
          detection_error_white_share: 0.01}
scoring: {warmup_s: 20}
