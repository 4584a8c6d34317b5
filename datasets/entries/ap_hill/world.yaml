# An outdoor training village of about 60 x 40 m in the spirit of the
# RADISH Fort AP Hill experiment: two rows of buildings along a main
# east-west street, side streets between them, a perimeter fence with
# gaps, a few trees and posts. Metres, world frame, origin at the south-west.
name: ap_hill
bounds: [-3, -3, 63, 46]
walls:
  - {points: [[-1, 12], [-1, -1], [25, -1]], thickness: 0.2}          # fence, south-west
  - {points: [[33, -1], [61, -1], [61, 16]], thickness: 0.2}          # fence, south-east
  - {points: [[61, 23], [61, 44], [44, 44]], thickness: 0.2}          # fence, north-east
  - {points: [[27, 44], [-1, 44], [-1, 26]], thickness: 0.2}          # fence, north-west
  - {points: [[44, 15.5], [51, 15.5]], thickness: 0.3}                # low wall by building 3
boxes:
  - {center: [10, 10], size: [10, 8]}            # building 1
  - {center: [28, 8], size: [8, 6]}              # building 2
  - {center: [46, 10], size: [12, 8]}            # building 3
  - {center: [12, 30], size: [8, 10]}            # building 4
  - {center: [30, 28], size: [12, 8]}            # building 5
  - {center: [50, 30], size: [10, 10]}           # building 6
  - {center: [20.5, 12.0], size: [2.0, 2.5]}     # shed
  - {center: [42.5, 33], size: [3, 1.8], yaw_deg: 80}   # vehicle
circles:
  - {center: [5, 23.2], radius: 0.4}             # trees along the main street
  - {center: [15, 16.2], radius: 0.4}
  - {center: [26, 21.8], radius: 0.4}
  - {center: [44, 16.5], radius: 0.15}           # posts
  - {center: [55, 21.8], radius: 0.4}
  - {center: [22, 36.5], radius: 0.3}
