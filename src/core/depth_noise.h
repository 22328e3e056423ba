#pragma once
// Kinect v1 axial depth noise, shared by the registration's weights and the local model's fusion.
#include <algorithm>

namespace kinect_mapping
{
namespace depth_noise
{
/// Standard deviation (m) of Kinect v1 axial noise at depth z (m) (Nguyen et al. 2012).
inline double sigma(double z)
{
  const double d = std::max(0.5, z) - 0.4;
  return 0.0012 + 0.0019 * d * d;
}

/// Inverse variance of that noise, 1 at 1 m.
inline double weight(double z)
{
  const double s = sigma(z), s1 = sigma(1.0);
  return (s1 * s1) / (s * s);
}
}  // namespace depth_noise
}  // namespace kinect_mapping
