// Frame-to-keyframe odometry over rendered Kinect frames with exact ground truth.
#include <gtest/gtest.h>

#include <cmath>

#include <kinect_mapping/pipeline.h>
#include <kinect_mapping/simulated_scene.h>

using namespace kinect_mapping;

namespace
{
constexpr double kFrameRate = 30.0;

double rotationDeg(const Isometry& T) { return Eigen::AngleAxisd(T.linear()).angle() * 180.0 / M_PI; }

double orthonormalityError(const Isometry& T)
{
  return (T.linear().transpose() * T.linear() - Eigen::Matrix3d::Identity()).norm();
}

struct Replay
{
  SimulatedScene scene = makeIndoorRoom(1);
  SimulatedCameraSettings camera;
  MappingPipeline pipeline{PipelineSettings()};

  PipelineFrameResult process(int frame_index, double stamp)
  {
    const RenderedFrame frame = renderFrame(scene, scriptedCameraPose(frame_index / kFrameRate), camera, frame_index);
    const DepthImageView depth{reinterpret_cast<const uint8_t*>(frame.depth_mm.data()), frame.width, frame.height,
                               2 * frame.width};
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
    const PipelineFrameResult result = replay.process(i, i / kFrameRate);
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

// A looping bag: time jumps back, the odometry restarts at the identity instead of chaining the
// jump into the trajectory.
TEST(Odometry, RestartsWhenTimeGoesBackwards)
{
  Replay replay;
  for (int i = 0; i < 5; ++i) ASSERT_TRUE(replay.process(i, 10.0 + i / kFrameRate).odometry.tracked);
  const PipelineFrameResult looped = replay.process(0, 10.0);
  EXPECT_TRUE(looped.odometry.restarted);
  EXPECT_TRUE(looped.odometry.keyframe);
  EXPECT_LT(looped.odometry.T_odom_camera.translation().norm(), 1e-9);
  EXPECT_LT(rotationDeg(looped.odometry.T_odom_camera), 1e-6);
}

int main(int argc, char** argv)
{
  ::testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}
