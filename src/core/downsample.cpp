#include <kinect_mapping/downsample.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <utility>
#include <vector>

namespace kinect_mapping
{
namespace
{
// 21 bits per axis: +-10 km at 1 cm leaves room for any indoor scene.
uint64_t voxelKey(const Eigen::Vector3f& p, float inv_leaf)
{
  const auto axis = [inv_leaf](float v) {
    return static_cast<uint64_t>(static_cast<int64_t>(std::floor(v * inv_leaf)) + (1 << 20)) & 0x1FFFFF;
  };
  return (axis(p.x()) << 42) | (axis(p.y()) << 21) | axis(p.z());
}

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

  // Sorting (key, index) pairs beats a hash map here: one linear pass afterwards, no rehashing.
  std::vector<std::pair<uint64_t, uint32_t>> keyed;
  keyed.reserve(cloud.size());
  for (uint32_t i = 0; i < cloud.size(); ++i)
  {
    const auto p = cloud.points[i].getVector3fMap();
    if (!p.allFinite()) continue;
    const float sq = p.squaredNorm();
    if (sq < min_sq || sq > max_sq) continue;
    keyed.emplace_back(voxelKey(p, inv_leaf), i);
  }
  std::sort(keyed.begin(), keyed.end());

  out->reserve(keyed.size() / 4 + 1);
  for (size_t begin = 0; begin < keyed.size();)
  {
    size_t end = begin + 1;
    while (end < keyed.size() && keyed[end].first == keyed[begin].first) ++end;
    const int count = static_cast<int>(end - begin);
    if (count >= settings.min_points_per_voxel)
    {
      Eigen::Vector3f position = Eigen::Vector3f::Zero();
      Eigen::Vector3f color = Eigen::Vector3f::Zero();
      Eigen::Vector3f normal = Eigen::Vector3f::Zero();
      for (size_t k = begin; k < end; ++k)
      {
        const PointT& p = cloud.points[keyed[k].second];
        position += p.getVector3fMap();
        color += Eigen::Vector3f(p.r, p.g, p.b);
        if constexpr (std::is_same<PointT, PointNormal>::value) normal += p.getNormalVector3fMap();
      }
      PointT q;
      q.getVector3fMap() = position / count;
      color /= count;
      q.r = static_cast<uint8_t>(color.x() + 0.5f);
      q.g = static_cast<uint8_t>(color.y() + 0.5f);
      q.b = static_cast<uint8_t>(color.z() + 0.5f);
      q.a = 255;
      if constexpr (std::is_same<PointT, PointNormal>::value)
      {
        const float norm = normal.norm();
        if (!(norm > 1e-6f))
        {
          begin = end;
          continue;
        }
        q.getNormalVector3fMap() = normal / norm;
        q.curvature = 0.0f;
      }
      out->push_back(q);
    }
    begin = end;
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
