#include <kinect_mapping/pose_graph.h>

#include <algorithm>
#include <chrono>
#include <cmath>

#include <Eigen/Eigenvalues>
#include <Eigen/Sparse>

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
};

Relative relativeTo(const PoseGraphEdge& edge, size_t node)
{
  Relative relative;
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
void fuse(PoseGraphEdge* edge, const Isometry& T_from_to, const Matrix6d& information)
{
  const Matrix6d total = symmetric(edge->information + information);
  const Vector6d difference = error(edge->T_from_to, Isometry::Identity(), T_from_to);
  edge->T_from_to = retract(edge->T_from_to, total.ldlt().solve(information * difference));
  edge->information = total;
}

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
  edges_.push_back({from, to, orthonormalized(T_from_to), information});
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
    auto existing = std::find_if(edges_.begin(), edges_.end(), [&](const PoseGraphEdge& edge) {
      return (edge.from == anchor.neighbour && edge.to == other.neighbour) ||
             (edge.from == other.neighbour && edge.to == anchor.neighbour);
    });
    if (existing == edges_.end())
      edges_.push_back({anchor.neighbour, other.neighbour, T_anchor_neighbour, symmetric(covariance.inverse())});
    else if (existing->from == anchor.neighbour)
      fuse(&*existing, T_anchor_neighbour, symmetric(covariance.inverse()));
    else
    {
      const Matrix6d B = adjoint(T_anchor_neighbour);
      fuse(&*existing, orthonormalized(T_anchor_neighbour.inverse()),
           symmetric(symmetric(B * covariance * B.transpose()).inverse()));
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
  std::vector<long> variable(poses_.size(), -1);  // first column of a free node's block
  long columns = 0;
  for (size_t i = 0; i < poses_.size(); ++i)
    if (!fixed_[i] && !culled(i)) variable[i] = columns, columns += 6;
  const auto stop = [&](const std::string& reason, bool converged) {
    placeCulledNodes();
    result.reason = reason;
    result.converged = converged;
    result.final_cost = cost();
    result.time_ms = milliseconds(start);
    return result;
  };
  if (edges_.empty()) return stop("no edges", false);
  if (columns == 0) return stop("every node is fixed or culled", false);
  if (!std::isfinite(result.initial_cost)) return stop("the cost at the initial poses is not finite", false);

  double current = result.initial_cost;
  double lambda = settings.initial_lambda;
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> solver;
  bool analyzed = false;
  // Central differences: 24 residuals per edge and iteration, microseconds each, exact to the
  // solver's needs; analytic SE(3) Jacobians would save little at a few hundred keyframes.
  constexpr double kStep = 1e-6;
  for (result.iterations = 0; result.iterations < settings.max_iterations;)
  {
    if (current < 1e-20) return stop("", true);
    std::vector<Eigen::Triplet<double>> triplets;
    triplets.reserve(edges_.size() * 4 * 36);
    Eigen::VectorXd gradient = Eigen::VectorXd::Zero(columns);
    for (const PoseGraphEdge& edge : edges_)
    {
      const Vector6d e = residual(edge);
      Matrix6d J[2];
      const size_t nodes[2] = {edge.from, edge.to};
      for (int side = 0; side < 2; ++side)
      {
        if (variable[nodes[side]] < 0) continue;
        for (int k = 0; k < 6; ++k)
        {
          Vector6d delta = Vector6d::Zero();
          delta[k] = kStep;
          Isometry plus[2] = {poses_[edge.from], poses_[edge.to]};
          Isometry minus[2] = {poses_[edge.from], poses_[edge.to]};
          plus[side] = retract(plus[side], delta);
          minus[side] = retract(minus[side], -delta);
          J[side].col(k) = (error(edge.T_from_to, plus[0], plus[1]) - error(edge.T_from_to, minus[0], minus[1])) /
                           (2.0 * kStep);
        }
      }
      for (int a = 0; a < 2; ++a)
      {
        const long row = variable[nodes[a]];
        if (row < 0) continue;
        gradient.segment<6>(row) += J[a].transpose() * edge.information * e;
        for (int b = 0; b < 2; ++b)
        {
          const long column = variable[nodes[b]];
          if (column < 0) continue;
          const Matrix6d block = J[a].transpose() * edge.information * J[b];
          for (int r = 0; r < 6; ++r)
            for (int c = 0; c < 6; ++c) triplets.emplace_back(row + r, column + c, block(r, c));
        }
      }
    }
    Eigen::SparseMatrix<double> H(columns, columns);
    H.setFromTriplets(triplets.begin(), triplets.end());
    const Eigen::VectorXd diagonal = H.diagonal();

    bool accepted = false;
    while (!accepted)
    {
      Eigen::SparseMatrix<double> damped = H;
      for (long i = 0; i < columns; ++i) damped.coeffRef(i, i) += lambda * diagonal[i] + 1e-12;
      if (!analyzed)
      {
        solver.analyzePattern(damped);
        analyzed = true;
      }
      solver.factorize(damped);
      if (solver.info() == Eigen::Success)
      {
        const Eigen::VectorXd step = solver.solve(-gradient);
        std::vector<Isometry> before = poses_;
        for (size_t i = 0; i < poses_.size(); ++i)
          if (variable[i] >= 0) poses_[i] = retract(poses_[i], step.segment<6>(variable[i]));
        const double candidate = cost();
        if (std::isfinite(candidate) && candidate < current)
        {
          accepted = true;
          ++result.iterations;
          lambda = std::max(lambda / 3.0, 1e-12);
          const bool small = current - candidate < settings.relative_tolerance * current;
          current = candidate;
          if (small) return stop("", true);
          continue;
        }
        poses_.swap(before);
      }
      lambda *= 4.0;
      // No step lowers the cost any more: at the minimum, up to rounding.
      if (lambda > 1e12) return stop("", true);
    }
  }
  return stop("stopped after " + std::to_string(settings.max_iterations) + " iterations", false);
}
}  // namespace kinect_mapping
