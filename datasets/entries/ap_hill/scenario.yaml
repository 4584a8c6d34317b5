# Three robots with 180-degree laser scanners explore the village from
# three corners (south-west, north-east, north-centre). Their explored
# areas overlap along the streets, but encounters are rare: robot1 and
# robot2 see each other only in the last ~17 s (from ~213 s) on the main
# street; robot3 never meets anyone, so only map merging can join it.
name: ap_hill
world: world.yaml
duration: 230
step: 0.01
grid_resolution: 0.1
laser_sees_robots: true
defaults:
  radius: 0.3
  motion: {v_max: 1.0, w_max_deg: 60, a_max: 0.5, alpha_max_deg: 90, sharp_turn_deg: 35, tolerance: 0.3}
  sensors:
    odometry: {rate: 10, a1: 0.05, a2: 0.02, a3: 0.05, a4: 0.01}
    # SICK LMS-like, 1 degree steps over 180 degrees, limited to 30 m outdoors
    laser: {rate: 5, fov_deg: 180, beams: 181, range_min: 0.05, range_max: 30.0, range_sd: 0.02, dropout: 0.01}
    detector: {rate: 5, fov_deg: 180, range_min: 0.5, range_max: 8.0, range_sd: 0.1, bearing_sd_deg: 1.0, heading_sd_deg: 3.0, p_miss: 0.0}
    ground_truth: {rate: 10, xy_sd: 0.0, yaw_sd: 0.0}
robots:
  robot1:
    start: [2, 2, 0]
    route:
      - [17, 2]
      - [17, 19]
      - [2, 19]
      - [2, 39]
      - [18, 40]
      - [19.5, 22]
      - [3, 21]
      - [3, 4]
      - [16.5, 4]
      - [17, 18]
      - [34, 21]
  robot2:
    start: [58, 40, -90]
    route:
      - [58, 19.5]
      - [58, 2]
      - [36, 2]
      - [36, 18.5]
      - [58, 20]
      - [57.5, 40.5]
      - [46, 40.5]
      - [40.5, 36]
      - [40.5, 23]
  robot3:
    start: [21, 41, 0]
    route:
      - [38, 41.5]
      - [40.5, 36]
      - [40.5, 23]
      - [22, 22.5]
      - [22.5, 15]
      - [22.5, 2]
      - [34, 2]
      - [34.5, 16]
      - [22, 17]
      - [21, 40]
      - [36, 41]
