# A skier carving down a bumpy 20° slope (moguls ±0.5 m every 10 m); two look-alikes in
# the same red jacket (other trousers, other helmets) traverse the slope and cross the
# subject's line, one at about 30 s and one at about 45 s.
name: ski-crossing
description: Skier on a bumpy slope; two red look-alikes traverse across its line.
duration_s: 60
seed: 1
world: {terrain: bumps, slope_deg: 20, downhill_deg: 0, slope_start_m: 0, ground: snow,
        bumps_amplitude_m: 0.5, bumps_wavelength_m: 10}
actors:
  - {motion: skier, speed_m_s: 12.0, speed_spread_m_s: 1.5, accel_m_s2: 2.0, carve_deg: 40,
     carve_period_s: 4, turn_interval_s: 6, start_n_m: 15, shirt: red, trousers: black,
     head: white, is_subject: true}
  - {motion: skier, speed_m_s: 9.0, accel_m_s2: 2.0, carve_deg: 10, carve_period_s: 5,
     carve_axis_deg: -75, turn_interval_s: 6, start_n_m: 250, start_e_m: 260, shirt: red,
     trousers: blue, head: yellow, is_subject: false}
  - {motion: skier, speed_m_s: 9.0, accel_m_s2: 2.0, carve_deg: 10, carve_period_s: 5,
     carve_axis_deg: 75, turn_interval_s: 6, start_n_m: 380, start_e_m: -390, shirt: red,
     trousers: white, head: black, is_subject: false}
camera: {fps: 30, hfov_deg: 75, noise_sigma: 3.0, exposure_change: 0.15, exposure_interval_s: 5}
vehicle:
  params: {WPNAV_SPEED: 1800, WPNAV_ACCEL: 500, WPNAV_SPEED_DN: 500, WPNAV_SPEED_UP: 500,
           WPNAV_ACCEL_Z: 250}
chase: {altitude_m: 15, elevation_deg: 35, lead_s: 0.8}
tracker: {accel_sigma_m_s2: 2.5}
envelope: {fence_radius_m: 1000, fence_margin_m: 5, alt_min_m: 6, alt_max_m: 60,
           alt_reference: terrain}
companion: {terrain_file: world, terrain_sigma_m: 0.5, terrain_spacing_m: 2.5}
scoring: {warmup_s: 20}
# a person at the page taps the subject once it is in view (and again each second until chosen)
operator: {select_at_s: 5, pixel_sigma_px: 6}
