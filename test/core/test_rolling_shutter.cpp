// Rolling-shutter compensation (rolling_shutter.h): a row's time matches the simulated Kinect's,
// a cloud compensated with the camera's motion lies where the camera at the stamp sees it,
// nothing moves without a readout, a motion time or intrinsics, and ICP and the odometry that
// follow the rows land closer on a fast turn.
#include <cmath>
#include <cstdio>
#include <functional>
#include <vector>

#include <gtest/gtest.h>

#include <kinect_mapping/icp.h>
#include <kinect_mapping/pipeline.h>
#include <kinect_mapping/rolling_shutter.h>
#include <kinect_mapping/sim/simulated_scene.h>
#include <kinect_mapping/trajectory.h>

#include "simulated_keyframe.h"

using namespace kinect_mapping;

namespace
{
constexpr double kFramePeriod = 1.0 / 30.0;

struct Measured
{
  std::vector<Eigen::Vector3f> points;  // in the camera frame of the point's row
  std::vector<int> rows;
};

using PoseAt = std::function<Isometry(double)>;

// The frame of `camera` at time `t` of `pose_at`, each pixel's point in its own row's camera frame.
Measured measure(const SimulatedCameraSettings& camera, const PoseAt& pose_at, double t)
{
  RenderedFrame frame;
  renderFrame(makeIndoorRoom(camera.seed), [&pose_at, t](double offset) { return pose_at(t + offset); }, camera, 1,
              &frame);
  Measured measured;
  const CameraIntrinsics& k = camera.intrinsics;
  for (int v = 0; v < frame.height; v += 4)
    for (int u = 0; u < frame.width; u += 4)
    {
      const double z = frame.depth_mm[static_cast<size_t>(v) * frame.width + u] / 1000.0;
      if (z <= 0.0) continue;
      measured.points.emplace_back((u - k.cx) * z / k.fx, (v - k.cy) * z / k.fy, z);
      measured.rows.push_back(v);
    }
  return measured;
}

CloudNormal cloudOf(const std::vector<Eigen::Vector3f>& points)
{
  CloudNormal cloud;
  for (const Eigen::Vector3f& p : points)
  {
    PointNormal q;
    q.getVector3fMap() = p;
    q.getNormalVector3fMap() = Eigen::Vector3f::UnitZ();
    cloud.push_back(q);
  }
  return cloud;
}

// RMS distance (m) of `cloud`'s points from where the camera at the stamp sees them.
double rmsFromTruth(const CloudNormal& cloud, const Measured& measured, const SimulatedCameraSettings& camera,
                    const PoseAt& pose_at, double t)
{
  const Isometry T_world_stamp = pose_at(t);
  double sum = 0.0;
  for (size_t i = 0; i < measured.points.size(); ++i)
  {
    const double row_time = camera.kinect.readout_time * ((measured.rows[i] + 0.5) / camera.intrinsics.height - 0.5);
    const Isometry T_stamp_row = T_world_stamp.inverse() * pose_at(t + row_time);
    const Eigen::Vector3d truth = T_stamp_row * measured.points[i].cast<double>();
    sum += (cloud.points[i].getVector3fMap().cast<double>() - truth).squaredNorm();
  }
  return std::sqrt(sum / measured.points.size());
}

SimulatedCameraSettings quietKinect()
{
  SimulatedCameraSettings camera;
  camera.kinect.axial_sigma = camera.kinect.angle_sigma = camera.kinect.disparity_subpixel = 0.0;
  camera.kinect.depth_bias = 0.0;
  return camera;
}
}  // namespace

TEST(RollingShutter, ARowsTimeIsTheSimulatedCamerasOwn)
{
  const SimulatedCameraSettings camera = quietKinect();
  const CameraIntrinsics& k = camera.intrinsics;
  const double readout = camera.kinect.readout_time;
  for (const int v : {0, 120, 240, 479})
  {
    const Eigen::Vector3f p(0.3f, static_cast<float>((v - k.cy) * 2.0 / k.fy), 2.0f);
    EXPECT_NEAR(rowTime(p, k, readout), readout * ((v + 0.5) / k.height - 0.5), 1e-9) << "row " << v;
  }
  EXPECT_EQ(rowTime(Eigen::Vector3f(0.0f, 0.5f, 0.0f), k, readout), 0.0);
}

namespace
{
struct Compensation
{
  double before = 0.0, after = 0.0;  // RMS distance from the stamp's view (m)
};

// One frame at time `t` of `pose_at`, compensated with the motion over the frame period before.
Compensation compensate(const SimulatedCameraSettings& camera, const PoseAt& pose_at, double t, const char* name)
{
  const Measured measured = measure(camera, pose_at, t);
  EXPECT_GT(measured.points.size(), 5000u);
  const Isometry motion = pose_at(t - kFramePeriod).inverse() * pose_at(t);
  const CloudNormal raw = cloudOf(measured.points);
  const CloudNormal::Ptr compensated =
      compensateRollingShutter(raw, camera.intrinsics, camera.kinect.readout_time, motion, kFramePeriod);
  Compensation result{rmsFromTruth(raw, measured, camera, pose_at, t),
                      rmsFromTruth(*compensated, measured, camera, pose_at, t)};
  std::printf("%s at %.1f s: %.2f mm from the stamp's view as measured, %.2f mm compensated\n", name, t,
              1e3 * result.before, 1e3 * result.after);
  return result;
}
}  // namespace

// Turning at up to 90 deg/s, a frame's rows are up to 2.7 degrees apart. On a smooth path the
// motion of the frame before moves every point to within a few percent of where the camera at
// the stamp sees it; the hand-held shake (2 to 8 Hz) changes the motion within a frame, and
// leaves more.
TEST(RollingShutter, ACompensatedCloudIsTheOneTheCameraAtTheStampSees)
{
  const SimulatedCameraSettings camera = quietKinect();
  for (const SimulatedPath path : {SimulatedPath::fast_rotation, SimulatedPath::loop})
    for (const double t : {4.0, 9.5})
    {
      const PoseAt smooth = [path](double time) { return simulatedCameraPose(path, time, NoiseModel::basic); };
      const PoseAt shaking = [path](double time) { return simulatedCameraPose(path, time, NoiseModel::kinect); };
      const Compensation steady = compensate(camera, smooth, t, simulatedPathName(path));
      EXPECT_GT(steady.before, 1e-3);
      EXPECT_LT(steady.after, 0.1 * steady.before);
      const Compensation shaken = compensate(camera, shaking, t, "  with the shake");
      EXPECT_LT(shaken.after, shaken.before);
    }
}

TEST(RollingShutter, NothingMovesWithoutAReadoutATimeOrIntrinsics)
{
  const SimulatedCameraSettings camera = quietKinect();
  const Measured measured =
      measure(camera, [](double t) { return simulatedCameraPose(SimulatedPath::fast_rotation, t); }, 4.0);
  const CloudNormal raw = cloudOf(measured.points);
  Isometry motion = Isometry::Identity();
  motion.linear() = Eigen::AngleAxisd(0.05, Eigen::Vector3d::UnitY()).toRotationMatrix();
  motion.translation() = Eigen::Vector3d(0.01, 0.0, 0.0);
  CameraIntrinsics unknown = camera.intrinsics;
  unknown.height = 0;
  for (const CloudNormal::Ptr& same :
       {compensateRollingShutter(raw, camera.intrinsics, 0.0, motion, kFramePeriod),
        compensateRollingShutter(raw, camera.intrinsics, 0.03, motion, 0.0),
        compensateRollingShutter(raw, unknown, 0.03, motion, kFramePeriod)})
  {
    ASSERT_EQ(same->size(), raw.size());
    for (size_t i = 0; i < raw.size(); ++i)
      ASSERT_EQ(same->points[i].getVector3fMap(), raw.points[i].getVector3fMap());
  }
  // With all three the first row turns back by nearly half the readout's rotation.
  const CloudNormal::Ptr moved = compensateRollingShutter(raw, camera.intrinsics, 0.03, motion, kFramePeriod);
  EXPECT_NE(moved->points.front().getVector3fMap(), raw.points.front().getVector3fMap());
}

// ICP given the source's motion model moves its rows along its own estimate: from an uncompensated
// frame of the fast turn, against the frame before taken by a global shutter, it lands closer to
// the true motion than ICP that takes the rows as they are.
TEST(RollingShutter, IcpMovesTheRowsAlongItsEstimate)
{
  SimulatedCameraSettings camera = quietKinect();
  const SimulatedScene scene = makeIndoorRoom(camera.seed);
  const auto pose_at = [](double t) { return simulatedCameraPose(SimulatedPath::fast_rotation, t, NoiseModel::basic); };
  const auto cloudAt = [&](double t, double readout_time) {
    camera.kinect.readout_time = readout_time;
    RenderedFrame frame;
    renderFrame(scene, [&pose_at, t](double offset) { return pose_at(t + offset); }, camera, 1, &frame);
    return test::keyframeCloudOf(frame, camera.intrinsics);
  };
  const double t = 4.0, readout_time = 0.03;
  const CloudNormal::Ptr previous = cloudAt(t - kFramePeriod, 0.0);
  const CloudNormal::Ptr source = cloudAt(t, readout_time);
  const Isometry truth = pose_at(t - kFramePeriod).inverse() * pose_at(t);
  const IcpTarget target(previous, IcpSettings());
  SourceMotion motion;
  motion.seconds = kFramePeriod;
  motion.readout_time = readout_time;
  motion.intrinsics = camera.intrinsics;
  const RegistrationResult still = alignIcp(target, *source, Isometry::Identity(), IcpSettings());
  const RegistrationResult following = alignIcp(target, *source, Isometry::Identity(), IcpSettings(), &motion);
  ASSERT_TRUE(still.converged) << still.reason;
  ASSERT_TRUE(following.converged) << following.reason;
  const auto error_deg = [&truth](const RegistrationResult& r) {
    return Eigen::AngleAxisd((truth.inverse() * r.T_target_source).linear()).angle() * 180.0 / M_PI;
  };
  std::printf("a turn of %.2f deg: %.3f deg off with the rows as they are, %.3f deg following the estimate\n",
              Eigen::AngleAxisd(truth.linear()).angle() * 180.0 / M_PI, error_deg(still), error_deg(following));
  EXPECT_LT(error_deg(following), 0.5 * error_deg(still));
}

// Tracked through three seconds of the fast rotation (noise, bias and shake off, the rolling
// shutter on), the odometry that compensates it stays several times closer to the path.
TEST(RollingShutter, TheOdometryThatCompensatesItTracksAFastTurnCloser)
{
  const SimulatedCameraSettings camera = quietKinect();
  const SimulatedScene scene = makeIndoorRoom(camera.seed);
  const auto pose_at = [](double t) { return simulatedCameraPose(SimulatedPath::fast_rotation, t, NoiseModel::basic); };
  std::vector<double> errors;
  for (const double readout_time : {0.0, camera.kinect.readout_time})
  {
    PipelineSettings settings;
    settings.odometry.readout_time = readout_time;
    settings.loop_closure.enabled = false;
    MappingPipeline pipeline(settings);
    Trajectory truth;
    RenderedFrame frame;
    for (int i = 0; i < 90; ++i)
    {
      const double t = 2.0 + i * kFramePeriod;
      renderFrame(scene, [&pose_at, t](double offset) { return pose_at(t + offset); }, camera,
                  static_cast<unsigned>(i), &frame);
      const DepthImageView depth{reinterpret_cast<const uint8_t*>(frame.depth_mm.data()), frame.width, frame.height,
                                 2 * frame.width};
      const PipelineFrameResult result = pipeline.process(depth, camera.intrinsics, nullptr, 1.0 + t);
      ASSERT_TRUE(result.odometry.tracked) << "frame " << i << ": " << result.odometry.reason;
      truth.push_back({1.0 + t, pose_at(t)});
    }
    const AteResult ate = computeAte(truth, pipeline.trajectory());
    std::printf("readout time %.3f s: ATE %.2f mm over %zu frames\n", readout_time, 1e3 * ate.rmse, ate.matches.size());
    errors.push_back(ate.rmse);
  }
  EXPECT_LT(errors[1], 0.5 * errors[0]);
}

int main(int argc, char** argv)
{
  testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}
