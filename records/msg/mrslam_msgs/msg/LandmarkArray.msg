# True landmark positions in the frame header.frame_id (normally "world"),
# with the standard deviation of each coordinate where the source gives it
# (0 otherwise). Written once per dataset on topic /world/landmarks.
std_msgs/Header header
int32[] landmark_id
float64[] x
float64[] y
float64[] sd_x
float64[] sd_y
