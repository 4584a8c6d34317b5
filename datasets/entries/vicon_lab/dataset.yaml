name: vicon_lab
format: rosbag_vicon
description: Simulated VICON lab, two laser robots (180 deg, 5.6 m) with six pole landmarks, ground truth from motion capture
citation: "Simulated by this package (scenario vicon_lab), replicating the VICON-lab experiment of Saeedi, Trentini, Li, 'A Hybrid Approach for Multiple-robot SLAM with Particle Filtering'."
robots: 2
simulate: scenario.yaml       # the raw files below are generated, not downloaded
seed: 1
files:                        # relative to the generated raw folder
  - path: robot1.bag
  - path: robot2.bag
  - path: vicon.csv
