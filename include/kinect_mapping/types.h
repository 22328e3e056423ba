#pragma once
/// Point and cloud types shared by the core, the nodelets and the tools.
#include <memory>

#include <Eigen/Geometry>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

namespace kinect_mapping
{
/// A camera point: position in the camera's optical frame (m) and color.
using Point = pcl::PointXYZRGB;
/// A point with its surface normal, as registration consumes it.
using PointNormal = pcl::PointXYZRGBNormal;

using Cloud = pcl::PointCloud<Point>;
using CloudNormal = pcl::PointCloud<PointNormal>;

/// Rigid transforms are double precision everywhere; clouds stay float.
using Isometry = Eigen::Isometry3d;

/// The nearest proper rigid transform: Isometry::inverse() assumes an orthonormal rotation, so
/// rounding left in a chain of products would otherwise grow with every inverse (a pose chained
/// over a few dozen frames turned into a 1% scaling).
inline Isometry orthonormalized(const Isometry& T)
{
  Isometry result = Isometry::Identity();
  result.linear() = Eigen::Quaterniond(T.linear()).normalized().toRotationMatrix();
  result.translation() = T.translation();
  return result;
}

/// Pinhole intrinsics of a depth camera, in pixels.
struct CameraIntrinsics
{
  int width = 640;
  int height = 480;
  double fx = 525.0;
  double fy = 525.0;
  double cx = 319.5;
  double cy = 239.5;

  bool valid() const { return width > 0 && height > 0 && fx > 0.0 && fy > 0.0; }
};
}  // namespace kinect_mapping
