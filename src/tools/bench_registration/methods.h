#pragma once
// The registration methods compared: our ICP, PCL's ICP, ICP with normals and GICP, Open3D's
// point-to-plane ICP (when built with it); PCL's registration headers stay in the .cpp.
#include <cmath>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#ifdef KINECT_MAPPING_HAVE_OPEN3D
#include <open3d/geometry/PointCloud.h>
#endif

#include "inputs.h"

namespace kinect_mapping
{
namespace bench
{
namespace registration
{
struct Outcome
{
  Isometry T = Isometry::Identity();
  double ms = 0.0;
  // Ours: the part of `ms` spent preparing the target (plane refit, kd-tree).
  double prepare_ms = std::nan("");
  bool reported_converged = false;
};

// Every method gets the pair's clouds in its own types, converted before the clock starts.
struct PreparedPair
{
  const Pair* pair = nullptr;
  pcl::PointCloud<pcl::PointXYZ>::Ptr target_xyz, source_xyz;
  pcl::PointCloud<pcl::PointNormal>::Ptr target_normals, source_normals;
#ifdef KINECT_MAPPING_HAVE_OPEN3D
  std::shared_ptr<open3d::geometry::PointCloud> target_o3d, source_o3d;
#endif
};

struct Method
{
  std::string name;
  bool ours = false;
  std::function<Outcome(const PairSet&, const PreparedPair&)> run;
};

/// Every method, ours first.
std::vector<Method> methods();

/// `pair`'s clouds in every method's types.
PreparedPair prepareForMethods(const Pair& pair);
}  // namespace registration
}  // namespace bench
}  // namespace kinect_mapping
