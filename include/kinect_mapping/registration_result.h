#pragma once
/// The outcome of one registration, whichever method produced it.
#include <string>

#include <kinect_mapping/types.h>

namespace kinect_mapping
{
struct RegistrationResult
{
  /// Maps source points into the target frame: p_target = T_target_source * p_source.
  Isometry T_target_source = Isometry::Identity();
  bool converged = false;
  /// Too little geometry to constrain all six degrees of freedom (a single wall, a corridor).
  bool degenerate = false;
  int iterations = 0;
  /// Correspondences that survived rejection (ICP: within the final distance; FBR: RANSAC inliers).
  int inliers = 0;
  /// Fraction of source points (ICP) or of correspondences (FBR) that are inliers, 0..1.
  double fitness = 0.0;
  /// Root mean square distance of the inlier correspondences (m).
  double rms = 0.0;
  /// Smallest eigenvalue of the normalized 6x6 normal matrix; small means degenerate.
  double min_eigenvalue = 0.0;
  double time_ms = 0.0;
  /// Why it did not converge (empty when it did).
  std::string reason;
};
}  // namespace kinect_mapping
