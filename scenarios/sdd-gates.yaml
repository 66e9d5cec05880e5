# A real biker through the Stanford campus gates (SDD gates/video4): 40 pedestrians and
# 40 bikers come and go; three crowd members wear the subject's colours.
name: sdd-gates
description: A real SDD biker through the campus gates among real pedestrians and bikers.
duration_s: 70
seed: 1
world:
  sdd: {crowd_video: gates/video4, crowd_labels: [Pedestrian, Biker, Skater], crowd_max: 30,
        crowd_lookalikes: 3, start_s: 0, origin_n_m: 15, origin_e_m: 0, rotation_deg: 0}
  ground: asphalt
actors:
  - {motion: recorded, track: {video: gates/video4, track_id: -1, label: Biker}, shape: cyclist,
     shirt: red, trousers: blue, is_subject: true}
camera: {fps: 30, hfov_deg: 75, noise_sigma: 3.0}
vehicle:
  params: {WPNAV_SPEED: 900, WPNAV_ACCEL: 500}
chase: {altitude_m: 14, elevation_deg: 35, lead_s: 0.6}
envelope: {fence_radius_m: 300, fence_margin_m: 5, alt_min_m: 4, alt_max_m: 100}
scoring: {warmup_s: 20}
# a person at the page taps the subject once it is in view (and again each second until chosen)
operator: {select_at_s: 5, pixel_sigma_px: 6}
