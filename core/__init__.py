"""What every other package shares and nothing else: the typed per-robot
streams and robot naming (`streams`), SE(2) algebra (`se2`), the odometry
motion model (`motion_model`) and the 2-D pose graph (`pose_graph`). It
imports none of the project's packages; every other package is layered on
it (docs/architecture.md)."""
