# Motion-capture lab, about 8 x 6 m, in the spirit of the VICON lab of
# Saeedi, Trentini and Li: outer walls, furniture along the walls, a
# divider in the middle and six pole landmarks (ids 1-6) on the floor.
# Coordinates in metres, in the Vicon (world) frame; origin at the south-west corner.
name: vicon_lab
bounds: [-0.2, -0.2, 8.2, 6.2]
walls:
  - {points: [[0, 0], [8, 0], [8, 6], [0, 6], [0, 0]], thickness: 0.1}
  - {points: [[4.0, 2.3], [4.0, 3.7]], thickness: 0.08}      # divider
  - {points: [[0.0, 2.2], [0.9, 2.2]], thickness: 0.06}      # bench against the west wall
boxes:
  - {center: [2.0, 4.65], size: [1.6, 0.8]}                  # table
  - {center: [6.1, 5.6], size: [1.8, 0.7]}                   # desk against the north wall
  - {center: [7.75, 2.2], size: [0.4, 1.6]}                  # shelf against the east wall
  - {center: [4.8, 0.35], size: [1.0, 0.6]}                  # cabinet against the south wall
  - {center: [5.9, 3.1], size: [0.7, 0.7], yaw_deg: 30}      # crate
  - {center: [2.3, 1.9], size: [0.6, 0.5], yaw_deg: -15}     # chair
circles:                                                      # poles, 5 cm radius
  - {center: [0.4, 1.6], radius: 0.05, landmark: 1}
  - {center: [2.7, 2.4], radius: 0.05, landmark: 2}
  - {center: [3.1, 4.6], radius: 0.05, landmark: 3}
  - {center: [4.6, 5.6], radius: 0.05, landmark: 4}
  - {center: [5.6, 2.2], radius: 0.05, landmark: 5}
  - {center: [6.6, 1.3], radius: 0.05, landmark: 6}
