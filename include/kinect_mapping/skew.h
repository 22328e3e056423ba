#pragma once
/// The cross-product matrix, shared by ICP's Jacobians and the pose graph's adjoint.
#include <Eigen/Core>

namespace kinect_mapping
{
/// [v]x: skew(v) * w == v.cross(w).
inline Eigen::Matrix3d skew(const Eigen::Vector3d& v)
{
  Eigen::Matrix3d m;
  m << 0.0, -v.z(), v.y(), v.z(), 0.0, -v.x(), -v.y(), v.x(), 0.0;
  return m;
}
}  // namespace kinect_mapping
