#include "photometric_term.h"

#include <algorithm>
#include <cmath>

#include "neighbour_grid.h"

namespace kinect_mapping
{
namespace photometric
{
namespace
{
// A plane's gradient has two unknowns; a few more neighbours than that keep one noisy color from
// deciding it.
constexpr int kMinNeighbours = 4;
// The neighbours' offsets must spread across the plane, not along a line (a cloud's edge, a thin
// strip): their smallest second moment must be at least this fraction of the radius squared. A
// uniformly filled disc gives a quarter.
constexpr double kMinSpread = 0.02;
}  // namespace

std::vector<Eigen::Vector3f> tangentGradients(const std::vector<Eigen::Vector3f>& points,
                                              const std::vector<Eigen::Vector3f>& normals,
                                              const std::vector<float>& intensities, double radius, int num_threads)
{
  std::vector<Eigen::Vector3f> gradients(points.size(), Eigen::Vector3f::Zero());
  if (points.empty() || !(radius > 0.0)) return gradients;
  const grid::NeighbourGrid neighbours(points, radius);
  const float radius_sq = static_cast<float>(radius * radius);
  const double min_moment = kMinSpread * radius * radius;
  const int n = static_cast<int>(points.size());
#pragma omp parallel for num_threads(std::max(1, num_threads)) schedule(dynamic, 256)
  for (int i = 0; i < n; ++i)
  {
    if (intensities[i] < 0.0f) continue;
    const Eigen::Vector3f& normal = normals[i];
    const Eigen::Vector3f u = normal.unitOrthogonal();
    const Eigen::Vector3f v = normal.cross(u);
    Eigen::Matrix2d A = Eigen::Matrix2d::Zero();
    Eigen::Vector2d b = Eigen::Vector2d::Zero();
    int count = 0;
    neighbours.near(i, radius_sq, [&](int j, float) {
      if (j == i || intensities[j] < 0.0f) return;
      const Eigen::Vector3f offset = points[j] - points[i];
      const Eigen::Vector2d x(u.dot(offset), v.dot(offset));
      A.noalias() += x * x.transpose();
      b += x * static_cast<double>(intensities[j] - intensities[i]);
      ++count;
    });
    if (count < kMinNeighbours) continue;
    // The smaller eigenvalue of the 2x2 moment matrix, per neighbour.
    const double half_trace = 0.5 * A.trace();
    const double smallest = half_trace - std::sqrt(std::max(0.0, half_trace * half_trace - A.determinant()));
    if (smallest < min_moment * count) continue;
    const Eigen::Vector2d g = A.ldlt().solve(b);
    if (!g.allFinite()) continue;
    gradients[i] = static_cast<float>(g.x()) * u + static_cast<float>(g.y()) * v;
  }
  return gradients;
}
}  // namespace photometric
}  // namespace kinect_mapping
