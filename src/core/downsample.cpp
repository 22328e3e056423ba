#include <kinect_mapping/downsample.h>

#include <cstdint>
#include <vector>

#include "voxel_key.h"

namespace kinect_mapping
{
namespace
{
template <typename PointT>
typename pcl::PointCloud<PointT>::Ptr downsampleImpl(const pcl::PointCloud<PointT>& cloud,
                                                     const DownsampleSettings& settings)
{
  auto out = std::make_shared<pcl::PointCloud<PointT>>();
  out->header = cloud.header;
  const float leaf = static_cast<float>(settings.leaf_size);
  if (!(leaf > 0.0f)) return out;
  const float inv_leaf = 1.0f / leaf;
  const float min_sq = settings.min_range * settings.min_range;
  const float max_sq = settings.max_range * settings.max_range;

  // Open addressing over a power-of-two table: one pass, no rehashing, voxels in first-seen order.
  struct Accumulator
  {
    Eigen::Vector3f position = Eigen::Vector3f::Zero();
    Eigen::Vector3f color = Eigen::Vector3f::Zero();
    Eigen::Vector3f normal = Eigen::Vector3f::Zero();
    int count = 0;
  };
  constexpr uint64_t kEmpty = ~uint64_t(0);
  size_t capacity = 1024;
  while (capacity < 2 * cloud.size()) capacity <<= 1;
  const int shift = 64 - __builtin_ctzll(capacity);
  std::vector<uint64_t> keys(capacity, kEmpty);
  std::vector<uint32_t> slots(capacity);
  std::vector<Accumulator> voxels;
  voxels.reserve(cloud.size() / 4 + 16);
  for (const PointT& point : cloud.points)
  {
    const auto p = point.getVector3fMap();
    if (!p.allFinite()) continue;
    const float sq = p.squaredNorm();
    if (sq < min_sq || sq > max_sq) continue;
    const uint64_t key = voxelKey(p, inv_leaf);
    size_t h = (key * 0x9E3779B97F4A7C15ull) >> shift;
    while (keys[h] != kEmpty && keys[h] != key) h = (h + 1) & (capacity - 1);
    if (keys[h] == kEmpty)
    {
      keys[h] = key;
      slots[h] = static_cast<uint32_t>(voxels.size());
      voxels.emplace_back();
    }
    Accumulator& voxel = voxels[slots[h]];
    voxel.position += p;
    voxel.color += Eigen::Vector3f(point.r, point.g, point.b);
    if constexpr (std::is_same<PointT, PointNormal>::value)
    {
      const Eigen::Vector3f n = point.getNormalVector3fMap();
      if (n.allFinite()) voxel.normal += n;
    }
    ++voxel.count;
  }

  out->reserve(voxels.size());
  for (const Accumulator& voxel : voxels)
  {
    if (voxel.count < settings.min_points_per_voxel) continue;
    PointT q;
    q.getVector3fMap() = voxel.position / voxel.count;
    const Eigen::Vector3f color = voxel.color / voxel.count;
    q.r = static_cast<uint8_t>(color.x() + 0.5f);
    q.g = static_cast<uint8_t>(color.y() + 0.5f);
    q.b = static_cast<uint8_t>(color.z() + 0.5f);
    q.a = 255;
    if constexpr (std::is_same<PointT, PointNormal>::value)
    {
      // A voxel whose points had no normal between them has no surface to register against.
      const float norm = voxel.normal.norm();
      if (!(norm > 1e-6f)) continue;
      q.getNormalVector3fMap() = voxel.normal / norm;
      q.curvature = 0.0f;
    }
    out->push_back(q);
  }
  out->is_dense = true;
  return out;
}
}  // namespace

Cloud::Ptr downsample(const Cloud& cloud, const DownsampleSettings& settings)
{
  return downsampleImpl(cloud, settings);
}

CloudNormal::Ptr downsample(const CloudNormal& cloud, const DownsampleSettings& settings)
{
  return downsampleImpl(cloud, settings);
}
}  // namespace kinect_mapping
