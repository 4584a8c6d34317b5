# One range-bearing observation of a landmark with a known id, measured by
# the robot named in header.frame_id (<robot>/base_link). The bearing is
# counter-clockwise from the robot's x axis, in radians.
std_msgs/Header header
int32 landmark_id
float64 range
float64 bearing
