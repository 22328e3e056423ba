#pragma once
/// Camera trajectories in the TUM RGB-D format and their evaluation (ATE, RPE) as the TUM
/// benchmark scripts evaluate_ate.py and evaluate_rpe.py define them.
#include <cstddef>
#include <string>
#include <utility>
#include <vector>

#include <kinect_mapping/types.h>

namespace kinect_mapping
{
/// A camera-to-world pose at a time (s).
struct StampedPose
{
  double timestamp = 0.0;
  Isometry pose = Isometry::Identity();
};

using Trajectory = std::vector<StampedPose>;

/// Reads `timestamp tx ty tz qx qy qz qw` lines ('#' starts a comment; blank lines allowed) in
/// file order; quaternions are normalized. Throws std::runtime_error("file:line: what").
Trajectory readTumTrajectory(const std::string& path);
/// Writes the TUM format with a header comment; throws std::runtime_error("file: what").
void writeTumTrajectory(const std::string& path, const Trajectory& trajectory);

/// One matched pair: indices into the first and the second list.
using Match = std::pair<size_t, size_t>;

/// Greedy association of associate.py: every pair with |a - (b + offset)| < max_difference is
/// a candidate, the closest candidates are taken first, each stamp is used at most once.
/// Returns the matches sorted by the first index's stamp.
std::vector<Match> associateTimestamps(const std::vector<double>& first, const std::vector<double>& second,
                                       double max_difference = 0.02, double offset = 0.0);

/// Rigid transform (no scale) minimizing sum ||T * source_i - target_i||^2 (Horn / Umeyama).
/// Throws std::invalid_argument for mismatched sizes or fewer than 3 points.
Isometry alignRigid(const std::vector<Eigen::Vector3d>& source, const std::vector<Eigen::Vector3d>& target);

struct AteSettings
{
  /// Largest time difference (s) for a ground-truth / estimate match.
  double max_difference = 0.02;
  /// Added to the estimate's stamps before matching (s).
  double offset = 0.0;
};

/// Absolute trajectory error: position error of each matched pose after aligning the estimate.
struct AteResult
{
  /// (ground-truth index, estimate index) of every matched pose, in time order.
  std::vector<Match> matches;
  /// Position error per match (m), after alignment.
  std::vector<double> errors;
  /// Maps estimate positions onto the ground truth: p_gt ≈ T_gt_est * p_est.
  Isometry T_gt_est = Isometry::Identity();
  double rmse = 0.0;
  double mean = 0.0;
  double median = 0.0;
  double std_dev = 0.0;
  double min = 0.0;
  double max = 0.0;
};

/// Throws std::runtime_error when fewer than 3 poses match.
AteResult computeAte(const Trajectory& ground_truth, const Trajectory& estimate,
                     const AteSettings& settings = AteSettings());

struct RpeSettings
{
  /// Time between the two poses of a pair (s).
  double delta = 1.0;
  /// Added to the estimate's stamps before looking up ground truth (s).
  double offset = 0.0;
};

/// Relative pose error over a fixed time delta, from every estimate pose i to the estimate
/// pose j whose stamp is closest to t_i + delta:
///   E = (Q_i^-1 Q_j)^-1 (P_i^-1 P_j),  Q ground truth, P estimate;
/// translation error ||trans(E)||, rotation error angle(E). Like evaluate_rpe.py, pairs whose j is
/// the last estimate pose are skipped, and a pair is dropped when the ground truth closest to
/// either stamp is more than twice the median ground-truth period away.
struct RpeResult
{
  /// (i, j) estimate indices of the evaluated pairs.
  std::vector<Match> pairs;
  std::vector<double> translation_errors;  ///< m
  std::vector<double> rotation_errors;     ///< rad
  double translation_rmse = 0.0;
  double translation_mean = 0.0;
  double translation_median = 0.0;
  double translation_max = 0.0;
  double rotation_rmse_deg = 0.0;
  double rotation_mean_deg = 0.0;
  double rotation_median_deg = 0.0;
  double rotation_max_deg = 0.0;
};

/// Throws std::runtime_error when fewer than 2 pairs can be evaluated (e.g. trajectories shorter
/// than delta or no overlap in time).
RpeResult computeRpe(const Trajectory& ground_truth, const Trajectory& estimate,
                     const RpeSettings& settings = RpeSettings());

/// Rotation angle of a transform (rad), in [0, pi].
double rotationAngle(const Isometry& transform);
}  // namespace kinect_mapping
