#pragma once
// What the benchmark tools share: timing, pose errors, robust statistics, table formatting, and
// reading a PCD file of any of the PCL point types the data folder holds.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <string>
#include <vector>

#include <pcl/PCLPointCloud2.h>
#include <pcl/common/io.h>
#include <pcl/conversions.h>
#include <pcl/io/pcd_io.h>

#include <kinect_mapping/types.h>

namespace kinect_mapping
{
namespace bench
{
using Clock = std::chrono::steady_clock;

inline double millisecondsSince(Clock::time_point start)
{
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

inline double rotationErrorDeg(const Isometry& a, const Isometry& b)
{
  return Eigen::AngleAxisd((a.linear().transpose() * b.linear()).eval()).angle() * 180.0 / M_PI;
}

inline double translationError(const Isometry& a, const Isometry& b)
{
  return (a.translation() - b.translation()).norm();
}

/// The rigid part of a 4x4 matrix, its rotation re-orthonormalized through a quaternion.
inline Isometry toIsometry(const Eigen::Matrix4d& M)
{
  Isometry T = Isometry::Identity();
  T.linear() = Eigen::Quaterniond(Eigen::Matrix3d(M.topLeftCorner<3, 3>())).normalized().toRotationMatrix();
  T.translation() = M.topRightCorner<3, 1>();
  return T;
}

/// Linear interpolation between order statistics, ignoring non-finite values; NaN when none is left.
inline double percentile(std::vector<double> values, double fraction)
{
  values.erase(std::remove_if(values.begin(), values.end(), [](double v) { return !std::isfinite(v); }), values.end());
  if (values.empty()) return std::nan("");
  std::sort(values.begin(), values.end());
  const double position = fraction * (values.size() - 1);
  const size_t below = static_cast<size_t>(std::floor(position));
  const size_t above = std::min(values.size() - 1, below + 1);
  return values[below] + (position - below) * (values[above] - values[below]);
}

inline double median(const std::vector<double>& values) { return percentile(values, 0.5); }

/// printf-style formatting of one number for a table cell; a dash for a missing value.
inline std::string format(const char* pattern, double value)
{
  if (!std::isfinite(value)) return "–";
  char text[64];
  std::snprintf(text, sizeof(text), pattern, value);
  return text;
}

inline bool hasField(const pcl::PCLPointCloud2& blob, const std::string& name)
{
  for (const auto& field : blob.fields)
    if (field.name == name) return true;
  return false;
}

/// A PCD file with or without color as the chain's point type; throws for an unreadable or empty file.
inline Cloud::Ptr loadPcd(const std::string& path)
{
  pcl::PCLPointCloud2 blob;
  if (pcl::io::loadPCDFile(path, blob) != 0) throw std::runtime_error(path + ": cannot read");
  auto cloud = std::make_shared<Cloud>();
  if (hasField(blob, "rgb"))
    pcl::fromPCLPointCloud2(blob, *cloud);
  else if (hasField(blob, "rgba"))
  {
    pcl::PointCloud<pcl::PointXYZRGBA> colored;
    pcl::fromPCLPointCloud2(blob, colored);
    pcl::copyPointCloud(colored, *cloud);
  }
  else
  {
    pcl::PointCloud<pcl::PointXYZ> plain;
    pcl::fromPCLPointCloud2(blob, plain);
    pcl::copyPointCloud(plain, *cloud);
  }
  if (cloud->empty()) throw std::runtime_error(path + ": empty cloud");
  return cloud;
}
}  // namespace bench
}  // namespace kinect_mapping
