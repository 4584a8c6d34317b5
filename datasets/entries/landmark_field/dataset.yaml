name: landmark_field
format: mrclam
description: Simulated open field with 25 point landmarks and two range-bearing robots that meet once part-way through (no laser)
citation: "Simulated by this package (scenario landmark_field), replicating the simulation of Dong, Lee, Han, 'Multi-robot SLAM based on Enhanced Unscented Kalman Filter'."
robots: 2
simulate: scenario.yaml       # the raw files below are generated, not downloaded
seed: 1
files:                        # relative to the generated raw folder
  - path: Barcodes.dat
  - path: Landmark_Groundtruth.dat
  - path: Robot1_Groundtruth.dat
  - path: Robot1_Measurement.dat
  - path: Robot1_Odometry.dat
  - path: Robot2_Groundtruth.dat
  - path: Robot2_Measurement.dat
  - path: Robot2_Odometry.dat
