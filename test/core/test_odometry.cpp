// Frame-to-keyframe odometry over rendered Kinect frames with exact ground truth.
#include <gtest/gtest.h>

#include <cmath>
#include <algorithm>
#include <cstdio>
#include <map>
#include <string>
#include <vector>

#include <kinect_mapping/pipeline.h>
#include <kinect_mapping/sim/simulated_scene.h>

using namespace kinect_mapping;

namespace
{
constexpr double kFrameRate = 30.0;
// Stamps start here: 0 is no stamp (FrameStampMonitor drops it).
constexpr double kStart = 1.0;

/// The stamp of the path's frame `i`.
double stampOf(int i) { return kStart + i / kFrameRate; }

double rotationDeg(const Isometry& T) { return Eigen::AngleAxisd(T.linear()).angle() * 180.0 / M_PI; }

double orthonormalityError(const Isometry& T)
{
  return (T.linear().transpose() * T.linear() - Eigen::Matrix3d::Identity()).norm();
}

struct Replay
{
  explicit Replay(const PipelineSettings& settings = PipelineSettings()) : pipeline(settings) {}

  SimulatedScene scene = makeIndoorRoom(1);
  SimulatedCameraSettings camera;
  MappingPipeline pipeline;

  PipelineFrameResult process(int frame_index, double stamp)
  {
    const RenderedFrame frame = renderFrame(scene, scriptedCameraPose(frame_index / kFrameRate), camera, frame_index);
    const DepthImageView depth{reinterpret_cast<const uint8_t*>(frame.depth_mm.data()), frame.width, frame.height,
                               2 * frame.width};
    return pipeline.process(depth, camera.intrinsics, nullptr, stamp);
  }

  /// A camera 1.5 m in front of a flat wall: no keypoint is distinct, ICP cannot fix the slide.
  PipelineFrameResult processWall(double stamp)
  {
    std::vector<uint16_t> wall(640 * 480, 1500);
    const DepthImageView depth{reinterpret_cast<const uint8_t*>(wall.data()), 640, 480, 2 * 640};
    return pipeline.process(depth, camera.intrinsics, nullptr, stamp);
  }
};
}  // namespace

// The first 60 frames turn the camera by about 45 degrees past several keyframe changes. Before
// poses were re-orthonormalized, rounding grew through Isometry::inverse() by about 2.4x per frame
// and tracking broke at frame 35 on a 1% scale error.
TEST(Odometry, TracksRenderedFramesWithOrthonormalPoses)
{
  Replay replay;
  const Isometry T_world_first = scriptedCameraPose(0.0);
  int keyframes = 0;
  for (int i = 0; i < 60; ++i)
  {
    const PipelineFrameResult result = replay.process(i, stampOf(i));
    ASSERT_FALSE(result.skipped) << "frame " << i << ": " << result.reason;
    ASSERT_TRUE(result.odometry.tracked) << "frame " << i << ": " << result.odometry.reason;
    keyframes += result.odometry.keyframe;
    const Isometry& estimate = result.odometry.T_odom_camera;
    EXPECT_LT(orthonormalityError(estimate), 1e-9) << "frame " << i;
    const Isometry truth = T_world_first.inverse() * scriptedCameraPose(i / kFrameRate);
    const Isometry error = truth.inverse() * estimate;
    EXPECT_LT(error.translation().norm(), 0.02) << "frame " << i;
    EXPECT_LT(rotationDeg(error), 1.0) << "frame " << i;
  }
  EXPECT_GE(keyframes, 3);
}

// A looping bag: time jumps back 5 s, the odometry restarts at the identity instead of chaining
// the jump into the trajectory.
TEST(Odometry, RestartsWhenTimeGoesBackwards)
{
  Replay replay;
  for (int i = 0; i < 5; ++i) ASSERT_TRUE(replay.process(i, 10.0 + i / kFrameRate).odometry.tracked);
  const PipelineFrameResult looped = replay.process(0, 5.0);
  EXPECT_FALSE(looped.skipped) << looped.reason;
  EXPECT_TRUE(looped.odometry.restarted);
  EXPECT_TRUE(looped.odometry.keyframe);
  EXPECT_LT(looped.odometry.T_odom_camera.translation().norm(), 1e-9);
  EXPECT_LT(rotationDeg(looped.odometry.T_odom_camera), 1e-6);
  // The new pass is a trajectory segment of its own: trajectory() never restarts mid-way.
  EXPECT_EQ(replay.pipeline.trajectory().size(), 5u);
  const std::map<int, Trajectory> others = replay.pipeline.otherSegments();
  ASSERT_EQ(others.size(), 1u);
  EXPECT_EQ(others.begin()->second.size(), 1u);
  EXPECT_EQ(replay.pipeline.segmentCount(), 2u);
}

// The stamp policy (frame_stamps.h) in the odometry, hence in map_bag's pipeline: a frame stamped
// 0, with the previous frame's stamp, swapped with the next one or up to max_reorder (1 s) late is
// dropped without a trace; the odometry neither restarts nor loses track, and the trajectory stays
// one sequence in time.
TEST(Odometry, FramesOutOfOrderRepeatedOrStampedZeroAreDroppedWithoutARestart)
{
  Replay replay;
  for (int i = 0; i < 4; ++i) ASSERT_TRUE(replay.process(i, stampOf(i)).odometry.tracked) << i;
  const auto expectDropped = [&](int frame, double stamp, const char* what, const char* reason) {
    const size_t map_points = replay.pipeline.map().size();
    const PipelineFrameResult r = replay.process(frame, stamp);
    EXPECT_TRUE(r.skipped) << what;
    EXPECT_TRUE(r.odometry.dropped) << what;
    EXPECT_FALSE(r.odometry.restarted) << what;
    EXPECT_NE(r.reason.find(reason), std::string::npos) << what << ": " << r.reason;
    EXPECT_EQ(replay.pipeline.map().size(), map_points) << what;
  };
  // Frames 4 and 5 with their stamps swapped: 5 comes first and is tracked, 4 is then late.
  ASSERT_TRUE(replay.process(5, stampOf(5)).odometry.tracked);
  expectDropped(4, stampOf(4), "a swap", "out of order");
  ASSERT_TRUE(replay.process(6, stampOf(6)).odometry.tracked);
  expectDropped(6, stampOf(6), "a repeated stamp", "previous frame's stamp");
  expectDropped(6, 0.0, "stamp 0", "stamped 0");
  ASSERT_TRUE(replay.process(7, stampOf(7)).odometry.tracked);
  expectDropped(2, stampOf(7) - 0.5, "0.5 s late", "out of order");
  const PipelineFrameResult next = replay.process(8, stampOf(8));
  EXPECT_TRUE(next.odometry.tracked) << next.odometry.reason;
  EXPECT_FALSE(next.odometry.restarted);

  const Trajectory trajectory = replay.pipeline.trajectory();
  ASSERT_EQ(trajectory.size(), 8u);  // frames 0 to 3 and 5 to 8
  for (size_t k = 1; k < trajectory.size(); ++k) EXPECT_GT(trajectory[k].timestamp, trajectory[k - 1].timestamp) << k;
  const Isometry truth = scriptedCameraPose(0.0).inverse() * scriptedCameraPose(8 / kFrameRate);
  EXPECT_LT((truth.inverse() * next.odometry.T_odom_camera).translation().norm(), 0.02);
}

// Frames missing for a while (no usable depth, frames dropped upstream): the prediction carries
// the last motion, per second, over the gap, so ICP starts near the pose instead of a frame's
// motion away from the last one, and needs no FBR retry. Without it (max_prediction_seconds 0:
// the last pose as the guess) the same frame is lost (measured: 104 mm off, not tracked).
TEST(Odometry, AfterAGapTheMotionIsPredictedOverTheGap)
{
  const auto errorAfterGap = [](int gap_frames, double max_prediction_seconds, bool* tracked) {
    PipelineSettings settings;
    settings.odometry.recover_with_fbr = false;
    settings.odometry.max_prediction_seconds = max_prediction_seconds;
    Replay replay(settings);
    for (int i = 0; i <= 10; ++i) EXPECT_TRUE(replay.process(i, stampOf(i)).odometry.tracked) << i;
    const int after = 10 + gap_frames;
    const PipelineFrameResult next = replay.process(after, stampOf(after));
    *tracked = next.odometry.tracked;
    const Isometry truth = scriptedCameraPose(0.0).inverse() * scriptedCameraPose(after / kFrameRate);
    return (truth.inverse() * next.odometry.T_odom_camera).translation().norm();
  };
  // Half a second: about 12 cm and 5 degrees of the path.
  constexpr int kGap = 15;
  bool tracked_with = false, tracked_without = false;
  const double with = errorAfterGap(kGap, 1.0, &tracked_with);
  const double without = errorAfterGap(kGap, 0.0, &tracked_without);
  std::printf("after %d frames missing: predicted over the gap %s, %.1f mm off; from the last pose %s, %.1f mm off\n",
              kGap, tracked_with ? "tracked" : "lost", 1000 * with, tracked_without ? "tracked" : "lost",
              1000 * without);
  EXPECT_TRUE(tracked_with);
  EXPECT_LT(with, 0.01);
}

// A blank wall leaves ICP three directions free, noisy normals or not; the room's views do not.
TEST(Odometry, ABlankWallDoesNotConstrainEveryDirectionTheRoomsViewsDo)
{
  const PipelineSettings settings;
  SimulatedScene scene = makeIndoorRoom(1);
  SimulatedCameraSettings camera;
  const auto cloudOf = [&](const std::vector<uint16_t>& depth_mm) {
    const DepthImageView depth{reinterpret_cast<const uint8_t*>(depth_mm.data()), 640, 480, 2 * 640};
    std::string error;
    const Cloud::Ptr organized = depthToCloud(depth, camera.intrinsics, settings.depth_to_cloud, nullptr, &error);
    return CloudNormal::ConstPtr(downsampleWithNormals(*organized, settings.normals, settings.downsample));
  };
  int room_views = 0, constrained = 0;
  for (int i = 0; i < 900; i += 60, ++room_views)
    constrained += constrainsEveryDirection(
        cloudOf(renderFrame(scene, scriptedCameraPose(i / kFrameRate), camera, i).depth_mm), settings.odometry.icp);
  // The wall 1.5 m ahead with the Kinect's depth noise there (about 4 mm).
  std::vector<uint16_t> wall(640 * 480);
  unsigned state = 1;
  for (uint16_t& depth : wall)
  {
    state = state * 1664525u + 1013904223u;
    depth = static_cast<uint16_t>(1500 + ((state >> 16) % 15) - 7);
  }
  EXPECT_FALSE(constrainsEveryDirection(cloudOf(wall), settings.odometry.icp));
  EXPECT_EQ(constrained, room_views);
}

// Every 15th frame of the loop (0.5 s apart, up to ~15 cm and ~10 degrees per step): ICP from the
// constant-velocity guess loses most of them; retrying with FBR against the keyframe keeps them.
TEST(Odometry, FbrRecoversFramesThatIcpLoses)
{
  constexpr int kGap = 15, kFrames = 12;
  const auto run = [&](bool recover, int* recovered) {
    PipelineSettings settings;
    settings.odometry.recover_with_fbr = recover;
    Replay replay(settings);
    const Isometry T_world_first = scriptedCameraPose(0.0);
    int tracked_well = 0;
    *recovered = 0;
    for (int k = 0; k < kFrames; ++k)
    {
      const int i = k * kGap;
      const PipelineFrameResult result = replay.process(i, stampOf(i));
      if (k == 0 || !result.odometry.tracked) continue;
      *recovered += result.odometry.recovered;
      const Isometry truth = T_world_first.inverse() * scriptedCameraPose(i / kFrameRate);
      const Isometry error = truth.inverse() * result.odometry.T_odom_camera;
      if (error.translation().norm() < 0.05 && rotationDeg(error) < 2.0) ++tracked_well;
    }
    return tracked_well;
  };
  int recovered_without = 0, recovered_with = 0;
  const int without = run(false, &recovered_without);
  const int with = run(true, &recovered_with);
  std::printf("every %dth frame: %d/%d tracked within 5 cm / 2 deg by ICP alone, %d/%d with FBR recovery (%d recovered)\n",
              kGap, without, kFrames - 1, with, kFrames - 1, recovered_with);
  EXPECT_EQ(recovered_without, 0);
  EXPECT_GT(recovered_with, 0);
  EXPECT_GE(with, kFrames - 2);
  EXPECT_GT(with, without);
}

// Bad input for FBR: a frame that leaves FBR nothing to match is not tracked, the pose stays where
// it was and the map is not touched; the next good frame is tracked again.
TEST(Odometry, FbrFailureKeepsThePoseAndTheMap)
{
  for (const char* method : {"fbr", "fbr_icp"})
  {
    PipelineSettings settings;
    ASSERT_TRUE(parseRegistrationMethod(method, &settings.odometry.method));
    Replay replay(settings);
    ASSERT_TRUE(replay.process(0, stampOf(0)).odometry.tracked) << method;
    const PipelineFrameResult good = replay.process(1, stampOf(1));
    ASSERT_TRUE(good.odometry.tracked) << method << ": " << good.odometry.reason;
    const size_t map_points = replay.pipeline.map().size();
    const Isometry pose = good.odometry.T_odom_camera;

    const PipelineFrameResult wall = replay.processWall(stampOf(2));
    ASSERT_FALSE(wall.skipped) << wall.reason;
    EXPECT_FALSE(wall.odometry.tracked) << method;
    EXPECT_FALSE(wall.odometry.reason.empty()) << method;
    // fbr keeps the pose; fbr_icp's ICP sees the wall as degenerate and dead-reckons on the last
    // motion, which at 30 Hz is within millimetres of it.
    EXPECT_LT((wall.odometry.T_odom_camera.translation() - pose.translation()).norm(), 0.01) << method;
    if (std::string(method) == "fbr")
    {
      EXPECT_TRUE(wall.odometry.T_odom_camera.isApprox(pose));
    }
    EXPECT_EQ(replay.pipeline.map().size(), map_points) << method;

    const PipelineFrameResult after = replay.process(3, stampOf(3));
    EXPECT_TRUE(after.odometry.tracked) << method << ": " << after.odometry.reason;
  }
}

// The odometry nodelet publishes the update's cloud: a frame rejected for its points, its stamp or
// its emptiness, the first frame and a tracked one all carry the frame's own (no rolling shutter).
TEST(Odometry, EveryUpdateCarriesTheFramesCloud)
{
  Odometry odometry{OdometrySettings()};
  const auto frameOf = [](double stamp, CloudNormal::ConstPtr cloud) {
    OdometryFrame frame;
    frame.stamp = stamp;
    frame.cloud = std::move(cloud);
    return frame;
  };
  auto nan_cloud = std::make_shared<CloudNormal>();
  PointNormal nan_point;
  nan_point.x = std::nanf("");
  nan_cloud->push_back(nan_point);
  for (const OdometryFrame& frame : {frameOf(1.0, std::make_shared<CloudNormal>()), frameOf(1.0, nan_cloud)})
  {
    const OdometryUpdate update = odometry.track(frame);
    EXPECT_FALSE(update.tracked) << update.reason;
    EXPECT_EQ(update.cloud, frame.cloud) << update.reason;
  }
  Replay replay;
  for (int i = 0; i < 3; ++i)
  {
    const PipelineFrameResult result = replay.process(i, stampOf(i));
    ASSERT_TRUE(result.odometry.tracked) << result.odometry.reason;
    EXPECT_TRUE(result.odometry.cloud) << "frame " << i;
  }
  const PipelineFrameResult repeated = replay.process(2, stampOf(2));
  EXPECT_TRUE(repeated.odometry.dropped);
  EXPECT_TRUE(repeated.odometry.cloud);
}

int main(int argc, char** argv)
{
  ::testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}
