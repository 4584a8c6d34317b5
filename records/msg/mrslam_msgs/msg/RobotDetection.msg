# An observation of another robot, measured by the robot named in
# header.frame_id (<robot>/base_link). observed_robot is "robotK" and
# observed_index is K. relative_heading is the observed robot's heading
# minus the observer's, wrapped to [-pi, pi); NaN when the sensor does not
# measure it (e.g. MRCLAM's camera sees only a barcode).
std_msgs/Header header
string observed_robot
int32 observed_index
float64 range
float64 bearing
float64 relative_heading
