#pragma once
// What the benchmarks that run Open3D share: the chain's clouds in Open3D's type. Include only
// under KINECT_MAPPING_HAVE_OPEN3D (CMakeLists.txt's OPEN3D_TOOLS).
#include <memory>

#include <open3d/geometry/PointCloud.h>

#include <kinect_mapping/types.h>

namespace kinect_mapping
{
namespace bench
{
/// The points and normals of `cloud`, as doubles.
inline std::shared_ptr<open3d::geometry::PointCloud> toOpen3d(const CloudNormal& cloud)
{
  auto out = std::make_shared<open3d::geometry::PointCloud>();
  out->points_.reserve(cloud.size());
  out->normals_.reserve(cloud.size());
  for (const auto& p : cloud)
  {
    out->points_.emplace_back(p.getVector3fMap().cast<double>());
    out->normals_.emplace_back(p.getNormalVector3fMap().cast<double>());
  }
  return out;
}
}  // namespace bench
}  // namespace kinect_mapping
