# The simulated scenarios, one entry each, read by sim_fixtures/suite.py's builder (`eyeinsky sim list`).
# S1-S8 and M1-M7 follow table 3.3 of the thesis (drones, camera altitude, max/min distance, max
# altitude difference; durations shortened from 1-4.5 min to 20-40 s); X1-X3 mix classes; T1-T5
# replay the camera's attitude from the ArduPilot SITL logs in sim_fixtures/sitl_logs.
#
# Add a scenario by adding an entry (here, or in a YAML file named by EYEINSKY_SCENARIOS, colon-separated).
# Fields (sim_fixtures/scenario_table.py holds the schema and its descriptions):
#   suite: accuracy (the accuracy suite, `eyeinsky sim render --suite default`) | replay | extra
#   row: the thesis-table row: drones, cam_alt_m, max_dist_m, min_dist_m, max_alt_diff_m (m)
#   camera: how the camera platform moves: static | pan (after the targets marked aim) | follow
#           (flies behind the first aim target) | sitl_replay (attitude from a .tlog)
#   targets: in order; each a class, an id (the first of `count`), and a path:
#       polar: a smooth random walk around the camera inside a bearing sector and a range/height band
#       crossing: a straight pass across the view; crash_pair: two drones that collide
#       follow: ahead of the camera along its own track
#   occluders: trees, flanking_trees (a pair between camera and targets), buildings
# Numbers may be arithmetic over the row's fields, duration_s, hfov, bearing_half (0.8 x half the
# horizontal field of view), cam_h_half (0.7 x half the vertical one), min(), max() and pi.
# Random draws follow the order written here (tests/sim_fixtures/test_suite_renderings.py pins them).

S1:
  description: Stationary, 1 drone, simple motion
  suite: accuracy
  thesis: table 3.3 S1
  row: {drones: 1, cam_alt_m: 150, max_dist_m: 35, min_dist_m: 10, max_alt_diff_m: 0}
  duration_s: 30
  camera: {motion: static}
  degradations: {noise_sigma: 1.5}
  targets:
    - {class: drone, id: 1, path: {kind: polar, r_min: min_dist_m, r_max: max_dist_m}}

S2:
  description: Stationary, 1 drone, altitude difference
  suite: accuracy
  thesis: table 3.3 S2
  row: {drones: 1, cam_alt_m: 150, max_dist_m: 35, min_dist_m: 10, max_alt_diff_m: 10}
  duration_s: 36
  camera: {motion: static}
  degradations: {noise_sigma: 1.5}
  targets:
    - {class: drone, id: 1, path: {kind: polar, r_min: min_dist_m, r_max: max_dist_m}}

S3:
  description: Stationary, 1 drone, far away, altitude difference
  suite: accuracy
  thesis: table 3.3 S3
  row: {drones: 1, cam_alt_m: 150, max_dist_m: 85, min_dist_m: 10, max_alt_diff_m: 12}
  duration_s: 32
  camera: {motion: static}
  degradations: {noise_sigma: 1.5}
  targets:
    - {class: drone, id: 1, path: {kind: polar, r_min: min_dist_m, r_max: max_dist_m}}

S4:
  description: Stationary, 2 drones, simple motion (overlapping)
  suite: accuracy
  thesis: table 3.3 S4
  row: {drones: 2, cam_alt_m: 150, max_dist_m: 38, min_dist_m: 4, max_alt_diff_m: 0}
  duration_s: 24
  camera: {motion: static}
  degradations: {noise_sigma: 1.5}
  targets:  # criss-crossing in a narrow sector, so that they overlap in the image
    - {class: drone, id: 1, path: {kind: polar, bearing_half: bearing_half * 0.6, r_min: 12, r_max: max_dist_m, dh_max: 0.0, leg_s: 4.0}}
    - {class: drone, id: 2, path: {kind: polar, bearing_half: bearing_half * 0.6, r_min: min_dist_m, r_max: max_dist_m, dh_max: 0.0, leg_s: 4.0}}

S5:
  description: Stationary, 2 drones, altitude difference
  suite: accuracy
  thesis: table 3.3 S5
  row: {drones: 2, cam_alt_m: 150, max_dist_m: 38, min_dist_m: 8, max_alt_diff_m: 11}
  duration_s: 34
  camera: {motion: static}
  degradations: {noise_sigma: 1.5}
  targets:
    - {class: drone, id: 1, path: {kind: polar, r_min: min_dist_m, r_max: max_dist_m}}
    - {class: drone, id: 2, path: {kind: polar, r_min: min_dist_m, r_max: 0.6 * max_dist_m}}

S6:
  description: Stationary, 2 drones, far away, altitude difference
  suite: accuracy
  thesis: table 3.3 S6
  row: {drones: 2, cam_alt_m: 150, max_dist_m: 93, min_dist_m: 11, max_alt_diff_m: 12}
  duration_s: 40
  camera: {motion: static}
  degradations: {noise_sigma: 1.5}
  targets:
    - {class: drone, id: 1, path: {kind: polar, r_min: min_dist_m, r_max: max_dist_m}}
    - {class: drone, id: 2, path: {kind: polar, r_min: min_dist_m, r_max: 0.6 * max_dist_m}}

S7:
  description: Stationary, 2 drones, minor occlusion by trees, low camera
  suite: accuracy
  thesis: table 3.3 S7
  row: {drones: 2, cam_alt_m: 4.5, max_dist_m: 50, min_dist_m: 30, max_alt_diff_m: 4.5}
  duration_s: 24
  camera: {motion: static}
  degradations: {noise_sigma: 1.5}
  targets:
    - {class: drone, id: 1, count: 2, path: {kind: polar, r_min: min_dist_m, r_max: max_dist_m, leg_s: 6.0, min_height: -2.5}}
  occluders:  # a few trees between the camera and the drones, and a treeline behind them
    - {kind: flanking_trees, first_id: 200, r_min: 22, r_max: 28, h_min: 4.0, h_max: 6.0, spread_min: 0.35, spread_max: 0.8}
    - {kind: trees, first_id: 100, count: 40, r_min: 60, r_max: 140, spread: 0.7, h_min: 8.0, h_max: 16.0}

S8:
  description: Stationary, 2 drones, crash
  suite: accuracy
  thesis: table 3.3 S8
  row: {drones: 2, cam_alt_m: 200, max_dist_m: 40, min_dist_m: 5, max_alt_diff_m: 0}
  duration_s: 20
  camera: {motion: static}
  degradations: {noise_sigma: 1.5}
  targets:
    - {class: drone, id: 1, count: 2, path: {kind: crash_pair, meet_m: 22, crash_at: 0.55}}

M1:
  description: Moving, 1 drone, rotating camera
  suite: accuracy
  thesis: table 3.3 M1
  row: {drones: 1, cam_alt_m: 200, max_dist_m: 55, min_dist_m: 6, max_alt_diff_m: 6}
  duration_s: 28
  camera: {motion: pan, pan_amplitude: 0.3, jitter_amplitude: 0.12}
  degradations: {noise_sigma: 1.5, motion_blur_s: 0.004}
  targets:
    - {class: drone, id: 1, aim: true, path: {kind: polar, bearing_half: 0.9, r_min: min_dist_m + 2, r_max: max_dist_m, leg_s: 5.0}}

M2:
  description: Moving, 2 drones, rotating camera
  suite: accuracy
  thesis: table 3.3 M2
  row: {drones: 2, cam_alt_m: 200, max_dist_m: 65, min_dist_m: 6, max_alt_diff_m: 10}
  duration_s: 32
  camera: {motion: pan, pan_amplitude: 0.3, jitter_amplitude: 0.12}
  degradations: {noise_sigma: 1.5, motion_blur_s: 0.004}
  targets:
    - {class: drone, id: 1, count: 2, aim: true, path: {kind: polar, bearing_half: 0.9, r_min: min_dist_m + 2, r_max: max_dist_m, leg_s: 5.0}}

M3:
  description: Moving, 2 drones, rotating and translating camera
  suite: accuracy
  thesis: table 3.3 M3
  row: {drones: 2, cam_alt_m: 150, max_dist_m: 55, min_dist_m: 5, max_alt_diff_m: 6}
  duration_s: 28
  camera:
    motion: pan
    pan_amplitude: 0.3
    jitter_amplitude: 0.12
    # The camera's own track (m, forward/right/down of its start heading), flown at constant speed.
    track: [[0, 0, 0], [15, 10, 0], [30, 5, -3], [45, 20, 0], [60, 10, 0], [75, 25, 0]]
    track_speed: 75.0 / (duration_s + 4)
    track_t0: -2.0
  degradations: {noise_sigma: 1.5, motion_blur_s: 0.004}
  targets:
    - {class: drone, id: 1, count: 2, aim: true, path: {kind: polar, bearing_half: 0.9, r_min: min_dist_m + 2, r_max: max_dist_m, leg_s: 5.0}}
  occluders:
    - {kind: buildings, count: 25, r_min: 150, r_max: 900}

M4:
  description: Moving, 1 drone, follow simple
  suite: accuracy
  thesis: table 3.3 M4
  row: {drones: 1, cam_alt_m: 200, max_dist_m: 14, min_dist_m: 14, max_alt_diff_m: 0}
  duration_s: 20
  camera: {motion: follow, speed: 6.0}
  degradations: {noise_sigma: 1.5, motion_blur_s: 0.004}
  targets:
    - {class: drone, id: 1, aim: true, path: {kind: follow, lead_m: min_dist_m, height_m: 0.5, wobble: 1.0}}

M5:
  description: Moving, 2 drones, follow and rotating camera, low altitude
  suite: accuracy
  thesis: table 3.3 M5
  row: {drones: 2, cam_alt_m: 15, max_dist_m: 20, min_dist_m: 20, max_alt_diff_m: 0}
  duration_s: 20
  camera: {motion: follow, speed: 5.0, yaw_swing: 0.18, yaw_swing_period_s: 7.0}
  degradations: {noise_sigma: 1.5, motion_blur_s: 0.004}
  targets:
    - {class: drone, id: 1, aim: true, path: {kind: follow, lead_m: min_dist_m, height_m: 0.5, wobble: 1.0}}
    - {class: drone, id: 2, path: {kind: follow, lead_m: max_dist_m * 1.8, height_m: 1.5, wobble: 3.0}}
  occluders:  # below the flight altitude: the platform flies over them, not through them
    - {kind: trees, count: 260, r_min: 20, r_max: 400, h_min: 5.0, h_max: "min(15.0, 0.7 * cam_alt_m)"}
    - {kind: buildings, count: 20, r_min: 60, r_max: 400, h_max: "min(18.0, 0.7 * cam_alt_m)"}

M6:
  description: Moving, 2 drones, follow and rotating camera, low altitude
  suite: accuracy
  thesis: table 3.3 M6
  row: {drones: 2, cam_alt_m: 25, max_dist_m: 25, min_dist_m: 15, max_alt_diff_m: 0}
  duration_s: 24
  camera: {motion: follow, speed: 6.0, yaw_swing: 0.18, yaw_swing_period_s: 7.0}
  degradations: {noise_sigma: 1.5, motion_blur_s: 0.004}
  targets:
    - {class: drone, id: 1, aim: true, path: {kind: follow, lead_m: min_dist_m, height_m: 0.5, wobble: 1.0}}
    - {class: drone, id: 2, path: {kind: follow, lead_m: max_dist_m * 1.8, height_m: 1.5, wobble: 3.0}}
  occluders:
    - {kind: trees, count: 260, r_min: 20, r_max: 400, h_min: 5.0, h_max: "min(15.0, 0.7 * cam_alt_m)"}
    - {kind: buildings, count: 20, r_min: 60, r_max: 400, h_max: "min(18.0, 0.7 * cam_alt_m)"}

M7:
  description: Moving, 2 drones, follow, sharp turns
  suite: accuracy
  thesis: table 3.3 M7
  row: {drones: 2, cam_alt_m: 40, max_dist_m: 15, min_dist_m: 10, max_alt_diff_m: 0}
  duration_s: 40
  camera: {motion: follow, speed: 7.0, sharp_turns: true}
  degradations: {noise_sigma: 1.5, motion_blur_s: 0.004}
  targets:
    - {class: drone, id: 1, aim: true, path: {kind: follow, lead_m: 12.0, height_m: 0.5, wobble: 1.0}}
    - {class: drone, id: 2, path: {kind: follow, lead_m: max_dist_m * 1.8, height_m: 1.5, wobble: 3.0}}
  occluders:
    - {kind: trees, count: 260, r_min: 20, r_max: 400, h_min: 5.0, h_max: "min(15.0, 0.7 * cam_alt_m)"}
    - {kind: buildings, count: 20, r_min: 60, r_max: 400, h_max: "min(18.0, 0.7 * cam_alt_m)"}

X1:
  description: "Mixed: drone with birds nearby, low stationary camera over fields"
  suite: accuracy
  row: {drones: 1, cam_alt_m: 30, max_dist_m: 60, min_dist_m: 8, max_alt_diff_m: 8}
  duration_s: 25
  camera: {motion: static}
  degradations: {noise_sigma: 1.5}
  targets:
    - {class: drone, id: 1, path: {kind: polar, r_min: 12, r_max: 45}}
    - {class: bird, id: 10, count: 3, path: {kind: polar, bearing_half: bearing_half * 1.2, r_min: 8, r_max: 60, leg_s: 3.0}}
  occluders:
    - {kind: trees, first_id: 0, count: 30, r_min: 80, r_max: 250, spread: 0.8, h_min: 8.0, h_max: 18.0}

X2:
  description: "Mixed: drones, a bird, a light aircraft and a far airliner"
  suite: accuracy
  row: {drones: 2, cam_alt_m: 120, max_dist_m: 70, min_dist_m: 10, max_alt_diff_m: 10}
  duration_s: 25
  camera: {motion: static}
  degradations: {noise_sigma: 1.5}
  targets:
    - {class: drone, id: 1, count: 2, path: {kind: polar, r_min: min_dist_m, r_max: max_dist_m}}
    - {class: bird, id: 10, path: {kind: polar, r_min: 15, r_max: 50, dh_max: 8, leg_s: 3.0}}
    - {class: airplane, id: 20, variant: 0, size_m: 11.0, path: {kind: crossing, distance_m: 450.0, speed_m_s: 55.0, height_m: 60.0}}
    - {class: airplane, id: 21, variant: 1, size_m: 36.0, path: {kind: crossing, distance_m: 5000.0, speed_m_s: 230.0, height_m: 900.0}}

X3:
  description: "Mixed: drones, birds and a helicopter, panning camera"
  suite: accuracy
  row: {drones: 2, cam_alt_m: 80, max_dist_m: 60, min_dist_m: 10, max_alt_diff_m: 8}
  duration_s: 25
  camera: {motion: pan, pan_amplitude: 0.35, jitter_amplitude: 0.0}
  degradations: {noise_sigma: 1.5, motion_blur_s: 0.004}
  targets:
    - {class: drone, id: 1, count: 2, aim: true, path: {kind: polar, bearing_half: 0.9, r_min: min_dist_m + 2, r_max: max_dist_m, leg_s: 5.0}}
    - {class: bird, id: 10, count: 2, path: {kind: polar, bearing_half: 0.35, r_min: 10, r_max: 45, dh_max: 6, leg_s: 3.0}}
    - {class: helicopter, id: 30, path: {kind: polar, bearing_half: 0.35, r_min: 200, r_max: 450, dh_max: 30, leg_s: 8.0}}

T1:
  description: "Replay: SITL yaw sweep 20 deg/s back and forth, 3 drones in the swept sector"
  suite: replay
  row: {drones: 3, cam_alt_m: 60, max_dist_m: 60, min_dist_m: 20, max_alt_diff_m: 6}
  duration_s: 24
  # Drones spread over the swept sector, inside it by half a field of view.
  camera: {motion: sitl_replay, log: b_yaw_sweep, log_start_s: 3.0, bearings: sweep}
  degradations: {noise_sigma: 1.5, motion_blur_s: 0.004}
  targets:
    - {class: drone, id: 1, count: 3, path: {kind: polar, bearing_half: 0.12, r_min: min_dist_m, r_max: max_dist_m, leg_s: 5.0}}

T2:
  description: "Replay: SITL square with sharp turns (yaw rate to 71 deg/s, tilt to 30 deg), 4 drones"
  suite: replay
  row: {drones: 4, cam_alt_m: 60, max_dist_m: 60, min_dist_m: 20, max_alt_diff_m: 6}
  duration_s: 24
  # One drone ahead of each leg of the square.
  camera: {motion: sitl_replay, log: c_square_land, log_start_s: 8.0, bearings: legs}
  degradations: {noise_sigma: 1.5, motion_blur_s: 0.004}
  targets:
    - {class: drone, id: 1, count: 4, path: {kind: polar, bearing_half: 0.12, r_min: min_dist_m, r_max: max_dist_m, leg_s: 5.0}}

T3:
  description: "Replay: SITL gimbal moves (yaw steps of 45 and 114 deg, yaw-locked mount through a 180 deg turn, a look at the ground) during the yaw sweeps, 6 drones"
  suite: replay
  row: {drones: 6, cam_alt_m: 60, max_dist_m: 60, min_dist_m: 20, max_alt_diff_m: 6}
  duration_s: 40
  # The log's gimbal as the mount reported it (body-relative, steps included), raised 45 deg so its
  # default -45 deg look is level. The drones' bearings from the camera's starting heading (deg) are
  # where the logged gimbal's steps and slews point the camera.
  camera:
    motion: sitl_replay
    log: b_yaw_sweep
    log_start_s: 1.0
    logged_gimbal_pitch_offset_deg: 45.0
    bearings_deg: [0.0, 12.0, 50.0, 95.0, -50.0, -95.0]
  degradations: {noise_sigma: 1.5, motion_blur_s: 0.004}
  targets:
    - {class: drone, id: 1, count: 6, path: {kind: polar, bearing_half: 0.12, r_min: min_dist_m, r_max: max_dist_m, leg_s: 5.0}}

T4:
  description: "Replay: SITL fast yaw (60-75 deg/s turns back and forth over 300 deg, hovering, then translating at 6 m/s), 4 drones in the swept sector"
  suite: replay
  row: {drones: 4, cam_alt_m: 60, max_dist_m: 60, min_dist_m: 20, max_alt_diff_m: 6}
  duration_s: 48
  # Drones spread over the swept sector, inside it by half a field of view.
  camera: {motion: sitl_replay, log: d_fast_yaw, log_start_s: 1.0, bearings: sweep}
  degradations: {noise_sigma: 1.5, motion_blur_s: 0.004}
  targets:
    - {class: drone, id: 1, count: 4, path: {kind: polar, bearing_half: 0.12, r_min: min_dist_m, r_max: max_dist_m, leg_s: 5.0}}

T5:
  description: "Replay: SITL gimbal sweep (joystick pitch -65..-20 deg and yaw -75..+76 deg, fast pans at 60 deg/s) while the vehicle turns 120 deg and back at 8 deg/s, 6 drones"
  suite: replay
  row: {drones: 6, cam_alt_m: 60, max_dist_m: 60, min_dist_m: 20, max_alt_diff_m: 6}
  duration_s: 43
  # The log's gimbal as the mount reported it (body-relative), raised 45 deg so its -45 deg look is
  # level; drones spread over the headings the camera visits (vehicle yaw plus gimbal yaw).
  camera:
    motion: sitl_replay
    log: e_gimbal_sweep
    log_start_s: 1.0
    logged_gimbal_pitch_offset_deg: 45.0
    bearings: sweep
  degradations: {noise_sigma: 1.5, motion_blur_s: 0.004}
  targets:
    - {class: drone, id: 1, count: 6, path: {kind: polar, bearing_half: 0.12, r_min: min_dist_m, r_max: max_dist_m, leg_s: 5.0}}
