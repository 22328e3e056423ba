#pragma once
/// Surface normals for downsampled clouds.
#include <kinect_mapping/types.h>

namespace kinect_mapping
{
struct NormalSettings
{
  /// Neighbours used for each normal's plane fit.
  int neighbours = 16;
  int num_threads = 2;
};

/// Copies `cloud` into a cloud with normals oriented towards `viewpoint`; points whose
/// neighbourhood gives no plane get a NaN normal and are dropped.
CloudNormal::Ptr computeNormals(const Cloud& cloud, const NormalSettings& settings,
                                const Eigen::Vector3f& viewpoint = Eigen::Vector3f::Zero());
}  // namespace kinect_mapping
