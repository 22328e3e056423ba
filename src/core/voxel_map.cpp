#include <kinect_mapping/voxel_map.h>

#include "voxel_key.h"

namespace kinect_mapping
{
VoxelMap::VoxelMap(const VoxelMapSettings& settings)
  : settings_(settings), inv_leaf_(1.0f / static_cast<float>(settings.leaf_size))
{
}

void VoxelMap::add(const Eigen::Vector3f& p, const Eigen::Vector3f& color)
{
  Voxel& voxel = voxels_[voxelKey(p, inv_leaf_)];
  voxel.position_sum += p;
  voxel.color_sum += color;
  ++voxel.hits;
}

template <typename PointT>
void VoxelMap::insert(const pcl::PointCloud<PointT>& cloud, const Isometry& T_map_camera)
{
  const Eigen::Matrix3f R = T_map_camera.linear().cast<float>();
  const Eigen::Vector3f t = T_map_camera.translation().cast<float>();
  for (const auto& point : cloud.points)
  {
    const Eigen::Vector3f p = point.getVector3fMap();
    if (!p.allFinite()) continue;
    add(R * p + t, Eigen::Vector3f(point.r, point.g, point.b));
  }
}

template void VoxelMap::insert(const Cloud&, const Isometry&);
template void VoxelMap::insert(const CloudNormal&, const Isometry&);

Cloud::Ptr VoxelMap::toCloud() const
{
  auto cloud = std::make_shared<Cloud>();
  cloud->reserve(voxels_.size());
  for (const auto& entry : voxels_)
  {
    const Voxel& voxel = entry.second;
    const float inv = 1.0f / voxel.hits;
    Point p;
    p.getVector3fMap() = voxel.position_sum * inv;
    const Eigen::Vector3f c = voxel.color_sum * inv;
    p.r = static_cast<uint8_t>(c.x() + 0.5f);
    p.g = static_cast<uint8_t>(c.y() + 0.5f);
    p.b = static_cast<uint8_t>(c.z() + 0.5f);
    p.a = 255;
    cloud->push_back(p);
  }
  cloud->is_dense = true;
  return cloud;
}

size_t VoxelMap::bytes() const
{
  // Each node holds the key, the voxel and a next pointer; the table adds one bucket pointer.
  const size_t node = sizeof(uint64_t) + sizeof(Voxel) + sizeof(void*);
  return voxels_.size() * node + voxels_.bucket_count() * sizeof(void*);
}
}  // namespace kinect_mapping
