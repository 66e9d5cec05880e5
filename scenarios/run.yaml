# A runner at 4–6 m/s making sharp 90° turns within 2 s, an ArUco marker on the back,
# seen through a lens with mild barrel distortion, over gently rolling hills (±3 m).
name: run
description: Runner at 4–6 m/s, 90° turns within 2 s, ArUco on the back, barrel lens, hills.
duration_s: 90
seed: 1
world: {terrain: hills, hills_amplitude_m: 3, hills_wavelength_m: 90}
actors:
  - {motion: runner, speed_m_s: 5.0, speed_spread_m_s: 1.0, accel_m_s2: 2.5, turn_interval_s: 6,
     turn_max_deg: 90, turn_rate_deg_s: 60, roam_radius_m: 150, start_n_m: 15, heading_deg: 20,
     shirt: red, trousers: black, marker_id: 7, marker_dict: 4X4_50, marker_size_m: 0.25,
     is_subject: true}
camera: {fps: 30, hfov_deg: 80, k1: -0.08, k2: 0.01, noise_sigma: 3.0}
vehicle:
  # ≥ 1.25 × 6 m/s; climb at 5 m/s, 2.5 m/s²: the runner gains 5 m a second on a drone still
  # climbing, and from low and far the bearings graze the hills (docs/planning.md)
  params: {WPNAV_SPEED: 900, WPNAV_ACCEL: 500, WPNAV_SPEED_UP: 500, WPNAV_ACCEL_Z: 250}
chase: {altitude_m: 12, elevation_deg: 35, lead_s: 0.6, subject_speed_max_m_s: 7}
envelope: {fence_radius_m: 300, fence_margin_m: 5, alt_min_m: 4, alt_max_m: 100}
# The companion has a terrain map of the hills (surveyed from the world into a .npz file).
# The runner's back marker punches a hole in the shirt blob, and the blob splitter cuts the
# runner in two (both of its rules fire: docs/tracking.md); no look-alikes here, so it is off.
companion: {terrain_file: world, terrain_sigma_m: 0.3, terrain_spacing_m: 5, split_merged_blobs: false}
# No trees here to hide the runner: a subject track unseen for 4 s (20 m at 5 m/s) is a
# bad start coasting away, not an occlusion; left for the default 12 s it keeps new tracks
# of the runner from being born near it (docs/planning.md).
tracker: {subject_max_coast_s: 4}
scoring: {warmup_s: 20}
