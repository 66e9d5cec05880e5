# chasecam deployment config for a Raspberry Pi companion computer wired to the flight
# controller's TELEM2 port, with a USB camera on a 2-axis gimbal.
#   chasecam config --print --config deploy/raspberry-pi.yaml   shows every key with its
#   unit, range and where its value came from; unknown keys and bad values are refused.
# Precedence: this file < CHASECAM_SECTION__KEY environment variables < command line.

connection:
  # Pi UART (GPIO 14/15) to TELEM2. On the flight controller set SERIAL2_PROTOCOL 2
  # (MAVLink2) and SERIAL2_BAUD 921.  A USB link would be /dev/ttyACM0; through
  # mavlink-router or MAVProxy use udpin:0.0.0.0:14550 or tcp:127.0.0.1:5760.
  url: /dev/ttyAMA0,921600
  vehicle_sysid: 0            # 0: the first autopilot heard (SYSID_THISMAV)
  signing_key_file: ""        # e.g. /etc/chasecam/signing.key (same key as the FC's)
  timesync: true
  statustext: true            # "chasecam: following track 3" on the ground station

camera:
  uri: /dev/video0            # or rtsp://192.168.144.25:8554/main for an IP gimbal camera
  calibration_file: /etc/chasecam/camera.yaml   # chasecam calibrate writes it (ROS format)
  width_px: 640
  height_px: 480
  hfov_deg: 70                # used only without a calibration file

mount:
  kind: gimbal                # or fixed: the vehicle yaws to frame
  gimbal_protocol: v2         # MNT1_TYPE with Gimbal Protocol v2; mount_control for older
  pitch_deg: -35              # fixed mounts only: boresight pitch, negative down
  lever_arm_frd_m: [0.08, 0.0, 0.05]

# By default chasecam never arms, takes off or changes mode. The pilot arms, takes off and
# switches to GUIDED to engage it; any other mode yields at once; GUIDED re-engages.
consent:
  takeoff: false
  mode_changes: false
  engage_alt_min_m: 3

chase:
  altitude_m: 12
  elevation_deg: 35
  lead_s: 0.6
  setpoint_hz: 10

envelope:                     # keep it inside the flight controller's own fence
  fence_radius_m: 150
  fence_margin_m: 5
  alt_min_m: 5
  alt_max_m: 60

ground:
  target_height_m: 1.15       # the subject's shirt centre above the ground

companion:
  detector: default           # red shirt; colour-learnt, aruco, orb, csrt+colour, …
  beacon_sysid: 0             # the subject's phone (FOLLOW_TARGET); -1 none

log_level: info
