#pragma once
// The voxel index shared by the voxel grid and the map, packed into one 64-bit key.
#include <cmath>
#include <cstdint>

#include <Eigen/Core>

namespace kinect_mapping
{
// 21 bits per axis: +-10 km at 1 cm leaves room for any indoor scene.
inline uint64_t voxelKey(const Eigen::Vector3f& p, float inv_leaf)
{
  const auto axis = [inv_leaf](float v) {
    return static_cast<uint64_t>(static_cast<int64_t>(std::floor(v * inv_leaf)) + (1 << 20)) & 0x1FFFFF;
  };
  return (axis(p.x()) << 42) | (axis(p.y()) << 21) | axis(p.z());
}
}  // namespace kinect_mapping
