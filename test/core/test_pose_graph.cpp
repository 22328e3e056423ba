// The pose graph's Levenberg-Marquardt over SE(3): a square loop whose odometry drifts is pulled
// back onto the truth by one loop edge; bad input is refused with a reason.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <vector>

#include <kinect_mapping/pose_graph.h>

using namespace kinect_mapping;

namespace
{
constexpr double kDeg = M_PI / 180.0;

Isometry pose(double x, double y, double z, double yaw, double pitch = 0.0, double roll = 0.0)
{
  Isometry T = Isometry::Identity();
  T.linear() = (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()) *
                Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX()))
                   .toRotationMatrix();
  T.translation() = Eigen::Vector3d(x, y, z);
  return T;
}

// A square of side `side` walked anticlockwise in `per_side` steps a side, turning at the corners,
// with a little height and tilt so that all six degrees of freedom take part.
std::vector<Isometry> squareLoop(double side, int per_side)
{
  std::vector<Isometry> truth;
  const double step = side / per_side;
  for (int edge = 0; edge < 4; ++edge)
    for (int k = 0; k < per_side; ++k)
    {
      const double along = k * step;
      const double corners[4][2] = {{0, 0}, {side, 0}, {side, side}, {0, side}};
      const double directions[4][2] = {{1, 0}, {0, 1}, {-1, 0}, {0, -1}};
      const double x = corners[edge][0] + directions[edge][0] * along;
      const double y = corners[edge][1] + directions[edge][1] * along;
      const int i = static_cast<int>(truth.size());
      truth.push_back(pose(x, y, 0.1 * std::sin(0.3 * i), edge * M_PI / 2, 0.02 * std::sin(0.5 * i),
                           0.02 * std::cos(0.4 * i)));
    }
  return truth;
}

double maxPositionError(const std::vector<Isometry>& a, const std::vector<Isometry>& b)
{
  double worst = 0.0;
  for (size_t i = 0; i < a.size(); ++i) worst = std::max(worst, (a[i].translation() - b[i].translation()).norm());
  return worst;
}

// Drifting odometry edges along `truth`, the chained poses they give, and loop edges last -> first.
PoseGraph driftedGraph(const std::vector<Isometry>& truth, const Isometry& drift_per_edge, int loops)
{
  PoseGraph graph;
  const Matrix6d information = informationFromSigmas(0.01, 0.5 * kDeg);
  Isometry chained = truth.front();
  EXPECT_EQ(graph.addNode(chained), 0);
  for (size_t i = 1; i < truth.size(); ++i)
  {
    const Isometry measured = truth[i - 1].inverse() * truth[i] * drift_per_edge;
    chained = chained * measured;
    EXPECT_EQ(graph.addNode(chained), static_cast<long>(i));
    EXPECT_TRUE(graph.addEdge(i - 1, i, measured, information));
  }
  // The loop: the last nodes seen again from the first ones, measured exactly.
  for (int k = 0; k < loops; ++k)
  {
    const size_t from = k, to = truth.size() - 1 - k;
    EXPECT_TRUE(graph.addEdge(from, to, truth[from].inverse() * truth[to], information));
  }
  return graph;
}
}  // namespace

TEST(PoseGraph, LoopEdgeRemovesTheDriftOfASquare)
{
  const std::vector<Isometry> truth = squareLoop(4.0, 8);  // 32 nodes, 0.5 m apart
  // 1 degree of yaw and 5 mm forward too much per edge: the far nodes end over a metre off.
  const Isometry drift = pose(0.005, 0.0, 0.0, 1.0 * kDeg);
  PoseGraph graph = driftedGraph(truth, drift, 2);
  const Isometry first_before = graph.pose(0);
  const double before = maxPositionError(graph.poses(), truth);

  const PoseGraphResult result = graph.optimize();
  const double after = maxPositionError(graph.poses(), truth);
  std::printf("square of %zu nodes: max position error %.3f m before, %.3f m after, cost %.1f -> %.3f in %d "
              "iterations, %.2f ms\n",
              truth.size(), before, after, result.initial_cost, result.final_cost, result.iterations, result.time_ms);
  EXPECT_TRUE(result.converged) << result.reason;
  EXPECT_GT(before, 1.0);
  // The drift is spread over the loop: what is left is the inconsistency of the measurements, a
  // few centimetres where the loop's first and last nodes are closest together.
  EXPECT_LT(after, 0.1);
  EXPECT_LT(after, 0.2 * before);
  EXPECT_LT(result.final_cost, 0.05 * result.initial_cost);
  EXPECT_TRUE(graph.fixed(0));
  EXPECT_TRUE(graph.pose(0).isApprox(first_before, 1e-12));
}

// Consistent measurements: the optimum is the truth itself, reached from a perturbed start.
TEST(PoseGraph, ConsistentMeasurementsReachTheTruth)
{
  const std::vector<Isometry> truth = squareLoop(2.0, 4);
  PoseGraph graph = driftedGraph(truth, Isometry::Identity(), 1);
  for (size_t i = 1; i < graph.size(); ++i) ASSERT_TRUE(graph.pose(i).isApprox(truth[i], 1e-9));
  PoseGraph perturbed;
  for (size_t i = 0; i < truth.size(); ++i)
    perturbed.addNode(i == 0 ? truth[0] : truth[i] * pose(0.05, -0.03, 0.02, 3.0 * kDeg, -2.0 * kDeg, 1.0 * kDeg));
  for (const PoseGraphEdge& edge : graph.edges())
    ASSERT_TRUE(perturbed.addEdge(edge.from, edge.to, edge.T_from_to, edge.information));
  const PoseGraphResult result = perturbed.optimize();
  EXPECT_TRUE(result.converged) << result.reason;
  EXPECT_LT(maxPositionError(perturbed.poses(), truth), 1e-6);
  EXPECT_LT(result.final_cost, 1e-9);
}

// A few hundred keyframes, as an hour of mapping may hold: the time of one optimization.
TEST(PoseGraph, OptimizesHundredsOfNodesQuickly)
{
  const std::vector<Isometry> truth = squareLoop(20.0, 75);  // 300 nodes
  PoseGraph graph = driftedGraph(truth, pose(0.002, 0.0, 0.0, 0.2 * kDeg), 3);
  const double before = maxPositionError(graph.poses(), truth);
  const PoseGraphResult result = graph.optimize();
  const double after = maxPositionError(graph.poses(), truth);
  std::printf("%zu nodes, %zu edges: %d iterations in %.1f ms, max error %.3f -> %.3f m\n", graph.size(),
              graph.edges().size(), result.iterations, result.time_ms, before, after);
  EXPECT_TRUE(result.converged) << result.reason;
  EXPECT_LT(after, 0.3 * before);
  EXPECT_LT(result.time_ms, 5000.0);
}

TEST(PoseGraph, RejectsBadInputWithAReason)
{
  PoseGraph graph;
  std::string error;
  Isometry nan = Isometry::Identity();
  nan.translation().x() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(graph.addNode(nan, &error), -1);
  EXPECT_FALSE(error.empty());
  EXPECT_EQ(graph.size(), 0u);

  ASSERT_EQ(graph.addNode(Isometry::Identity()), 0);
  ASSERT_EQ(graph.addNode(pose(1, 0, 0, 0)), 1);
  const Matrix6d information = Matrix6d::Identity();

  error.clear();
  EXPECT_FALSE(graph.addEdge(0, 5, Isometry::Identity(), information, &error));
  EXPECT_NE(error.find("unknown node"), std::string::npos) << error;
  error.clear();
  EXPECT_FALSE(graph.addEdge(1, 1, Isometry::Identity(), information, &error));
  EXPECT_FALSE(error.empty());
  error.clear();
  EXPECT_FALSE(graph.addEdge(0, 1, nan, information, &error));
  EXPECT_NE(error.find("not finite"), std::string::npos) << error;
  error.clear();
  Matrix6d bad = information;
  bad(2, 2) = std::numeric_limits<double>::infinity();
  EXPECT_FALSE(graph.addEdge(0, 1, pose(1, 0, 0, 0), bad, &error));
  EXPECT_FALSE(error.empty());
  error.clear();
  EXPECT_FALSE(graph.addEdge(0, 1, pose(1, 0, 0, 0), Matrix6d::Zero(), &error));
  EXPECT_NE(error.find("positive definite"), std::string::npos) << error;
  EXPECT_TRUE(graph.edges().empty());

  // Nothing to optimize: a reason, and the poses untouched.
  const PoseGraphResult empty = graph.optimize();
  EXPECT_FALSE(empty.converged);
  EXPECT_FALSE(empty.reason.empty());
  EXPECT_TRUE(graph.pose(1).isApprox(pose(1, 0, 0, 0)));

  ASSERT_TRUE(graph.addEdge(0, 1, pose(1.1, 0, 0, 0), information));
  ASSERT_TRUE(graph.setFixed(1, true));
  EXPECT_FALSE(graph.setFixed(7, true));
  const PoseGraphResult fixed = graph.optimize();
  EXPECT_FALSE(fixed.converged);
  EXPECT_NE(fixed.reason.find("fixed"), std::string::npos) << fixed.reason;
}

int main(int argc, char** argv)
{
  testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}
