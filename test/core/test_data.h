#pragma once
// Where the tests find the real captures of ../shared/data, and small helpers shared by the tests.
#include <cstdlib>
#include <string>

#include <Eigen/Geometry>

namespace kinect_mapping
{
namespace test
{
inline std::string dataPath(const std::string& relative)
{
  const char* override_dir = std::getenv("KINECT_MAPPING_DATA");
  return std::string(override_dir ? override_dir : KINECT_MAPPING_DATA_DIR) + "/" + relative;
}

inline double rotationErrorDeg(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b)
{
  const Eigen::AngleAxisd delta((a.linear().transpose() * b.linear()).eval());
  return delta.angle() * 180.0 / M_PI;
}

inline double translationError(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b)
{
  return (a.translation() - b.translation()).norm();
}

/// A rigid motion from Euler angles in degrees (about x, y, z) and a translation in metres.
inline Eigen::Isometry3d motion(double rx_deg, double ry_deg, double rz_deg, double tx, double ty, double tz)
{
  const double k = M_PI / 180.0;
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = (Eigen::AngleAxisd(rz_deg * k, Eigen::Vector3d::UnitZ()) *
                Eigen::AngleAxisd(ry_deg * k, Eigen::Vector3d::UnitY()) *
                Eigen::AngleAxisd(rx_deg * k, Eigen::Vector3d::UnitX()))
                   .toRotationMatrix();
  T.translation() = Eigen::Vector3d(tx, ty, tz);
  return T;
}
}  // namespace test
}  // namespace kinect_mapping
