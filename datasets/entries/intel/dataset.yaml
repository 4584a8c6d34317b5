name: intel
format: carmen
description: RADISH Intel Research Lab (Seattle) laser log (corrected), split into two concurrent robots
citation: >-
  Intel Research Lab, Seattle; recorded by D. Haehnel. Obtained from Radish, the Robotics Data Set Repository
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
  - path: radish/intel-corrected.log.gz
    sha256: 71bef16e9926506cf7417995ef35ace09dbd5de067fd042a3aab85188b5480dc
    url: https://raw.githubusercontent.com/acschaefer/ple/8af88b28759f8a48b1bf33083a85f2013907c41d/data/carmen/intel-corrected.log.gz
protocol:
  # The corrected logs carry a SLAM-corrected trajectory in every pose field:
  # it is the reference, and the odometry the methods see is simulated from it.
  # 4 of the 910 logged scan stamps step back (6-digit printing)
  scan_times: repair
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
