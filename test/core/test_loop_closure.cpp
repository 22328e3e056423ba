// Loop closure on rendered Kinect keyframes around the simulated room's loop, with exact ground
// truth: odometry with injected drift is corrected once the camera is back where it started, and a
// keyframe of another place is refused by the verification.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include <kinect_mapping/depth_to_cloud.h>
#include <kinect_mapping/downsample.h>
#include <kinect_mapping/keyframe_mapper.h>
#include <kinect_mapping/loop_closure.h>
#include <kinect_mapping/sim/simulated_scene.h>
#include <kinect_mapping/trajectory.h>

using namespace kinect_mapping;

namespace
{
constexpr double kDeg = M_PI / 180.0;
// 26 keyframes 1.25 s apart: the 25th is back at the first one's pose (the path's period is 30 s).
constexpr int kKeyframes = 26;
constexpr double kSpacing = 1.25;

struct Keyframes
{
  std::vector<CloudNormal::ConstPtr> clouds;
  Trajectory truth;
};

// Rendered once for all tests: the frames cost most of the test's time.
const Keyframes& keyframes()
{
  static const Keyframes rendered = [] {
    Keyframes result;
    const SimulatedScene scene = makeIndoorRoom(1);
    const SimulatedCameraSettings camera;
    for (int k = 0; k < kKeyframes; ++k)
    {
      const double t = k * kSpacing;
      const Isometry T_world_camera = scriptedCameraPose(t);
      const RenderedFrame frame = renderFrame(scene, T_world_camera, camera, static_cast<unsigned>(k));
      const DepthImageView depth{reinterpret_cast<const uint8_t*>(frame.depth_mm.data()), frame.width, frame.height,
                                 2 * frame.width};
      std::string error;
      const Cloud::Ptr organized = depthToCloud(depth, camera.intrinsics, DepthToCloudSettings(), nullptr, &error);
      EXPECT_TRUE(organized) << error;
      result.clouds.push_back(downsampleWithNormals(*organized, OrganizedNormalSettings(), DownsampleSettings()));
      result.truth.push_back({t, T_world_camera});
    }
    return result;
  }();
  return rendered;
}

// Odometry whose every keyframe step turns 0.6 deg too far about the camera's vertical and goes
// 1 cm too far sideways: about 15 deg and 25 cm off by the time the loop closes.
Trajectory driftingOdometry(const Trajectory& truth)
{
  Isometry drift = Isometry::Identity();
  drift.linear() = Eigen::AngleAxisd(0.6 * kDeg, Eigen::Vector3d::UnitY()).toRotationMatrix();
  drift.translation() = Eigen::Vector3d(0.01, 0.0, 0.0);
  Trajectory odometry = {{truth[0].timestamp, Isometry::Identity()}};
  for (size_t i = 1; i < truth.size(); ++i)
    odometry.push_back({truth[i].timestamp, orthonormalized(odometry.back().pose * truth[i - 1].pose.inverse() *
                                                            truth[i].pose * drift)});
  return odometry;
}

Trajectory poses(const LoopClosure& loop_closure)
{
  Trajectory trajectory;
  for (size_t i = 0; i < loop_closure.size(); ++i)
    trajectory.push_back({loop_closure.stamp(i), loop_closure.T_map_camera(i)});
  return trajectory;
}
}  // namespace

TEST(LoopClosure, ClosesTheSimulatedLoopAndLowersTheAte)
{
  const Keyframes& input = keyframes();
  const Trajectory odometry = driftingOdometry(input.truth);
  LoopClosure loop_closure{LoopClosureSettings()};
  size_t loops = 0;
  double check_ms = 0.0, optimize_ms = 0.0;
  int checks = 0;
  for (int k = 0; k < kKeyframes; ++k)
  {
    const LoopClosureUpdate update = loop_closure.addKeyframe(input.clouds[k], odometry[k].pose, odometry[k].timestamp);
    ASSERT_TRUE(update.added) << update.reason;
    for (const LoopCheck& check : update.checks)
    {
      std::printf("keyframe %zu vs %zu: %s (FBR %d inliers, ICP fitness %.2f, rms %.4f m, correction %.3f m "
                  "%.1f deg, %.0f ms)\n",
                  check.query, check.candidate, check.accepted ? "loop" : check.reason.c_str(), check.fbr.inliers,
                  check.icp.fitness, check.icp.rms, check.correction, check.correction_deg, check.time_ms);
      check_ms += check.time_ms;
      ++checks;
    }
    loops += update.loops_closed;
    optimize_ms += update.optimize_ms;
    if (update.loops_closed > 0)
    {
      EXPECT_TRUE(update.optimization.converged) << update.optimization.reason;
    }
  }
  const double before = computeAte(input.truth, odometry).rmse;
  const double after = computeAte(input.truth, poses(loop_closure)).rmse;
  std::printf("%zu loops from %d checks (%.0f ms each), %.1f ms optimizing: ATE %.4f m -> %.4f m\n", loops, checks,
              checks ? check_ms / checks : 0.0, optimize_ms, before, after);
  EXPECT_GE(loops, 1u);
  EXPECT_EQ(loop_closure.loops().size(), loops);
  EXPECT_GT(before, 0.05);
  // Measured 0.077 -> 0.037 m: a drift this systematic is spread evenly over the loop by the
  // graph, which cannot know it was systematic.
  EXPECT_LT(after, 0.6 * before);
  // The first keyframe is the fixed gauge: the map frame is where the odometry started.
  EXPECT_TRUE(loop_closure.T_map_camera(0).isApprox(Isometry::Identity(), 1e-9));
  EXPECT_FALSE(loop_closure.T_map_odom().isApprox(Isometry::Identity(), 1e-3));
}

TEST(LoopClosure, RejectsAKeyframeOfAnotherPlace)
{
  const Keyframes& input = keyframes();
  LoopClosureSettings settings;
  settings.enabled = true;
  settings.max_candidates = 0;  // no automatic checks: only the ones asked for below
  LoopClosure loop_closure(settings);
  // Up to keyframe 24, the newest: its whole cloud is the ICP target of the checks below.
  for (int k = 0; k <= 24; ++k)
    ASSERT_TRUE(loop_closure.addKeyframe(input.clouds[k], input.truth[0].pose.inverse() * input.truth[k].pose).added);

  // Keyframe 12 is half a loop away, looking across the room the other way.
  const LoopCheck wrong = loop_closure.verify(24, 12);
  std::printf("24 vs 12: %s\n", wrong.reason.c_str());
  EXPECT_FALSE(wrong.accepted);
  EXPECT_FALSE(wrong.reason.empty());
  // The same place, one loop apart: accepted, at the true relative pose.
  const LoopCheck right = loop_closure.verify(24, 0);
  EXPECT_TRUE(right.accepted) << right.reason;
  const Isometry truth_0_24 = input.truth[0].pose.inverse() * input.truth[24].pose;
  const Isometry error = truth_0_24.inverse() * right.T_candidate_query;
  EXPECT_LT(error.translation().norm(), 0.01);
  EXPECT_LT(Eigen::AngleAxisd(error.linear()).angle(), 0.5 * kDeg);

  // Bad indices and disabled loop closure: a reason, not a crash.
  EXPECT_FALSE(loop_closure.verify(24, 99).accepted);
  EXPECT_FALSE(loop_closure.verify(3, 3).accepted);
  LoopClosureSettings off;
  off.enabled = false;
  LoopClosure disabled(off);
  ASSERT_TRUE(disabled.addKeyframe(input.clouds[0], Isometry::Identity()).added);
  ASSERT_TRUE(disabled.addKeyframe(input.clouds[24], Isometry::Identity()).added);
  const LoopCheck none = disabled.verify(1, 0);
  EXPECT_FALSE(none.accepted);
  EXPECT_FALSE(none.reason.empty());
  EXPECT_FALSE(disabled.addKeyframe(nullptr, Isometry::Identity()).added);
}

// The keyframe mapper keeps the voxel map in step: after the closure the map is rebuilt at the
// corrected poses, and corrections move frames with their keyframe.
TEST(LoopClosure, KeyframeMapperRebuildsTheMap)
{
  const Keyframes& input = keyframes();
  const Trajectory odometry = driftingOdometry(input.truth);
  KeyframeMapper mapper{LoopClosureSettings()};
  VoxelMap map{VoxelMapSettings()};
  bool rebuilt = false;
  for (int k = 0; k < kKeyframes; ++k)
  {
    const KeyframeInsertion insertion =
        mapper.insertKeyframe(&map, input.clouds[k], odometry[k].pose, odometry[k].timestamp);
    ASSERT_TRUE(insertion.inserted) << insertion.reason;
    if (insertion.rebuilt) std::printf("map rebuilt after keyframe %d in %.0f ms\n", k, insertion.rebuild_ms);
    rebuilt = rebuilt || insertion.rebuilt;
  }
  EXPECT_TRUE(rebuilt);
  ASSERT_EQ(map.keyframes().size(), mapper.mapKeyframes());
  EXPECT_FALSE(mapper.rebuildNeeded(map));
  const std::vector<Isometry> map_poses = mapper.mapPoses();
  for (size_t i = 0; i < map_poses.size(); ++i)
    EXPECT_TRUE(map.keyframes()[i].T_map_camera.isApprox(map_poses[i], 1e-3)) << i;
  for (size_t i = 0; i < mapper.size(); ++i)
    EXPECT_TRUE((mapper.correction(i) * odometry[i].pose).isApprox(mapper.poses()[i], 1e-9)) << i;
  // Loop closure keeps each map keyframe's features and an ICP subsample, not its cloud (a few MB).
  const LoopClosure& loops = mapper.loopClosure();
  EXPECT_EQ(loops.keptSize(), mapper.mapKeyframes());
  const double kept_mb = loops.bytes() / 1e6, cloud_mb = input.clouds[0]->size() * sizeof(PointNormal) / 1e6;
  std::printf("loop closure: %.1f MB for %zu kept keyframes (a whole cloud: %.1f MB)\n", kept_mb, loops.keptSize(),
              cloud_mb);
  EXPECT_LT(kept_mb, 1.2 * static_cast<double>(loops.keptSize()) + cloud_mb + 1.0);
  const Trajectory path = mapper.keyframePoses();
  ASSERT_EQ(path.size(), mapper.size());
  EXPECT_DOUBLE_EQ(path.back().timestamp, odometry.back().timestamp);
  EXPECT_FALSE(mapper.insertKeyframe(&map, std::make_shared<CloudNormal>(), Isometry::Identity()).inserted);
}

int main(int argc, char** argv)
{
  testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}
