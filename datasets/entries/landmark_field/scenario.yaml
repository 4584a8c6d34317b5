# The UKF paper's simulation: two robots with range-bearing sensors map
# point landmarks in an open field. Each explores its own half, out of
# sight of the other; part-way through they meet face to face in the
# middle and observe each other for a few seconds (~101-109 s), then go
# on alone.
name: landmark_field
world: world.yaml
duration: 190
step: 0.01
grid_resolution: 0.1
defaults:
  radius: 0.2
  motion: {v_max: 0.4, w_max_deg: 60, a_max: 0.3, alpha_max_deg: 90, sharp_turn_deg: 35, tolerance: 0.15}
  sensors:
    odometry: {rate: 20, a1: 0.05, a2: 0.02, a3: 0.05, a4: 0.01}
    landmarks: {rate: 5, fov_deg: 180, range_min: 0.2, range_max: 5.0, range_sd: 0.05, bearing_sd_deg: 2.0, p_miss: 0.05}
    detector: {rate: 5, fov_deg: 180, range_min: 0.2, range_max: 5.0, range_sd: 0.05, bearing_sd_deg: 2.0, measures_heading: false, p_miss: 0.05}
    ground_truth: {rate: 100, xy_sd: 0.001, yaw_sd_deg: 0.1}
robots:
  robot1:
    start: [3, 3, 0]
    route:
      - [8.5, 3]
      - [8.5, 8]
      - [3, 9]
      - [3, 15]
      - [8, 15.5]
      - [9.0, 9.2]
      - {xy: [10.0, 9.2], wait: 5}
      - [6, 6]
      - [2, 12]
      - [6, 17]
      - [8.5, 12]
  robot2:
    start: [21, 15, 180]
    route:
      - [15.5, 15]
      - [15.5, 10]
      - [21, 9]
      - [21, 3]
      - [16, 2.5]
      - [15.0, 8.8]
      - {xy: [14.0, 8.8], wait: 5}
      - [18, 12]
      - [22, 6]
      - [18, 1]
      - [15.5, 6]
