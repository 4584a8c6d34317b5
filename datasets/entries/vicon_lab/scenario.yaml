# Two CoroBot-like laser robots in the VICON lab (see world.yaml). They
# start in opposite corners with no knowledge of each other; each first
# explores its own half, then they meet in the north corridor (both stand
# still for 8 s, facing each other: first mutual detection at ~51 s) and
# cross into the other half. robot2 glimpses robot1 once before (~24 s).
name: vicon_lab
world: world.yaml
duration: 140
step: 0.01
grid_resolution: 0.05
laser_sees_robots: true
defaults:
  radius: 0.2
  motion: {v_max: 0.3, w_max_deg: 60, a_max: 0.4, alpha_max_deg: 120, sharp_turn_deg: 35, tolerance: 0.1}
  sensors:
    odometry: {rate: 20, a1: 0.05, a2: 0.02, a3: 0.05, a4: 0.01}
    # Hokuyo URG-04LX-like: 5.6 m, 0.5 degree resolution over 180 degrees, 10 Hz
    laser: {rate: 10, fov_deg: 180, beams: 361, range_min: 0.02, range_max: 5.6, range_sd: 0.01, dropout: 0.005}
    landmarks: {rate: 5, fov_deg: 180, range_min: 0.1, range_max: 4.0, range_sd: 0.03, bearing_sd_deg: 1.5, p_miss: 0.1}
    detector: {rate: 5, fov_deg: 120, range_min: 0.3, range_max: 3.5, range_sd: 0.05, bearing_sd_deg: 2, heading_sd_deg: 5, p_miss: 0.1}
    ground_truth: {rate: 100, xy_sd: 0.001, yaw_sd_deg: 0.1, dropout: 0.003, dropout_frames: 6}
robots:
  robot1:
    start: [0.7, 0.7, 0]
    route:
      - [3.5, 0.7]
      - [3.5, 3.1]
      - [1.8, 3.0]
      - [0.6, 3.9]
      - [0.7, 5.4]
      - [3.3, 5.5]
      - [3.6, 4.7]
      - {xy: [4.4, 4.7], wait: 8}
      - [6.6, 4.7]
      - [7.2, 3.4]
      - [6.0, 1.8]
      - [4.6, 1.3]
      - [4.6, 3.3]
      - [5.3, 4.2]
      - [4.0, 5.3]
      - [0.8, 5.4]
      - [0.55, 4.2]
  robot2:
    start: [7.3, 5.2, -90]
    route:
      - [7.2, 3.4]
      - [7.1, 0.7]
      - [5.7, 0.9]
      - [4.6, 1.6]
      - [4.6, 3.3]
      - [5.3, 4.05]
      - [6.9, 4.1]
      - {xy: [6.2, 4.05], wait: 8}
      - [3.5, 4.05]
      - [1.0, 4.0]
      - [1.1, 2.8]
      - [1.6, 1.2]
      - [3.2, 0.8]
      - [3.4, 2.9]
      - [2.0, 3.1]
