# Keypoints and descriptors of one frame, computed once per frame by the Features nodelet.
# header.stamp and header.frame_id equal those of the cloud they were computed from.
std_msgs/Header header
string keypoint_type        # narf | iss | uniform
string descriptor_type      # fpfh | pfh | narf
uint32 descriptor_size      # floats per descriptor
float32[] keypoints         # x, y, z per keypoint, in header.frame_id (m)
float32[] descriptors       # descriptor_size floats per keypoint, same order as keypoints
