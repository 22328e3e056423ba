// The pose graph over SE(3) on Ceres: a square loop whose odometry drifts is pulled back onto the
// truth by one loop edge, a wrong loop edge is kept from bending it by the robust loss; bad input
// is refused with a reason.
#include <gtest/gtest.h>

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

// A few hundred keyframes, as an hour of mapping may hold. With consistent measurements the optimum
// is the truth: every node must reach it from a start perturbed everywhere, with one thread or two.
// With drifting odometry and three loop edges the far side of the loop ends 12 m off; optimized, the
// error left is what the inconsistent measurements force, about 0.2 m.
TEST(PoseGraph, HundredsOfNodesReachTheTruth)
{
  const std::vector<Isometry> truth = squareLoop(20.0, 75);  // 300 nodes
  ASSERT_EQ(truth.size(), 300u);
  const PoseGraph consistent = driftedGraph(truth, Isometry::Identity(), 3);
  for (int threads = 1; threads <= 2; ++threads)
  {
    PoseGraph perturbed;
    for (size_t i = 0; i < truth.size(); ++i)
    {
      const double s = std::sin(0.7 * i);
      perturbed.addNode(i == 0 ? truth[0]
                               : truth[i] * pose(0.05 * s, -0.03 * s, 0.02, 3.0 * kDeg * s, -2.0 * kDeg, 1.0 * kDeg * s));
    }
    for (const PoseGraphEdge& edge : consistent.edges())
      ASSERT_TRUE(perturbed.addEdge(edge.from, edge.to, edge.T_from_to, edge.information));
    const double before = maxPositionError(perturbed.poses(), truth);
    PoseGraphSettings settings;
    settings.threads = threads;
    const PoseGraphResult result = perturbed.optimize(settings);
    const double after = maxPositionError(perturbed.poses(), truth);
    double worst_angle = 0.0;
    for (size_t i = 0; i < truth.size(); ++i)
      worst_angle = std::max(worst_angle, Eigen::AngleAxisd(truth[i].linear().transpose() * perturbed.pose(i).linear()).angle());
    std::printf("%zu nodes, %zu edges, %d threads: max error %.3f -> %.2e m, %.2e deg in %d iterations\n",
                perturbed.size(), perturbed.edges().size(), threads, before, after, worst_angle / kDeg,
                result.iterations);
    EXPECT_TRUE(result.converged) << result.reason;
    EXPECT_GT(before, 0.05);
    EXPECT_LT(after, 1e-5);
    EXPECT_LT(worst_angle, 1e-6);
  }

  PoseGraph drifted = driftedGraph(truth, pose(0.002, 0.0, 0.0, 0.2 * kDeg), 3);
  const double before = maxPositionError(drifted.poses(), truth);
  const PoseGraphResult result = drifted.optimize();
  const double after = maxPositionError(drifted.poses(), truth);
  std::printf("drifted: max error %.3f -> %.3f m\n", before, after);
  EXPECT_TRUE(result.converged) << result.reason;
  EXPECT_GT(before, 10.0);
  EXPECT_LT(after, 0.3);
}

// One wrong loop edge among correct ones: plain least squares bends the square towards it the
// more, the farther off it is; the Huber loss of loop edges lets it pull with a bounded force, about
// the same 1 m or 3 m off.
TEST(PoseGraph, TheRobustLossKeepsAWrongLoopEdgeFromBendingTheGraph)
{
  const std::vector<Isometry> truth = squareLoop(4.0, 8);
  const Matrix6d information = informationFromSigmas(0.01, 0.5 * kDeg);
  PoseGraph graph = driftedGraph(truth, pose(0.002, 0.0, 0.0, 0.2 * kDeg), 0);
  for (int k = 0; k < 2; ++k)
  {
    const size_t from = k, to = truth.size() - 1 - k;
    ASSERT_TRUE(graph.addEdge(from, to, truth[from].inverse() * truth[to], information, EdgeKind::Loop));
  }
  EXPECT_EQ(graph.edges().front().kind, EdgeKind::Odometry);
  EXPECT_EQ(graph.edges().back().kind, EdgeKind::Loop);

  // Node 8 (a corner) seen from node 24 (the opposite one) `offset` from where it is.
  const auto solve = [&](double offset, double huber_scale) {
    PoseGraph copy = graph;
    const Isometry wrong = truth[24].inverse() * truth[8] * pose(offset, 0.0, 0.0, 0.0);
    EXPECT_TRUE(copy.addEdge(24, 8, wrong, information, EdgeKind::Loop));
    PoseGraphSettings settings;
    settings.loop_huber_scale = huber_scale;
    const PoseGraphResult result = copy.optimize(settings);
    EXPECT_TRUE(result.converged) << result.reason;
    const double error = maxPositionError(copy.poses(), truth);
    std::printf("wrong edge %.0f m off, Huber scale %.1f: max position error %.3f m, the wrong edge's residual "
                "%.3f m, %d iterations, %.2f ms\n",
                offset, huber_scale, error, copy.residual(copy.edges().back()).head<3>().norm(), result.iterations,
                result.time_ms);
    return error;
  };
  const double huber_scale = PoseGraphSettings().loop_huber_scale;
  ASSERT_GT(huber_scale, 0.0);
  const double plain_1m = solve(1.0, 0.0), plain_3m = solve(3.0, 0.0);
  const double robust_1m = solve(1.0, huber_scale), robust_3m = solve(3.0, huber_scale);
  // Measured: plain 0.42 and 1.19 m, robust 0.22 and 0.27 m.
  EXPECT_GT(plain_1m, 0.3);
  EXPECT_GT(plain_3m, 2.5 * plain_1m);
  EXPECT_LT(robust_1m, 0.6 * plain_1m);
  EXPECT_LT(robust_3m, 0.25 * plain_3m);
  EXPECT_LT(robust_3m, 1.3 * robust_1m);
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

// Culling with consistent measurements: a node's composed edges say what its own said, so the
// optimum is still the truth and the culled node follows its anchor onto it.
TEST(PoseGraph, ACulledNodesEdgesLiveOnThroughItsAnchor)
{
  const std::vector<Isometry> truth = squareLoop(2.0, 4);
  PoseGraph graph = driftedGraph(truth, Isometry::Identity(), 1);
  const Matrix6d information = informationFromSigmas(0.01, 0.5 * kDeg);
  // Node 5 sees node 9 too: three edges, composed through one of them into two.
  ASSERT_TRUE(graph.addEdge(5, 9, truth[5].inverse() * truth[9], information));
  const size_t edges = graph.edges().size();
  std::string error;
  ASSERT_TRUE(graph.cull(5, &error)) << error;
  EXPECT_TRUE(graph.culled(5));
  EXPECT_EQ(graph.activeSize(), truth.size() - 1);
  EXPECT_EQ(graph.edges().size(), edges - 3 + 2);
  for (const PoseGraphEdge& edge : graph.edges()) EXPECT_TRUE(edge.from != 5 && edge.to != 5);
  for (const PoseGraphEdge& edge : graph.edges())
    EXPECT_TRUE(edge.T_from_to.isApprox(truth[edge.from].inverse() * truth[edge.to], 1e-9)) << edge.from << " -> " << edge.to;
  EXPECT_FALSE(graph.addEdge(5, 6, Isometry::Identity(), information, &error));
  EXPECT_NE(error.find("culled"), std::string::npos) << error;
  EXPECT_FALSE(graph.cull(5, &error));
  EXPECT_FALSE(graph.cull(0, &error)) << "the fixed gauge";

  // With drift: culled node 5 and then its neighbour 4 (whatever is anchored at 4 is handed on to
  // 4's anchor) end where the full graph puts them, and so does the rest.
  PoseGraph full = driftedGraph(truth, pose(0.005, 0.0, 0.0, 1.0 * kDeg), 2);
  ASSERT_TRUE(full.addEdge(5, 9, truth[5].inverse() * truth[9], information));
  PoseGraph culled = full;
  ASSERT_TRUE(culled.cull(5, &error)) << error;
  ASSERT_TRUE(culled.cull(4, &error)) << error;
  EXPECT_EQ(culled.activeSize(), truth.size() - 2);
  const PoseGraphResult full_result = full.optimize();
  const PoseGraphResult culled_result = culled.optimize();
  EXPECT_TRUE(full_result.converged) << full_result.reason;
  EXPECT_TRUE(culled_result.converged) << culled_result.reason;
  std::printf("drifted square: max error %.4f m full, %.4f m with 2 nodes culled, %.4f m apart\n",
              maxPositionError(full.poses(), truth), maxPositionError(culled.poses(), truth),
              maxPositionError(full.poses(), culled.poses()));
  EXPECT_LT(maxPositionError(full.poses(), culled.poses()), 0.02);
  EXPECT_LT(maxPositionError(culled.poses(), truth), maxPositionError(full.poses(), truth) + 0.01);
}

// An edge composed or fused from a loop edge is a loop edge (the robust loss weighs it); from
// odometry edges alone it stays an odometry edge.
TEST(PoseGraph, CullingKeepsTheKindOfTheEdgesItComposes)
{
  const Matrix6d information = informationFromSigmas(0.01, 0.5 * kDeg);
  const auto chain = [&](EdgeKind last) {
    PoseGraph graph;
    for (int i = 0; i < 4; ++i) graph.addNode(pose(i, 0, 0, 0));
    EXPECT_TRUE(graph.addEdge(0, 1, pose(1, 0, 0, 0), information));
    EXPECT_TRUE(graph.addEdge(1, 2, pose(1, 0, 0, 0), information));
    EXPECT_TRUE(graph.addEdge(2, 3, pose(1, 0, 0, 0), information, last));
    return graph;
  };
  for (EdgeKind kind : {EdgeKind::Odometry, EdgeKind::Loop})
  {
    PoseGraph graph = chain(kind);
    std::string error;
    ASSERT_TRUE(graph.cull(2, &error)) << error;
    ASSERT_EQ(graph.edges().size(), 2u);
    EXPECT_EQ(graph.edges()[0].kind, EdgeKind::Odometry) << "0 -> 1 has nothing of 2 -> 3";
    EXPECT_EQ(graph.edges()[1].kind, kind) << "composed through 2 from 1 -> 2 and 2 -> 3";
  }
  // Fused: a loop edge 1 -> 3 beside the odometry through 2.
  PoseGraph graph = chain(EdgeKind::Odometry);
  ASSERT_TRUE(graph.addEdge(1, 3, pose(2, 0, 0, 0), information, EdgeKind::Loop));
  ASSERT_TRUE(graph.cull(2));
  ASSERT_EQ(graph.edges().size(), 2u);
  EXPECT_EQ(graph.edges()[1].kind, EdgeKind::Loop);
}

// Revisits culled as they come, as loop closure does: laps around a mapped square, every revisit
// seen from the map node it revisits. The graph keeps the map nodes and the newest revisit, its
// edges stop growing after the first revisiting lap, and the map nodes end as near the truth as
// with the full graph.
TEST(PoseGraph, CullingRevisitsBoundsTheGraphAndKeepsTheSolution)
{
  const std::vector<Isometry> truth = squareLoop(4.0, 8);  // 32 map nodes
  const Isometry drift = pose(0.003, 0.0, 0.0, 0.3 * kDeg);
  const Isometry beside = pose(0.05, 0.02, 0.0, 2.0 * kDeg);  // a revisit's pose near its map node
  const Matrix6d information = informationFromSigmas(0.01, 0.5 * kDeg);
  constexpr int kLaps = 6;
  struct Run
  {
    double max_error = 0.0, optimize_ms = 0.0;
    int iterations = 0;
    size_t active = 0, edges_after_lap2 = 0, edges = 0;
    std::vector<Isometry> map_poses;
  };
  const auto run = [&](bool cull) {
    PoseGraph graph = driftedGraph(truth, drift, 0);
    Isometry previous_truth = truth.back();
    Run result;
    for (int lap = 1; lap < kLaps; ++lap)
    {
      for (size_t i = 0; i < truth.size(); ++i)
      {
        const Isometry revisit_truth = truth[i] * beside;
        const Isometry measured = previous_truth.inverse() * revisit_truth * drift;
        const size_t previous = graph.size() - 1;
        const long node = graph.addNode(graph.pose(previous) * measured);
        EXPECT_TRUE(graph.addEdge(previous, static_cast<size_t>(node), measured, information));
        if (cull && previous >= truth.size())
        {
          EXPECT_TRUE(graph.cull(previous));
        }
        EXPECT_TRUE(graph.addEdge(i, static_cast<size_t>(node), beside, information));
        const PoseGraphResult optimized = graph.optimize();
        result.optimize_ms += optimized.time_ms;
        result.iterations += optimized.iterations;
        previous_truth = revisit_truth;
      }
      if (lap == 1) result.edges_after_lap2 = graph.edges().size();
    }
    result.active = graph.activeSize();
    result.edges = graph.edges().size();
    result.map_poses.assign(graph.poses().begin(), graph.poses().begin() + static_cast<long>(truth.size()));
    result.max_error = maxPositionError(result.map_poses, truth);
    return result;
  };
  const Run culled = run(true);
  const Run full = run(false);
  std::printf("%d laps of %zu: culled %zu active nodes, %zu edges (%zu after the first revisiting lap), %.0f ms of "
              "optimization (%d iterations), max error %.4f m; full graph %zu nodes, %zu edges, %.0f ms (%d iterations), "
              "max error %.4f m; map nodes %.4f m apart\n",
              kLaps, truth.size(), culled.active, culled.edges, culled.edges_after_lap2, culled.optimize_ms,
              culled.iterations, culled.max_error, full.active, full.edges, full.optimize_ms, full.iterations, full.max_error,
              maxPositionError(culled.map_poses, full.map_poses));
  EXPECT_EQ(culled.active, truth.size() + 1);
  EXPECT_EQ(full.active, truth.size() * kLaps);
  // Measured: 55 edges after the first revisiting lap, 58 from the second on (to the tenth).
  EXPECT_LE(culled.edges, culled.edges_after_lap2 * 11 / 10);
  EXPECT_LT(culled.max_error, 0.05);
  // The fused edges count every lap's measurements as independent, which they are not quite: the
  // map nodes settle a few centimetres from where the full graph puts them, no farther from the
  // truth (measured at 10 laps: 3.7 against 3.2 cm, 4.6 cm apart).
  EXPECT_LT(culled.max_error, full.max_error + 0.01);
}

int main(int argc, char** argv)
{
  testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}
