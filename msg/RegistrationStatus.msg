# The outcome of registering one frame against the current keyframe.
std_msgs/Header header              # stamp of the frame; frame_id is the odometry frame
string method                       # icp | fbr | fbr_icp
bool converged
bool degenerate                     # geometry too poor to constrain all six degrees of freedom
bool keyframe                       # the frame became the new keyframe
string reason                       # why it did not converge, empty otherwise
float64 fitness                     # fraction of the frame's points with an inlier correspondence
float64 rms                         # root mean square residual of the inliers (m)
uint32 inliers
uint32 iterations
float64 time_ms                     # registration time of this frame
geometry_msgs/Transform T_target_source  # the frame (source) in the keyframe (target)
