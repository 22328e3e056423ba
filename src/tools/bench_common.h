#pragma once
// What the benchmark tools and register_pair share: timing, pose errors, robust statistics, table
// formatting, and reading a PCD file of any of the PCL point types the data folder holds.
#include <sys/stat.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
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

/// Prints a benchmark's report on stdout and, when `out` is not empty, writes it there too; throws
/// std::runtime_error when that file cannot be written.
inline void printReport(const std::string& text, const std::string& out)
{
  std::fputs(text.c_str(), stdout);
  if (out.empty()) return;
  std::ofstream file(out);
  file << text;
  if (!file) throw std::runtime_error(out + ": cannot write");
}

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

// PCL's reader crashes on an empty file or one that is not a PCD at all (PCL 1.13), so the
// header is checked first: a regular file whose header names its fields and ends in DATA.
inline void checkPcdHeader(const std::string& path)
{
  struct stat info;
  if (::stat(path.c_str(), &info) != 0) throw std::runtime_error(path + ": cannot open for reading");
  if (!S_ISREG(info.st_mode)) throw std::runtime_error(path + ": not a regular file");
  if (info.st_size == 0) throw std::runtime_error(path + ": the file is empty");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error(path + ": cannot open for reading");
  bool fields = false;
  std::string line;
  for (int lines = 0; lines < 100 && std::getline(in, line); ++lines)
  {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream words(line);
    std::string key, value;
    words >> key >> value;
    if (key == "FIELDS") fields = !value.empty();
    if (key == "DATA")
    {
      if (!fields) break;
      if (value != "ascii" && value != "binary" && value != "binary_compressed")
        throw std::runtime_error(path + ": unknown PCD data format '" + value + "'");
      return;
    }
  }
  throw std::runtime_error(path + ": not a PCD file (no FIELDS ... DATA header)");
}

/// Any PCD with x, y, z (XYZ, XYZRGB or XYZRGBA, organized or not) as the chain's point type,
/// gray without color, with the file's VIEWPOINT as sensor origin and orientation. Throws for a
/// missing, unreadable or empty file and for a cloud without a finite point.
inline Cloud::Ptr loadPcd(const std::string& path)
{
  pcl::PCLPointCloud2 blob;
  Eigen::Vector4f origin;
  Eigen::Quaternionf orientation;
  checkPcdHeader(path);
  pcl::PCDReader reader;
  int version = 0;
  if (reader.read(path, blob, origin, orientation, version) != 0)
    throw std::runtime_error(path + ": not a readable PCD file");
  if (!hasField(blob, "x") || !hasField(blob, "y") || !hasField(blob, "z"))
    throw std::runtime_error(path + ": the cloud has no x, y, z fields");
  if (static_cast<size_t>(blob.width) * blob.height == 0) throw std::runtime_error(path + ": the cloud is empty");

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
    for (auto& p : cloud->points) p.r = p.g = p.b = 128;
  }
  cloud->sensor_origin_ = origin;
  cloud->sensor_orientation_ = orientation;
  size_t finite = 0;
  for (const auto& p : cloud->points) finite += p.getVector3fMap().allFinite() ? 1 : 0;
  if (finite == 0) throw std::runtime_error(path + ": the cloud has no finite point");
  return cloud;
}
}  // namespace bench
}  // namespace kinect_mapping
