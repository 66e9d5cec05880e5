# The walk scenario filmed by two drones: alpha takes off 15 m south of the walker, bravo
# 15 m east of it (90° apart about the subject); each keeps its own bearing (the cone) and
# they share their news over the fleet link (in-process here, Zenoh on real drones).
name: walk-pair
description: The walk filmed by two drones 90° apart about the subject, sharing news (a fleet).
duration_s: 60
seed: 1
home: {lat_deg: -31.9804, lon_deg: 115.8175, alt_amsl_m: 20.0, heading_deg: 0}
actors:
  - motion: walker
    speed_m_s: 1.5
    turn_interval_s: 5.0
    turn_max_deg: 60
    start_n_m: 15.0
    start_e_m: 0.0
    heading_deg: 30
    shirt: red
    trousers: blue
    height_spread_m: 0.07   # an adult: stature varies by about 7 cm between people
    is_subject: true
camera: {width_px: 640, height_px: 480, fps: 30, hfov_deg: 70, noise_sigma: 3.0}
vehicle:
  params:
    WPNAV_SPEED: 500      # cm/s: ≥ 1.25 × the walker's speed, with room to catch up
    WPNAV_ACCEL: 500      # cm/s/s
# The simulated Copter's attitude estimate is good to 0.2° (sim/vehicle/sensors.py) and its
# gimbal reports its encoder angles: the hardware's spec, as a user states theirs.
# The subject is an adult, so the shirt's centre (0.655 of the stature) is known to
# 0.655 × 7 cm = 4.6 cm.
ground: {attitude_sigma_deg: 0.2, gimbal_sigma_deg: 0.1, target_height_sigma_m: 0.046}
chase: {altitude_m: 12, elevation_deg: 35, lead_s: 0.6, setpoint_hz: 10}
envelope: {fence_radius_m: 300, fence_margin_m: 5, alt_min_m: 4, alt_max_m: 100}
# Following this walker (docs/tracking.md, "Is the subject's estimate honest?"): it walks at
# 1.5 m/s and turns by U(±60°) at 45°/s every 5 s on average, i.e. 0.30 m/s² per axis of
# white acceleration both as its RMS acceleration and as its heading diffusion; the simulated
# autopilot follows its GPS with a 0.46 s lag (K_POS 0.35 per 5 Hz fix); the colour
# detector's frame-to-frame jitter is about 1 % of its claimed variance, the rest of its
# error stays with the shirt's appearance.
tracker: {accel_sigma_m_s2: 0.3, vehicle_position_error_smoothing_s: 0.46,
          detection_error_white_share: 0.01}
scoring: {warmup_s: 20}
vehicles:
  - {name: bravo, home_n_m: 15.0, home_e_m: 15.0}
fleet: {min_separation_m: 5.0}
