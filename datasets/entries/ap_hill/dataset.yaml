name: ap_hill
format: carmen
description: Simulated outdoor village of 60 x 40 m, three laser robots exploring from three corners, one CARMEN log each
citation: "Simulated by this package (scenario ap_hill), in the spirit of the RADISH Fort AP Hill experiment used by Saeedi, Trentini, Li, 'A Hybrid Approach for Multiple-robot SLAM with Particle Filtering'."
robots: 3
simulate: scenario.yaml       # the raw files below are generated, not downloaded
seed: 1
protocol:
  # CARMEN logs carry no robot detections; the converter derives them from
  # TRUEPOS and laser line of sight with the simulator's detector settings.
  # The scans show the other robot's body (radius 0.3 m), hence the clearance.
  detections: {max_range: 8.0, range_sigma: 0.1, bearing_sigma: 0.0175, heading_sigma: 0.0524, clearance: 0.6}
files:                        # relative to the generated raw folder
  - path: robot1.log
  - path: robot2.log
  - path: robot3.log
