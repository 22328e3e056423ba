#pragma once
/// A pose graph over SE(3), solved by Ceres: the keyframe poses of loop closure.
#include <cstddef>
#include <string>
#include <vector>

#include <Eigen/Core>

#include <kinect_mapping/types.h>

namespace kinect_mapping
{
using Matrix6d = Eigen::Matrix<double, 6, 6>;
using Vector6d = Eigen::Matrix<double, 6, 1>;

/// What an edge measures: consecutive keyframes by the odometry, or a loop closure, which may
/// match the wrong place and so is weighed by the robust loss.
enum class EdgeKind
{
  Odometry,
  Loop
};

/// A measured relative pose between two nodes. Residual order: translation (m), then rotation
/// vector (rad), both of T_from_to^-1 * T_world_from^-1 * T_world_to.
struct PoseGraphEdge
{
  size_t from = 0;
  size_t to = 0;
  Isometry T_from_to = Isometry::Identity();
  Matrix6d information = Matrix6d::Identity();
  EdgeKind kind = EdgeKind::Odometry;
};

/// Information matrix of independent errors of the given standard deviations (m, rad).
Matrix6d informationFromSigmas(double translation_sigma, double rotation_sigma);

struct PoseGraphSettings
{
  int max_iterations = 30;
  /// Converged once an accepted step lowers the cost by less than this fraction.
  double relative_tolerance = 1e-8;
  /// Levenberg-Marquardt damping of the first step (the inverse of Ceres' initial trust region).
  double initial_lambda = 1e-4;
  /// Huber loss of loop edges: beyond this whitened residual norm (sigmas of the edge's
  /// information) a loop edge pulls with a constant force instead of a growing one, so that one
  /// wrong match cannot bend the graph. 0: plain least squares on every edge.
  double loop_huber_scale = 3.0;
  /// Solver threads (at least 1).
  int threads = 1;
};

struct PoseGraphResult
{
  bool converged = false;
  /// Why nothing was optimized or the solver stopped early (empty when it converged).
  std::string reason;
  int iterations = 0;
  /// Sum of squared, information-weighted residuals before and after (without the robust loss).
  double initial_cost = 0.0;
  double final_cost = 0.0;
  double time_ms = 0.0;
};

class PoseGraph
{
public:
  /// Adds a node at `T_world_node` and returns its index; the first node is fixed. A non-finite
  /// pose adds nothing, returns -1 and says why in `error`.
  long addNode(const Isometry& T_world_node, std::string* error = nullptr);
  /// Adds a measurement between two existing, distinct nodes. An unknown or culled node, a
  /// non-finite transform or an information matrix that is not finite, symmetric and positive
  /// definite adds nothing and returns false with the reason in `error`.
  bool addEdge(size_t from, size_t to, const Isometry& T_from_to, const Matrix6d& information,
               std::string* error = nullptr);
  /// The same, for an edge of the given kind (the one above adds odometry edges).
  bool addEdge(size_t from, size_t to, const Isometry& T_from_to, const Matrix6d& information, EdgeKind kind,
               std::string* error = nullptr);
  /// Fixed nodes keep their pose (the first node is fixed from the start: the gauge).
  bool setFixed(size_t node, bool fixed);
  /// Takes `node` out of the optimization, so that the graph stops growing with keyframes that
  /// add no place: its edges are composed through the neighbour of its strongest edge (its
  /// anchor) into edges from the anchor to its other neighbours, each fused with an edge already
  /// between the two (a loop edge as soon as a loop edge went into it), and its pose follows the
  /// anchor's from then on. A fixed node, a culled one or
  /// one without edges is refused with the reason in `error`.
  bool cull(size_t node, std::string* error = nullptr);
  bool culled(size_t node) const { return anchor_[node] >= 0; }
  /// Nodes not culled: the ones the optimization moves (or holds, when fixed).
  size_t activeSize() const { return poses_.size() - culled_count_; }

  /// Minimizes the weighted residuals of all edges (loop edges through the robust loss) over the
  /// free nodes' poses, in place.
  PoseGraphResult optimize(const PoseGraphSettings& settings = PoseGraphSettings());

  size_t size() const { return poses_.size(); }
  const Isometry& pose(size_t node) const { return poses_[node]; }
  const std::vector<Isometry>& poses() const { return poses_; }
  const std::vector<PoseGraphEdge>& edges() const { return edges_; }
  bool fixed(size_t node) const { return fixed_[node]; }
  /// The residual of `edge` at the current poses.
  Vector6d residual(const PoseGraphEdge& edge) const;
  /// Sum of squared, information-weighted residuals at the current poses.
  double cost() const;
  void clear();

private:
  std::vector<Isometry> poses_;
  std::vector<bool> fixed_;
  std::vector<PoseGraphEdge> edges_;
  // A culled node's anchor (an active node) and its pose relative to it; -1: active.
  std::vector<long> anchor_;
  std::vector<Isometry> T_anchor_node_;
  size_t culled_count_ = 0;
  void placeCulledNodes();
};
}  // namespace kinect_mapping
