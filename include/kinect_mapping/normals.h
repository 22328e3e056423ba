#pragma once
/// Surface normals for downsampled clouds.
#include <cstdint>
#include <vector>

#include <kinect_mapping/types.h>

namespace kinect_mapping
{
struct NormalSettings
{
  /// Neighbours within this distance shape each normal's plane fit (m); about 2.5 voxel edges of
  /// the downsampled cloud gives the 15-25 points a stable fit needs.
  double radius = 0.025;
  /// Points with fewer neighbours get no normal and are dropped.
  int min_neighbours = 5;
  /// Move each point to the mean of its neighbours, onto the fitted plane: a registration target
  /// made of noisy points pulls the estimate towards wherever it started.
  bool smooth_positions = false;
  int num_threads = 2;
};

struct OrganizedNormalSettings
{
  /// Pixels between the neighbours whose difference spans the tangent plane.
  int pixel_step = 2;
  /// Neighbours whose depth differs by more than this fraction of the point's depth lie across a
  /// depth edge and are not used.
  double max_depth_change = 0.05;
};

/// Normals of an organized cloud (a depth camera's image) from the cross product of image
/// neighbours, oriented towards the camera; NaN where the image gives no plane. About 20 times
/// cheaper than a neighbour search, so it runs on every frame before downsampling.
CloudNormal::Ptr computeOrganizedNormals(const Cloud& organized, const OrganizedNormalSettings& settings);

/// Copies `cloud` into a cloud with normals oriented towards `viewpoint`, dropping points whose
/// neighbourhood gives no plane. Neighbours are found in a voxel hash of cell `radius`, which on
/// a downsampled cloud is several times faster than a kd-tree. `source_indices`, when given,
/// receives each output point's index in `cloud` (where it was measured, with smooth_positions).
CloudNormal::Ptr computeNormals(const Cloud& cloud, const NormalSettings& settings,
                                const Eigen::Vector3f& viewpoint = Eigen::Vector3f::Zero(),
                                std::vector<uint32_t>* source_indices = nullptr);
}  // namespace kinect_mapping
