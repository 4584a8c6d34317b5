name: fr079
format: carmen
description: RADISH University of Freiburg building 079 laser log (corrected), split into two concurrent robots
citation: >-
  University of Freiburg, building 079; recorded by C. Stachniss. Obtained from Radish, the Robotics Data Set Repository
  (A. Howard and N. Roy, radish.sourceforge.net), in the corrected form of the
  Freiburg SLAM benchmark (R. Kuemmerle et al., "On measuring the accuracy of
  SLAM algorithms", Autonomous Robots 27(4), 2009).
sources:
  - url: http://radish.sourceforge.net/
    note: original repository of the raw log
  - url: http://ais.informatik.uni-freiburg.de/slamevaluation/
    note: corrected log and reference relations
robots: 2
seed: 1
files:
  - path: radish/freiburg-079-corrected.log.gz
    sha256: 0631d30baf4b9d1d209af47da9096e876e1b4cb3d5a2d68ef9c39c5a2360a466
    url: https://raw.githubusercontent.com/acschaefer/ple/8af88b28759f8a48b1bf33083a85f2013907c41d/data/carmen/freiburg-079-corrected.log.gz
protocol:
  # The corrected logs carry a SLAM-corrected trajectory in every pose field:
  # it is the reference, and the odometry the methods see is simulated from it.
  scan_times: log
  split:
    segments: 2
    concurrent: true
  odometry:
    source: simulated
    noise: {a1: 0.05, a2: 0.05, a3: 0.05, a4: 0.05, min_trans: 0.01}
  detections:
    enabled: true
    max_range: 6.0
    range_sigma: 0.05
    bearing_sigma: 0.02
    heading_sigma: 0.05
    clearance: 0.3
