#pragma once
/// The outcome of one registration, whichever method produced it.
#include <string>

#include <kinect_mapping/types.h>

namespace kinect_mapping
{
/// What the check of a registration against the two clouds found (verification.h).
struct Verification
{
  /// The check ran; when false the other fields are unset.
  bool checked = false;
  bool verified = false;
  /// Of the source points the target's camera could see, the fraction that lie on the target.
  double overlap = 0.0;
  /// Of the points a camera could see, the fraction that lie in space it saw to be empty: the
  /// worse of the two directions; -1 when neither cloud is a view seen from its own origin.
  double free_space = 0.0;
  /// Source points comparable with the target (seen by the target's camera, not hidden behind
  /// its surface).
  int visible_points = 0;
  /// RMS distance of the overlapping source points to the target's planes (m).
  double residual = 0.0;
  /// FBR: hypotheses refined and checked, and the best other one's score over the chosen one's
  /// (0 when there was none).
  int hypotheses = 0;
  double runner_up_score = 0.0;
  /// Why it was not verified (empty when it was).
  std::string reason;
};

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
  /// The check of the result against the clouds; with verification enabled, converged implies
  /// verification.verified.
  Verification verification;
};
}  // namespace kinect_mapping
