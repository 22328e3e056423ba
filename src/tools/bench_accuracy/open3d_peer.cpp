#include "open3d_peer.h"

#ifdef KINECT_MAPPING_HAVE_OPEN3D
#include <memory>

#include <open3d/pipelines/registration/Registration.h>
#include <open3d/pipelines/registration/TransformationEstimation.h>

#include <kinect_mapping/depth_to_cloud.h>
#include <kinect_mapping/downsample.h>
#include <kinect_mapping/icp.h>
#include <kinect_mapping/normals.h>

#include "../bench_common.h"
#include "../bench_open3d.h"
#endif

namespace kinect_mapping
{
namespace bench
{
namespace accuracy
{
#ifdef KINECT_MAPPING_HAVE_OPEN3D
namespace
{
// Each frame registered onto the previous one from the previous motion, on the clouds the pipeline
// prepares (image-grid normals, 1 cm voxels), with our ICP's correspondence distance and iteration cap.
struct Open3dOdometry
{
  std::shared_ptr<open3d::geometry::PointCloud> previous;
  Isometry motion = Isometry::Identity();
  Trajectory poses;
  double milliseconds = 0.0;

  void frame(const RenderedFrame& rendered, const CameraIntrinsics& intrinsics, double stamp)
  {
    namespace reg = open3d::pipelines::registration;
    const DepthImageView view{reinterpret_cast<const uint8_t*>(rendered.depth_mm.data()), rendered.width,
                              rendered.height, 2 * rendered.width, DepthEncoding::Millimetres16};
    const auto start = Clock::now();
    std::string error;
    const Cloud::Ptr organized = depthToCloud(view, intrinsics, DepthToCloudSettings(), nullptr, &error);
    if (!organized) return;
    const auto current = toOpen3d(*downsampleWithNormals(*organized, OrganizedNormalSettings(), DownsampleSettings()));
    if (!previous)
      poses.push_back({stamp, Isometry::Identity()});
    else
    {
      const IcpSettings icp;
      const reg::RegistrationResult result =
          reg::RegistrationICP(*current, *previous, icp.max_correspondence_distance, motion.matrix(),
                               reg::TransformationEstimationPointToPlane(),
                               reg::ICPConvergenceCriteria(1e-6, 1e-6, icp.max_iterations));
      motion = toIsometry(result.transformation_);
      poses.push_back({stamp, poses.back().pose * motion});
    }
    previous = current;
    milliseconds += millisecondsSince(start);
  }
};
}  // namespace

std::vector<PeerOdometry> open3dPeers()
{
  const auto odometry = std::make_shared<Open3dOdometry>();
  return {{"Open3D RegistrationICP point-to-plane",
           [odometry](const RenderedFrame& frame, const CameraIntrinsics& intrinsics, double stamp) {
             odometry->frame(frame, intrinsics, stamp);
           },
           [odometry] { return odometry->poses; }, [odometry] { return odometry->milliseconds; }}};
}
#else
std::vector<PeerOdometry> open3dPeers() { return {}; }
#endif
}  // namespace accuracy
}  // namespace bench
}  // namespace kinect_mapping
