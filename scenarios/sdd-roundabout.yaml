# A real biker (Stanford Drone Dataset, deathCircle/video2) as the subject among the
# roundabout's real bikers and pedestrians, four of them in the subject's colours.
# Needs the SDD annotations (world.sdd.data_dir or --sdd-dir; default ../shared/data/sdd).
name: sdd-roundabout
description: A real SDD biker through a busy roundabout; real crowd, four in the subject's colours.
duration_s: 60
seed: 1
world:
  sdd: {crowd_video: deathCircle/video2, crowd_labels: [Pedestrian, Biker], crowd_max: 24,
        crowd_lookalikes: 4, start_s: 0, origin_n_m: 15, origin_e_m: 0, smooth_s: 0.5}
  ground: gravel
actors:
  - {motion: recorded, track: {video: deathCircle/video2, track_id: -1, label: Biker},
     shape: cyclist, shirt: red, trousers: blue, is_subject: true}
camera: {fps: 30, hfov_deg: 75, k1: -0.05, noise_sigma: 3.0}
vehicle:
  params: {WPNAV_SPEED: 900, WPNAV_ACCEL: 500}   # ≥ 1.25 × the biker's ~7 m/s peaks
chase: {altitude_m: 14, elevation_deg: 35, lead_s: 0.6}
envelope: {fence_radius_m: 300, fence_margin_m: 5, alt_min_m: 4, alt_max_m: 100}
scoring: {warmup_s: 20}
# a person at the page taps the subject once it is in view (and again each second until chosen)
operator: {select_at_s: 5, pixel_sigma_px: 6}
