"""Multi-robot SLAM with an unscented Kalman filter (Dong, Lee, Han,
"Multi-robot SLAM based on Enhanced UKF") and its EKF twin.

Entry points: `multi_robot.run_slam` (either filter, known or unknown
initial poses; returns poses with covariances) and the methods
`ukf` and `ekf` (the adapter `method.py`, `MethodResult`). Modules,
from the bottom up:

- `models`: motion and range-bearing models with their Jacobians;
- `unscented`: sigma points, the unscented transform and its statistical
  linearisation; `linearize`: that or the Jacobian, per filter;
- `ukf_slam`, `ekf_slam`: each filter's block steps (predict a pose,
  initialise a landmark, linearise an observation);
- `joint_gaussian`, `filter_steps`: applying a step to the joint state;
- `slam_filter`: one filter over robots and landmarks;
- `association`: nearest neighbour with a Mahalanobis gate;
- `encounters`, `relative_pose`, `integration`: the merge at an encounter
  (eq. 4-6) and the newcomer's map in the common frame;
- `events`, `params`, `multi_robot`: inputs, settings, orchestration;
  the adapter `method`, the result.

What is the paper's, and what is reformulated
---------------------------------------------
As the paper: the augmented state of robot poses, landmarks, motion and
measurement noise (eq. 1-2), with the noise entering the models through
the sigma points (not added to the covariance); a prediction per robot; a
landmark seen by several robots at once updates the map robot by robot,
sigma points redrawn from the updated covariance before each update;
unknown initial poses: the common map starts with robot 1, the others map
alone until they meet a robot already in it; range and both bearings
(eq. 4-5) form the compound vector of eq. 6 whose unscented transform
gives the relative pose and its covariance; the newcomer's pose and map
are transformed into the common frame, its duplicate landmarks ignored,
later encounters ignored.

Reformulated, same result: a step draws sigma points over the states it
touches and the noise that enters it (pose + motion noise: 11 points; pose +
landmark + measurement noise: 15), not over the whole state (2n + 1 points,
O(n^3) per step). Every other state enters that step linearly (identity),
so its cross-covariances follow from the statistical linearisation
A = P_ya P_aa^+ of the sigma points (`unscented`). This is exactly the
full augmented UKF computed with a block-ordered square root of the
covariance (touched block first; any square root is a valid choice) and
its scaling chosen so that the points spread as far as they do over the
touched dimension n_a: alpha_full^2 = alpha^2 (n_a + kappa) / (n + kappa),
beta_full = beta - alpha^2 + alpha_full^2 (the points along the untouched
directions leave f at f(mean) and only move weight to the centre). With
the full dimension's own scaling they would spread sqrt(n) standard
deviations, ~7 for MRCLAM, far outside where the models are smooth.
Predictions of different robots commute exactly, so a robot is advanced
through all its odometry intervals up to the next measurement in one call.

Beyond the paper (which does not say): motion noise that grows with time,
distance and turn (`models`); outlier and association gates; the merge's
per-block linearisation of the newcomer's map (`integration`), which
drops the second-order coupling between blocks; the option to fuse
duplicates (`duplicates: fuse`) or to use a measured relative heading
(`encounter_heading: measured`); symmetrised updates with a periodic
semi-definite check that clips round-off negative eigenvalues and stops
with `FilterError` on a real loss of definiteness or a non-finite number.
"""
