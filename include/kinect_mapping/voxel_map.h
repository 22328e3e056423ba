#pragma once
/// The global map: a voxel hash whose cells keep a running mean of position and color.
#include <cstdint>
#include <unordered_map>

#include <kinect_mapping/types.h>

namespace kinect_mapping
{
struct VoxelMapSettings
{
  /// Edge of a map voxel (m).
  double leaf_size = 0.01;
};

class VoxelMap
{
public:
  explicit VoxelMap(const VoxelMapSettings& settings);

  /// Adds `cloud` (in the camera frame) seen from `T_map_camera`; NaN points are skipped.
  template <typename PointT>
  void insert(const pcl::PointCloud<PointT>& cloud, const Isometry& T_map_camera);

  /// One point per voxel, at the mean of the points that fell into it.
  Cloud::Ptr toCloud() const;
  size_t size() const { return voxels_.size(); }
  /// Memory held by the voxels (an estimate of the hash table's footprint).
  size_t bytes() const;
  void clear() { voxels_.clear(); }
  const VoxelMapSettings& settings() const { return settings_; }

private:
  struct Voxel
  {
    Eigen::Vector3f position_sum = Eigen::Vector3f::Zero();
    Eigen::Vector3f color_sum = Eigen::Vector3f::Zero();
    uint32_t hits = 0;
  };
  void add(const Eigen::Vector3f& p, const Eigen::Vector3f& color);

  VoxelMapSettings settings_;
  float inv_leaf_;
  std::unordered_map<uint64_t, Voxel> voxels_;
};
}  // namespace kinect_mapping
