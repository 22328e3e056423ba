#pragma once
// Fixed-radius neighbour search over a cloud hashed into cubes, shared by the features and the
// feature-based registration.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <unordered_map>
#include <vector>

#include <Eigen/Core>

namespace kinect_mapping
{
namespace grid
{
using Vectors = std::vector<Eigen::Vector3f>;

/// Packs integer cell coordinates (21 bits each, offset to be non-negative) into one key.
inline uint64_t cellKey(const Eigen::Vector3i& c)
{
  const auto axis = [](int v) { return static_cast<uint64_t>(v + (1 << 20)) & 0x1FFFFF; };
  return (axis(c.x()) << 42) | (axis(c.y()) << 21) | axis(c.z());
}

inline Eigen::Vector3i cellOf(const Eigen::Vector3f& p, float inv_cell)
{
  return Eigen::Vector3i(static_cast<int>(std::floor(p.x() * inv_cell)), static_cast<int>(std::floor(p.y() * inv_cell)),
                         static_cast<int>(std::floor(p.z() * inv_cell)));
}

/// Fixed-radius neighbour search: points hashed into cubes of the largest radius asked for (or of half
/// of it), so the 3x3x3 (5x5x5) cubes around a query hold all its neighbours. Each cube's occupied
/// neighbours are looked up once, not once per query; on a downsampled cloud this is several times
/// faster than a kd-tree. Half cubes scan a third fewer candidates but take longer to build: they pay
/// off where each point has a hundred neighbours.
class NeighbourGrid
{
public:
  NeighbourGrid(const Vectors& points, double radius, bool half_cubes = false)
    : points_(&points), inv_cell_(static_cast<float>((half_cubes ? 2.0 : 1.0) / radius)), offsets_(offsets(half_cubes))
  {
    const int n = static_cast<int>(points.size());
    point_cell_.resize(n);
    cells_.reserve(n / 4 + 16);
    std::vector<int> count;
    std::vector<Eigen::Vector3i> coords;
    for (int i = 0; i < n; ++i)
    {
      const Eigen::Vector3i c = cellOf(points[i], inv_cell_);
      const auto inserted = cells_.emplace(cellKey(c), static_cast<int>(count.size()));
      if (inserted.second)
      {
        count.push_back(0);
        coords.push_back(c);
      }
      point_cell_[i] = inserted.first->second;
      ++count[inserted.first->second];
    }
    const int cells = static_cast<int>(count.size());
    begin_.assign(cells + 1, 0);
    for (int c = 0; c < cells; ++c) begin_[c + 1] = begin_[c] + count[c];
    std::vector<int> cursor(begin_.begin(), begin_.end() - 1);
    sorted_index_.resize(n);
    sorted_points_.resize(n);
    for (int i = 0; i < n; ++i)
    {
      const int slot = cursor[point_cell_[i]]++;
      sorted_index_[slot] = i;
      sorted_points_[slot] = points[i];
    }
    adjacent_begin_.assign(cells + 1, 0);
    adjacent_.reserve(static_cast<std::size_t>(cells) * 12);
    for (int c = 0; c < cells; ++c)
    {
      adjacent_begin_[c] = static_cast<int>(adjacent_.size());
      for (const Eigen::Vector3i& offset : offsets_)
      {
        const auto it = cells_.find(cellKey(coords[c] + offset));
        if (it != cells_.end()) adjacent_.push_back(it->second);
      }
    }
    adjacent_begin_[cells] = static_cast<int>(adjacent_.size());
  }

  /// Calls f(index, squared distance) for every point within sqrt(radius_sq) (at most the grid's
  /// radius) of point `i` of the grid's own points, `i` included, in an order fixed by the cloud alone.
  template <typename F>
  void near(int i, float radius_sq, F&& f) const
  {
    scanAdjacent(point_cell_[i], (*points_)[i], radius_sq, f);
  }

  /// The same about an arbitrary position.
  template <typename F>
  void near(const Eigen::Vector3f& p, float radius_sq, F&& f) const
  {
    const Eigen::Vector3i c = cellOf(p, inv_cell_);
    const auto own = cells_.find(cellKey(c));
    if (own != cells_.end())
    {
      scanAdjacent(own->second, p, radius_sq, f);
      return;
    }
    for (const Eigen::Vector3i& offset : offsets_)
    {
      const auto it = cells_.find(cellKey(c + offset));
      if (it != cells_.end()) scan(it->second, p, radius_sq, f);
    }
  }

  /// The point nearest `p` within sqrt(radius_sq), or -1.
  int nearest(const Eigen::Vector3f& p, float radius_sq) const
  {
    int best = -1;
    float best_sq = radius_sq;
    near(p, radius_sq, [&](int j, float d) {
      if (d < best_sq || (d == best_sq && best >= 0 && j < best)) best = j, best_sq = d;
    });
    return best;
  }

private:
  /// The cubes that can hold a point within the radius of a point in cube 0.
  static std::vector<Eigen::Vector3i> offsets(bool half_cubes)
  {
    const int reach = half_cubes ? 2 : 1;
    std::vector<Eigen::Vector3i> list;
    for (int dx = -reach; dx <= reach; ++dx)
      for (int dy = -reach; dy <= reach; ++dy)
        for (int dz = -reach; dz <= reach; ++dz)
        {
          // The nearest points of two cubes `d` apart along an axis are |d| - 1 cubes apart, and the
          // radius spans `reach` cubes.
          const auto gap = [](int d) { return std::max(0, std::abs(d) - 1); };
          if (gap(dx) * gap(dx) + gap(dy) * gap(dy) + gap(dz) * gap(dz) <= reach * reach) list.emplace_back(dx, dy, dz);
        }
    return list;
  }

  template <typename F>
  void scanAdjacent(int cell, const Eigen::Vector3f& p, float radius_sq, F& f) const
  {
    for (int a = adjacent_begin_[cell]; a < adjacent_begin_[cell + 1]; ++a) scan(adjacent_[a], p, radius_sq, f);
  }

  template <typename F>
  void scan(int cell, const Eigen::Vector3f& p, float radius_sq, F& f) const
  {
    for (int s = begin_[cell]; s < begin_[cell + 1]; ++s)
    {
      const float d = (sorted_points_[s] - p).squaredNorm();
      if (d <= radius_sq) f(sorted_index_[s], d);
    }
  }

  const Vectors* points_;
  float inv_cell_;
  std::unordered_map<uint64_t, int> cells_;
  std::vector<int> point_cell_;
  std::vector<int> begin_;
  std::vector<int> sorted_index_;
  Vectors sorted_points_;
  std::vector<int> adjacent_begin_;
  std::vector<int> adjacent_;
  std::vector<Eigen::Vector3i> offsets_;
};

}  // namespace grid
}  // namespace kinect_mapping
