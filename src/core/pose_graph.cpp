#include <kinect_mapping/pose_graph.h>

#include <algorithm>
#include <chrono>
#include <cmath>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include <kinect_mapping/skew.h>

namespace kinect_mapping
{
namespace
{
// Rotation vector of R (axis times angle); exact near the identity, where loop edges live.
Eigen::Vector3d logRotation(const Eigen::Matrix3d& R)
{
  Eigen::Quaterniond q(R);
  q.normalize();
  if (q.w() < 0.0) q.coeffs() = -q.coeffs();
  const double n = q.vec().norm();
  if (n < 1e-12) return 2.0 * q.vec();
  return q.vec() * (2.0 * std::atan2(n, q.w()) / n);
}

// T * [exp(rotation), translation]: the right perturbation the solver steps along.
Isometry retract(const Isometry& T, const Vector6d& delta)
{
  Isometry step = Isometry::Identity();
  const double angle = delta.tail<3>().norm();
  if (angle > 0.0) step.linear() = Eigen::AngleAxisd(angle, delta.tail<3>() / angle).toRotationMatrix();
  step.translation() = delta.head<3>();
  return orthonormalized(T * step);
}

Vector6d error(const Isometry& T_from_to, const Isometry& T_world_from, const Isometry& T_world_to)
{
  const Isometry E = T_from_to.inverse() * T_world_from.inverse() * T_world_to;
  Vector6d e;
  e.head<3>() = E.translation();
  e.tail<3>() = logRotation(E.linear());
  return e;
}

bool finite(const Isometry& T) { return T.matrix().allFinite(); }

// T * exp(x) = exp(adjoint(T) * x) * T, for x = (translation, rotation) as the residuals order it.
Matrix6d adjoint(const Isometry& T)
{
  Matrix6d A = Matrix6d::Zero();
  A.topLeftCorner<3, 3>() = T.linear();
  A.topRightCorner<3, 3>() = skew(T.translation()) * T.linear();
  A.bottomRightCorner<3, 3>() = T.linear();
  return A;
}

Matrix6d symmetric(const Matrix6d& m) { return 0.5 * (m + m.transpose()); }

// A measurement of a culled node from one of its neighbours: T_neighbour_node and the covariance
// of its error, in the node's frame (as an edge neighbour -> node has it).
struct Relative
{
  size_t neighbour = 0;
  Isometry T_neighbour_node = Isometry::Identity();
  Matrix6d covariance = Matrix6d::Identity();
  EdgeKind kind = EdgeKind::Odometry;
};

Relative relativeTo(const PoseGraphEdge& edge, size_t node)
{
  Relative relative;
  relative.kind = edge.kind;
  const Matrix6d covariance = symmetric(edge.information.inverse());
  if (edge.to == node)
  {
    relative.neighbour = edge.from;
    relative.T_neighbour_node = edge.T_from_to;
    relative.covariance = covariance;
  }
  else
  {
    // Inverted, the error moves into the other end's frame.
    const Matrix6d A = adjoint(edge.T_from_to);
    relative.neighbour = edge.to;
    relative.T_neighbour_node = orthonormalized(edge.T_from_to.inverse());
    relative.covariance = symmetric(A * covariance * A.transpose());
  }
  return relative;
}

double logDeterminant(const Matrix6d& spd)
{
  const Eigen::LLT<Matrix6d> llt(spd);
  return 2.0 * llt.matrixL().toDenseMatrix().diagonal().array().log().sum();
}

// Two measurements of the same relative pose as one: the information-weighted mean (linearized at
// the first) and the summed information.
void fuse(PoseGraphEdge* edge, const Isometry& T_from_to, const Matrix6d& information, EdgeKind kind)
{
  if (kind == EdgeKind::Loop) edge->kind = EdgeKind::Loop;
  const Matrix6d total = symmetric(edge->information + information);
  const Vector6d difference = error(edge->T_from_to, Isometry::Identity(), T_from_to);
  edge->T_from_to = retract(edge->T_from_to, total.ldlt().solve(information * difference));
  edge->information = total;
}

// A node's pose as Ceres' parameter blocks: position, and rotation as an Eigen quaternion
// (x, y, z, w) on its manifold.
struct Node
{
  double position[3];
  double rotation[4];
};

// The residual of PoseGraph::residual, whitened by the information's square root: its squared
// norm is the edge's term of PoseGraph::cost.
struct RelativePoseError
{
  Eigen::Vector3d t_from_to;
  Eigen::Quaterniond q_to_from;  // the measured rotation, inverted
  Matrix6d sqrt_information;  // upper triangular

  template <typename T>
  bool operator()(const T* p_from, const T* q_from, const T* p_to, const T* q_to, T* residual) const
  {
    const Eigen::Map<const Eigen::Matrix<T, 3, 1>> position_from(p_from), position_to(p_to);
    const Eigen::Map<const Eigen::Quaternion<T>> rotation_from(q_from), rotation_to(q_to);
    const Eigen::Quaternion<T> measured_inverse = q_to_from.template cast<T>();
    // E = T_from_to^-1 * T_world_from^-1 * T_world_to
    const Eigen::Quaternion<T> inverse_from = rotation_from.conjugate();
    const Eigen::Matrix<T, 3, 1> t_relative = inverse_from * (position_to - position_from);
    const Eigen::Quaternion<T> q_relative = inverse_from * rotation_to;
    Eigen::Matrix<T, 6, 1> e;
    e.template head<3>() = measured_inverse * (t_relative - t_from_to.template cast<T>());
    const Eigen::Quaternion<T> q_error = measured_inverse * q_relative;
    const T wxyz[4] = {q_error.w(), q_error.x(), q_error.y(), q_error.z()};
    T rotation_vector[3];
    ceres::QuaternionToAngleAxis(wxyz, rotation_vector);
    e.template tail<3>() = Eigen::Map<const Eigen::Matrix<T, 3, 1>>(rotation_vector);
    Eigen::Map<Eigen::Matrix<T, 6, 1>> whitened(residual);
    whitened = sqrt_information.template cast<T>() * e;
    return true;
  }

  static ceres::CostFunction* create(const PoseGraphEdge& edge)
  {
    RelativePoseError* error = new RelativePoseError;
    error->t_from_to = edge.T_from_to.translation();
    error->q_to_from = Eigen::Quaterniond(edge.T_from_to.linear()).normalized().conjugate();
    // information = L L^T, so |L^T e|^2 = e^T information e.
    error->sqrt_information = Eigen::LLT<Matrix6d>(edge.information).matrixU();
    return new ceres::AutoDiffCostFunction<RelativePoseError, 6, 3, 4, 3, 4>(error);
  }
};

double milliseconds(std::chrono::steady_clock::time_point since)
{
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - since).count();
}
}  // namespace

Matrix6d informationFromSigmas(double translation_sigma, double rotation_sigma)
{
  Vector6d diagonal;
  diagonal.head<3>().setConstant(1.0 / (translation_sigma * translation_sigma));
  diagonal.tail<3>().setConstant(1.0 / (rotation_sigma * rotation_sigma));
  return diagonal.asDiagonal();
}

long PoseGraph::addNode(const Isometry& T_world_node, std::string* error)
{
  if (!finite(T_world_node))
  {
    if (error) *error = "node pose is not finite";
    return -1;
  }
  poses_.push_back(orthonormalized(T_world_node));
  fixed_.push_back(poses_.size() == 1);
  anchor_.push_back(-1);
  T_anchor_node_.push_back(Isometry::Identity());
  return static_cast<long>(poses_.size()) - 1;
}

bool PoseGraph::addEdge(size_t from, size_t to, const Isometry& T_from_to, const Matrix6d& information,
                        std::string* error)
{
  return addEdge(from, to, T_from_to, information, EdgeKind::Odometry, error);
}

bool PoseGraph::addEdge(size_t from, size_t to, const Isometry& T_from_to, const Matrix6d& information,
                        EdgeKind kind, std::string* error)
{
  const auto fail = [error](const std::string& reason) {
    if (error) *error = reason;
    return false;
  };
  if (from >= poses_.size() || to >= poses_.size())
    return fail("edge " + std::to_string(from) + " -> " + std::to_string(to) + " names an unknown node (" +
                std::to_string(poses_.size()) + " nodes)");
  if (from == to) return fail("edge " + std::to_string(from) + " -> " + std::to_string(to) + " is a self-loop");
  if (culled(from) || culled(to))
    return fail("edge " + std::to_string(from) + " -> " + std::to_string(to) + " names a culled node");
  if (!finite(T_from_to)) return fail("edge transform is not finite");
  if (!information.allFinite()) return fail("edge information is not finite");
  if (!information.isApprox(information.transpose(), 1e-9)) return fail("edge information is not symmetric");
  const Eigen::SelfAdjointEigenSolver<Matrix6d> eigen(information, Eigen::EigenvaluesOnly);
  if (!(eigen.eigenvalues().minCoeff() > 0.0)) return fail("edge information is not positive definite");
  edges_.push_back({from, to, orthonormalized(T_from_to), information, kind});
  return true;
}

bool PoseGraph::setFixed(size_t node, bool fixed)
{
  if (node >= poses_.size()) return false;
  fixed_[node] = fixed;
  return true;
}

bool PoseGraph::cull(size_t node, std::string* error)
{
  const auto fail = [error](const std::string& reason) {
    if (error) *error = reason;
    return false;
  };
  if (node >= poses_.size())
    return fail("node " + std::to_string(node) + " does not exist (" + std::to_string(poses_.size()) + " nodes)");
  if (culled(node)) return fail("node " + std::to_string(node) + " is culled already");
  if (fixed_[node]) return fail("node " + std::to_string(node) + " is fixed");
  std::vector<Relative> relatives;
  for (const PoseGraphEdge& edge : edges_)
    if (edge.from == node || edge.to == node) relatives.push_back(relativeTo(edge, node));
  if (relatives.empty()) return fail("node " + std::to_string(node) + " has no edges");

  // The strongest measurement ties the node to its anchor; the others become measurements of
  // their neighbours from the anchor, through the node, their errors added.
  const auto strongest = std::min_element(relatives.begin(), relatives.end(), [](const Relative& a, const Relative& b) {
    return logDeterminant(a.covariance) < logDeterminant(b.covariance);
  });
  const Relative anchor = *strongest;
  for (const Relative& other : relatives)
  {
    if (other.neighbour == anchor.neighbour) continue;
    const Isometry T_neighbour_node = other.T_neighbour_node;
    const Matrix6d A = adjoint(T_neighbour_node);
    const Isometry T_anchor_neighbour = orthonormalized(anchor.T_neighbour_node * T_neighbour_node.inverse());
    const Matrix6d covariance = symmetric(A * (anchor.covariance + other.covariance) * A.transpose());
    const EdgeKind kind =
        anchor.kind == EdgeKind::Loop || other.kind == EdgeKind::Loop ? EdgeKind::Loop : EdgeKind::Odometry;
    auto existing = std::find_if(edges_.begin(), edges_.end(), [&](const PoseGraphEdge& edge) {
      return (edge.from == anchor.neighbour && edge.to == other.neighbour) ||
             (edge.from == other.neighbour && edge.to == anchor.neighbour);
    });
    if (existing == edges_.end())
      edges_.push_back({anchor.neighbour, other.neighbour, T_anchor_neighbour, symmetric(covariance.inverse()), kind});
    else if (existing->from == anchor.neighbour)
      fuse(&*existing, T_anchor_neighbour, symmetric(covariance.inverse()), kind);
    else
    {
      const Matrix6d B = adjoint(T_anchor_neighbour);
      fuse(&*existing, orthonormalized(T_anchor_neighbour.inverse()),
           symmetric(symmetric(B * covariance * B.transpose()).inverse()), kind);
    }
  }
  edges_.erase(std::remove_if(edges_.begin(), edges_.end(),
                              [node](const PoseGraphEdge& edge) { return edge.from == node || edge.to == node; }),
               edges_.end());

  const size_t to = anchor.neighbour;
  anchor_[node] = static_cast<long>(to);
  T_anchor_node_[node] = orthonormalized(poses_[to].inverse() * poses_[node]);
  for (size_t i = 0; i < poses_.size(); ++i)
  {
    if (anchor_[i] != static_cast<long>(node)) continue;
    anchor_[i] = static_cast<long>(to);
    T_anchor_node_[i] = orthonormalized(T_anchor_node_[node] * T_anchor_node_[i]);
  }
  ++culled_count_;
  return true;
}

void PoseGraph::placeCulledNodes()
{
  for (size_t i = 0; i < poses_.size(); ++i)
    if (anchor_[i] >= 0) poses_[i] = orthonormalized(poses_[static_cast<size_t>(anchor_[i])] * T_anchor_node_[i]);
}

Vector6d PoseGraph::residual(const PoseGraphEdge& edge) const
{
  return error(edge.T_from_to, poses_[edge.from], poses_[edge.to]);
}

double PoseGraph::cost() const
{
  double total = 0.0;
  for (const PoseGraphEdge& edge : edges_)
  {
    const Vector6d e = residual(edge);
    total += e.dot(edge.information * e);
  }
  return total;
}

void PoseGraph::clear()
{
  poses_.clear();
  fixed_.clear();
  edges_.clear();
  anchor_.clear();
  T_anchor_node_.clear();
  culled_count_ = 0;
}

PoseGraphResult PoseGraph::optimize(const PoseGraphSettings& settings)
{
  const auto start = std::chrono::steady_clock::now();
  PoseGraphResult result;
  result.initial_cost = result.final_cost = cost();
  size_t free_nodes = 0;
  for (size_t i = 0; i < poses_.size(); ++i)
    if (!fixed_[i] && !culled(i)) ++free_nodes;
  const auto stop = [&](const std::string& reason, bool converged) {
    placeCulledNodes();
    result.reason = reason;
    result.converged = converged;
    result.final_cost = cost();
    result.time_ms = milliseconds(start);
    return result;
  };
  if (edges_.empty()) return stop("no edges", false);
  if (free_nodes == 0) return stop("every node is fixed or culled", false);
  if (!std::isfinite(result.initial_cost)) return stop("the cost at the initial poses is not finite", false);
  if (settings.max_iterations < 1) return stop("max_iterations is below 1", false);
  if (!(settings.loop_huber_scale >= 0.0)) return stop("loop_huber_scale is negative", false);
  if (!(settings.initial_lambda > 0.0)) return stop("initial_lambda is not positive", false);

  std::vector<Node> nodes(poses_.size());
  for (size_t i = 0; i < poses_.size(); ++i)
  {
    Eigen::Map<Eigen::Vector3d>(nodes[i].position) = poses_[i].translation();
    Eigen::Map<Eigen::Quaterniond>(nodes[i].rotation) = Eigen::Quaterniond(poses_[i].linear()).normalized();
  }
  ceres::Problem problem;
  // The problem owns both and deletes each once, however many blocks share it.
  ceres::Manifold* quaternion = new ceres::EigenQuaternionManifold;
  const bool loops = std::any_of(edges_.begin(), edges_.end(),
                                 [](const PoseGraphEdge& edge) { return edge.kind == EdgeKind::Loop; });
  ceres::LossFunction* loop_loss =
      loops && settings.loop_huber_scale > 0.0 ? new ceres::HuberLoss(settings.loop_huber_scale) : nullptr;
  for (const PoseGraphEdge& edge : edges_)
  {
    Node& from = nodes[edge.from];
    Node& to = nodes[edge.to];
    problem.AddResidualBlock(RelativePoseError::create(edge), edge.kind == EdgeKind::Loop ? loop_loss : nullptr,
                             from.position, from.rotation, to.position, to.rotation);
  }
  for (size_t i = 0; i < poses_.size(); ++i)
  {
    if (!problem.HasParameterBlock(nodes[i].rotation)) continue;
    problem.SetManifold(nodes[i].rotation, quaternion);
    if (fixed_[i])
    {
      problem.SetParameterBlockConstant(nodes[i].position);
      problem.SetParameterBlockConstant(nodes[i].rotation);
    }
  }

  ceres::Solver::Options options;
  // Eigen's sparse Cholesky: as quick as CHOLMOD's at a few hundred nodes, without its BLAS.
  options.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
  options.sparse_linear_algebra_library_type = ceres::EIGEN_SPARSE;
  options.trust_region_strategy_type = ceres::LEVENBERG_MARQUARDT;
  options.max_num_iterations = settings.max_iterations;
  options.function_tolerance = settings.relative_tolerance;
  options.initial_trust_region_radius = 1.0 / settings.initial_lambda;
  options.num_threads = std::max(settings.threads, 1);
  options.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);

  result.iterations = summary.num_successful_steps + summary.num_unsuccessful_steps;
  if (summary.termination_type == ceres::FAILURE || summary.termination_type == ceres::USER_FAILURE ||
      !summary.IsSolutionUsable())
    return stop("the solver failed: " + summary.message, false);
  for (size_t i = 0; i < poses_.size(); ++i)
  {
    if (fixed_[i] || culled(i)) continue;
    Isometry T = Isometry::Identity();
    T.linear() = Eigen::Map<const Eigen::Quaterniond>(nodes[i].rotation).normalized().toRotationMatrix();
    T.translation() = Eigen::Map<const Eigen::Vector3d>(nodes[i].position);
    poses_[i] = orthonormalized(T);
  }
  if (summary.termination_type == ceres::CONVERGENCE) return stop("", true);
  return stop("stopped after " + std::to_string(result.iterations) + " iterations: " + summary.message, false);
}
}  // namespace kinect_mapping
