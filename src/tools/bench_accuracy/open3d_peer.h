#pragma once
// Open3D's point-to-plane ICP as a frame-to-frame odometry, the peer row on the simulated loop.
#include <vector>

#include "simulated.h"

namespace kinect_mapping
{
namespace bench
{
namespace accuracy
{
/// The peer when the tool is built with Open3D (KINECT_MAPPING_HAVE_OPEN3D); none otherwise.
std::vector<PeerOdometry> open3dPeers();
}  // namespace accuracy
}  // namespace bench
}  // namespace kinect_mapping
