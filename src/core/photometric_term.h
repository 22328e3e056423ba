#pragma once
// The photometric term of colored ICP (Park, Zhou and Koltun, "Colored Point Cloud Registration
// Revisited", ICCV 2017): around each target point the intensity is modelled as linear on the
// point's tangent plane, with a gradient fitted once to its neighbours' intensities; a
// correspondence's residual is the source point's intensity against the target's extrapolated along
// that gradient to the source point projected onto the plane.
#include <vector>

#include <Eigen/Core>

#include <kinect_mapping/types.h>

namespace kinect_mapping
{
namespace photometric
{
/// The intensity of a point without usable color (all channels zero): it takes no part in the term.
constexpr float kNoIntensity = -1.0f;

/// (r + g + b) / 3 in [0, 1], or kNoIntensity.
inline float intensity(const PointNormal& p)
{
  const int sum = p.r + p.g + p.b;
  return sum == 0 ? kNoIntensity : static_cast<float>(sum) / (3.0f * 255.0f);
}

/// Each point's intensity gradient on its tangent plane (per metre, orthogonal to its normal): the
/// least-squares fit of its neighbours' intensity differences within `radius`, their offsets
/// projected onto the plane (Park et al., eq. 10). Zero where the point has no usable color or its
/// colored neighbours do not span the plane.
std::vector<Eigen::Vector3f> tangentGradients(const std::vector<Eigen::Vector3f>& points,
                                              const std::vector<Eigen::Vector3f>& normals,
                                              const std::vector<float>& intensities, double radius, int num_threads);

/// The residual of source point `p` (in the target frame) of intensity `source_intensity` against
/// the target's color sample at `q` with normal `nq`, intensity `target_intensity` and tangent
/// gradient `gradient`.
/// Its derivative with respect to p is `gradient` (which lies in the plane).
inline float residual(const Eigen::Vector3f& p, float source_intensity, const Eigen::Vector3f& q,
                      const Eigen::Vector3f& nq, float target_intensity, const Eigen::Vector3f& gradient)
{
  const Eigen::Vector3f offset = p - q;
  const Eigen::Vector3f on_plane = offset - nq * nq.dot(offset);
  return target_intensity + gradient.dot(on_plane) - source_intensity;
}
}  // namespace photometric
}  // namespace kinect_mapping
