name: loop5
format: dpslam
description: DP-SLAM raw log with genuine wheel odometry (one robot, no ground truth)
citation: >-
  A. Eliazar and R. Parr, "DP-SLAM: Fast, robust simultaneous localization
  and mapping without predetermined landmarks", IJCAI 2003; log loop5 of the
  DP-SLAM distribution (Duke University).
sources:
  - url: https://github.com/OpenSLAM-org/openslam_dpslam
robots: 1
files:
  - path: dpslam/loop5.log
    sha256: ffe71e2e63bb3cd69f6387fd24d169a93ede496cd26c98766a45433be5f236b6
    url: https://raw.githubusercontent.com/OpenSLAM-org/openslam_dpslam/6a55b243ccfec93f7e41379077949dd2e6dc11ff/loop5.log
protocol:
  # The log has no timestamps; they are synthesised at this rate.
  time_rate_hz: 5.0
  odometry:
    source: recorded
