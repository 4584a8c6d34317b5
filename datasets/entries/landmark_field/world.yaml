# The UKF paper's simulation field: 24 x 18 m of open ground with 25 point
# landmarks (ids 6-30: MRCLAM numbers robots 1-5 and landmarks from 6 on).
# Positions drawn once (uniform, at least 2 m apart, clear of the routes).
name: landmark_field
bounds: [0, 0, 24, 18]
landmarks:
  - {id: 6, xy: [1.28, 11.14]}
  - {id: 7, xy: [1.63, 3.48]}
  - {id: 8, xy: [1.71, 6.50]}
  - {id: 9, xy: [2.12, 14.50]}
  - {id: 10, xy: [3.99, 10.34]}
  - {id: 11, xy: [4.87, 1.03]}
  - {id: 12, xy: [5.51, 12.25]}
  - {id: 13, xy: [6.62, 7.45]}
  - {id: 14, xy: [7.28, 3.98]}
  - {id: 15, xy: [9.28, 5.54]}
  - {id: 16, xy: [9.70, 3.35]}
  - {id: 17, xy: [9.91, 16.61]}
  - {id: 18, xy: [10.90, 7.72]}
  - {id: 19, xy: [11.07, 13.66]}
  - {id: 20, xy: [11.17, 1.80]}
  - {id: 21, xy: [12.93, 4.41]}
  - {id: 22, xy: [13.55, 1.47]}
  - {id: 23, xy: [13.59, 11.67]}
  - {id: 24, xy: [14.21, 16.92]}
  - {id: 25, xy: [16.36, 8.49]}
  - {id: 26, xy: [16.38, 16.17]}
  - {id: 27, xy: [18.07, 6.64]}
  - {id: 28, xy: [20.49, 12.67]}
  - {id: 29, xy: [22.48, 4.26]}
  - {id: 30, xy: [22.68, 16.98]}
