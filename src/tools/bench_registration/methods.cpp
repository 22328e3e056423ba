#include "methods.h"

#include <pcl/common/io.h>
#include <pcl/registration/gicp.h>
#include <pcl/registration/icp.h>

#ifdef KINECT_MAPPING_HAVE_OPEN3D
#include <open3d/pipelines/registration/Registration.h>
#include <open3d/pipelines/registration/TransformationEstimation.h>

#include "../bench_open3d.h"
#endif

#include <kinect_mapping/icp.h>

#include "convergence.h"

namespace kinect_mapping
{
namespace bench
{
namespace registration
{
int g_max_iterations = 20;

namespace
{
IcpSettings ourSettings(const PairSet& set, IcpVariant variant)
{
  IcpSettings s;
  s.variant = variant;
  s.max_iterations = g_max_iterations;
  s.max_correspondence_distance = set.max_correspondence_distance;
  s.translation_tolerance = kTranslationTolerance;
  s.rotation_tolerance_rad = kRotationTolerance;
  s.target_plane_radius = set.target_plane_radius;
  return s;
}

Outcome runOurs(const PairSet& set, const PreparedPair& prepared, IcpVariant variant, bool all_source_points)
{
  IcpSettings settings = ourSettings(set, variant);
  if (all_source_points) settings.max_source_points = 0;
  const auto start = Clock::now();
  // The target's search structures are part of the registration, as they are for the peers.
  const IcpTarget target(prepared.pair->target, settings);
  Outcome out;
  out.prepare_ms = millisecondsSince(start);
  const RegistrationResult result = alignIcp(target, *prepared.pair->source, prepared.pair->init, settings);
  out.ms = millisecondsSince(start);
  out.T = result.T_target_source;
  out.reported_converged = result.converged;
  return out;
}

template <class Registration, class CloudPtr>
Outcome runPcl(Registration& registration, const CloudPtr& target, const CloudPtr& source, const Isometry& init)
{
  typename Registration::PointCloudSource aligned;
  const auto start = Clock::now();
  registration.setInputTarget(target);
  registration.setInputSource(source);
  registration.align(aligned, init.matrix().cast<float>());
  Outcome out;
  out.ms = millisecondsSince(start);
  const Eigen::Matrix4d M = registration.getFinalTransformation().template cast<double>();
  out.T.linear() = Eigen::Quaterniond(Eigen::Matrix3d(M.topLeftCorner<3, 3>())).normalized().toRotationMatrix();
  out.T.translation() = M.topRightCorner<3, 1>();
  out.reported_converged = registration.hasConverged();
  return out;
}

Outcome runPclIcp(const PairSet& set, const PreparedPair& p)
{
  pcl::IterativeClosestPoint<pcl::PointXYZ, pcl::PointXYZ> icp;
  icp.setMaxCorrespondenceDistance(set.max_correspondence_distance);
  icp.setMaximumIterations(g_max_iterations);
  // PCL compares the squared translation of an update, and the cosine of its rotation.
  icp.setTransformationEpsilon(kTranslationTolerance * kTranslationTolerance);
  icp.setTransformationRotationEpsilon(std::cos(kRotationTolerance));
  return runPcl(icp, p.target_xyz, p.source_xyz, p.pair->init);
}

Outcome runPclIcpNormals(const PairSet& set, const PreparedPair& p)
{
  pcl::IterativeClosestPointWithNormals<pcl::PointNormal, pcl::PointNormal> icp;
  icp.setMaxCorrespondenceDistance(set.max_correspondence_distance);
  icp.setMaximumIterations(g_max_iterations);
  icp.setTransformationEpsilon(kTranslationTolerance * kTranslationTolerance);
  icp.setTransformationRotationEpsilon(std::cos(kRotationTolerance));
  return runPcl(icp, p.target_normals, p.source_normals, p.pair->init);
}

Outcome runPclGicp(const PairSet& set, const PreparedPair& p)
{
  pcl::GeneralizedIterativeClosestPoint<pcl::PointXYZ, pcl::PointXYZ> gicp;
  gicp.setMaxCorrespondenceDistance(set.max_correspondence_distance);
  gicp.setMaximumIterations(g_max_iterations);
  // GICP compares the update's translation and rotation-matrix entries themselves.
  gicp.setTransformationEpsilon(kTranslationTolerance);
  gicp.setRotationEpsilon(kRotationTolerance);
  return runPcl(gicp, p.target_xyz, p.source_xyz, p.pair->init);
}

#ifdef KINECT_MAPPING_HAVE_OPEN3D
Outcome runOpen3d(const PairSet& set, const PreparedPair& p)
{
  namespace reg = open3d::pipelines::registration;
  // Open3D stops on the relative change of fitness and RMSE rather than on the update's size;
  // its defaults (1e-6) are as strict as ours.
  const reg::ICPConvergenceCriteria criteria(1e-6, 1e-6, g_max_iterations);
  const auto start = Clock::now();
  const reg::RegistrationResult result =
      reg::RegistrationICP(*p.source_o3d, *p.target_o3d, set.max_correspondence_distance, p.pair->init.matrix(),
                           reg::TransformationEstimationPointToPlane(), criteria);
  Outcome out;
  out.ms = millisecondsSince(start);
  const Eigen::Matrix4d M = result.transformation_;
  out.T.linear() = Eigen::Quaterniond(Eigen::Matrix3d(M.topLeftCorner<3, 3>())).normalized().toRotationMatrix();
  out.T.translation() = M.topRightCorner<3, 1>();
  out.reported_converged = result.fitness_ > 0.0;
  return out;
}
#endif

}  // namespace

std::vector<Method> methods()
{
  std::vector<Method> all = {
      {"ours point_to_plane", true,
       [](const PairSet& s, const PreparedPair& p) { return runOurs(s, p, IcpVariant::PointToPlane, false); }},
      {"ours generalized", true,
       [](const PairSet& s, const PreparedPair& p) { return runOurs(s, p, IcpVariant::Generalized, false); }},
      // Ours thins the source to 6000 points by default; this row shows what that buys.
      {"ours point_to_plane, all source points", true,
       [](const PairSet& s, const PreparedPair& p) { return runOurs(s, p, IcpVariant::PointToPlane, true); }},
      {"pcl::IterativeClosestPoint", false, runPclIcp},
      {"pcl::IterativeClosestPointWithNormals", false, runPclIcpNormals},
      {"pcl::GeneralizedIterativeClosestPoint", false, runPclGicp},
  };
#ifdef KINECT_MAPPING_HAVE_OPEN3D
  all.push_back({"Open3D RegistrationICP point-to-plane", false, runOpen3d});
#endif
  return all;
}

PreparedPair prepareForMethods(const Pair& pair)
{
  PreparedPair p;
  p.pair = &pair;
  p.target_xyz.reset(new pcl::PointCloud<pcl::PointXYZ>);
  p.source_xyz.reset(new pcl::PointCloud<pcl::PointXYZ>);
  p.target_normals.reset(new pcl::PointCloud<pcl::PointNormal>);
  p.source_normals.reset(new pcl::PointCloud<pcl::PointNormal>);
  pcl::copyPointCloud(*pair.target, *p.target_xyz);
  pcl::copyPointCloud(*pair.source, *p.source_xyz);
  pcl::copyPointCloud(*pair.target, *p.target_normals);
  pcl::copyPointCloud(*pair.source, *p.source_normals);
#ifdef KINECT_MAPPING_HAVE_OPEN3D
  p.target_o3d = toOpen3d(*pair.target);
  p.source_o3d = toOpen3d(*pair.source);
#endif
  return p;
}
}  // namespace registration
}  // namespace bench
}  // namespace kinect_mapping
