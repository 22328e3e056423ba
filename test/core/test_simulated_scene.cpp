#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <utility>
#include <vector>

#include <Eigen/Eigenvalues>

#include <kinect_mapping/sim/simulated_scene.h>

using namespace kinect_mapping;

namespace
{
// Camera-to-world pose at `position` looking along the world direction `forward` (not vertical).
Isometry lookingAlong(const Eigen::Vector3d& position, const Eigen::Vector3d& forward)
{
  const Eigen::Vector3d z = forward.normalized();
  const Eigen::Vector3d x = z.cross(Eigen::Vector3d::UnitZ()).normalized();
  const Eigen::Vector3d y = z.cross(x);
  Isometry pose = Isometry::Identity();
  pose.linear().col(0) = x;
  pose.linear().col(1) = y;
  pose.linear().col(2) = z;
  pose.translation() = position;
  return pose;
}

// The bare room shell: only walls, floor and ceiling.
SimulatedScene emptyRoom()
{
  const SimulatedScene room = makeIndoorRoom(1);
  SimulatedScene scene;
  scene.boxes.push_back(room.boxes.front());
  return scene;
}

SimulatedCameraSettings noiseFree()
{
  SimulatedCameraSettings settings;
  settings.noise_model = NoiseModel::ideal;
  return settings;
}

// Lower bound on viewConditioning() along the scripted path: the measured minimum is 0.054
// (the path before the clutter and the steeper pitch went down to 0.001).
constexpr double kMinConditioning = 0.04;

uint16_t depthAt(const RenderedFrame& frame, int u, int v) { return frame.depth_mm[v * frame.width + u]; }
}  // namespace

TEST(SimulatedScene, EmptyRoomDepthIsAnalytic)
{
  const SimulatedScene scene = emptyRoom();
  ASSERT_TRUE(scene.boxes.front().hollow);
  // At the room's center, 1.3 m high, facing the east wall (x = 3): every pixel that sees that
  // wall has depth exactly 3 m, whatever its column or row.
  const Isometry pose = lookingAlong({0.0, 0.0, 1.3}, {1.0, 0.0, 0.0});
  const RenderedFrame frame = renderFrame(scene, pose, noiseFree());
  ASSERT_EQ(frame.width, 640);
  ASSERT_EQ(frame.height, 480);
  ASSERT_EQ(frame.depth_mm.size(), 640u * 480u);
  ASSERT_EQ(frame.rgb.size(), 640u * 480u * 3u);
  EXPECT_EQ(depthAt(frame, 320, 240), 3000);
  EXPECT_EQ(depthAt(frame, 0, 240), 3000);
  EXPECT_EQ(depthAt(frame, 639, 100), 3000);
  EXPECT_EQ(depthAt(frame, 100, 300), 3000);

  // Looking down 30 degrees at the floor (z = 0): the center ray travels 1.3 / sin(30) = 2.6 m,
  // its depth along the optical axis is the same 2.6 m.
  const double pitch = 30.0 * M_PI / 180.0;
  const Isometry down = lookingAlong({0.0, 0.0, 1.3}, {std::cos(pitch), 0.0, -std::sin(pitch)});
  const RenderedFrame floor = renderFrame(scene, down, noiseFree());
  const SimulatedCameraSettings settings;
  const double v = 240.0, cy = settings.intrinsics.cy, fy = settings.intrinsics.fy;
  // Ray through row v makes angle atan((v - cy) / fy) below the optical axis.
  const double below = pitch + std::atan((v - cy) / fy);
  const double range = 1.3 / std::sin(below);
  const double expected_depth = range * std::cos(below - pitch);
  EXPECT_NEAR(depthAt(floor, 320, 240) / 1000.0, expected_depth, 0.0006);
}

TEST(SimulatedScene, CastRayMatchesRender)
{
  const SimulatedScene scene = makeIndoorRoom(1);
  const SimulatedCameraSettings settings = noiseFree();
  const Isometry pose = scriptedCameraPose(7.0);
  const RenderedFrame frame = renderFrame(scene, pose, settings);
  int compared = 0;
  for (int v = 5; v < 480; v += 47)
    for (int u = 3; u < 640; u += 53)
    {
      const Eigen::Vector3d ray((u - settings.intrinsics.cx) / settings.intrinsics.fx,
                                (v - settings.intrinsics.cy) / settings.intrinsics.fy, 1.0);
      const double depth = castRay(scene, pose.translation(), pose.linear() * ray);
      ASSERT_TRUE(std::isfinite(depth));
      if (depth < settings.min_depth || depth > settings.max_depth)
      {
        EXPECT_EQ(depthAt(frame, u, v), 0);
        continue;
      }
      EXPECT_NEAR(depthAt(frame, u, v), depth * 1000.0, 0.5 + 1e-6) << u << "," << v;
      ++compared;
    }
  EXPECT_GT(compared, 80);
}

TEST(SimulatedScene, OutOfRangeDepthIsZero)
{
  const SimulatedScene scene = emptyRoom();
  SimulatedCameraSettings settings = noiseFree();
  settings.max_depth = 2.9;  // the east wall at 3 m is beyond range
  const RenderedFrame far = renderFrame(scene, lookingAlong({0.0, 0.0, 1.3}, {1.0, 0.0, 0.0}), settings);
  EXPECT_EQ(depthAt(far, 320, 240), 0);
  // Color is still rendered where depth is missing.
  EXPECT_GT(far.rgb[3 * (240 * 640 + 320)] + far.rgb[3 * (240 * 640 + 320) + 1], 0);

  settings = noiseFree();
  settings.min_depth = 0.5;
  const RenderedFrame near = renderFrame(scene, lookingAlong({2.7, 0.0, 1.3}, {1.0, 0.0, 0.0}), settings);
  EXPECT_EQ(depthAt(near, 320, 240), 0);  // wall 0.3 m away
  for (const uint16_t value : near.depth_mm)
    EXPECT_TRUE(value == 0 || value >= 500);
}

TEST(SimulatedScene, NoiseIsBoundedAndDeterministic)
{
  const SimulatedScene scene = makeIndoorRoom(1);
  const Isometry pose = scriptedCameraPose(3.0);
  const RenderedFrame clean = renderFrame(scene, pose, noiseFree());
  // The basic model's bounds; test_sensor_model checks the kinect model's.
  SimulatedCameraSettings settings;
  settings.noise_model = NoiseModel::basic;
  settings.seed = 7;
  const RenderedFrame noisy = renderFrame(scene, pose, settings, 12);
  const RenderedFrame again = renderFrame(scene, pose, settings, 12);
  EXPECT_EQ(noisy.depth_mm, again.depth_mm);
  EXPECT_EQ(noisy.rgb, again.rgb);
  EXPECT_NE(renderFrame(scene, pose, settings, 13).depth_mm, noisy.depth_mm);
  settings.seed = 8;
  EXPECT_NE(renderFrame(scene, pose, settings, 12).depth_mm, noisy.depth_mm);

  size_t valid_clean = 0, valid_noisy = 0, changed = 0;
  double sum_error = 0.0;
  for (size_t i = 0; i < clean.depth_mm.size(); ++i)
  {
    if (clean.depth_mm[i] > 0)
      ++valid_clean;
    if (noisy.depth_mm[i] == 0 || clean.depth_mm[i] == 0)
      continue;
    ++valid_noisy;
    const double z = clean.depth_mm[i] / 1000.0;
    const double error = noisy.depth_mm[i] / 1000.0 - z;
    // 5 sigma of the Gaussian plus one quantization step plus mm rounding.
    ASSERT_LE(std::abs(error), 5.0 * kinectDepthSigma(z) + kinectDepthQuantum(z) + 0.002) << "z " << z;
    sum_error += error;
    changed += noisy.depth_mm[i] != clean.depth_mm[i];
  }
  // Noise drops some pixels (grazing angles, behind edges) but not most of them.
  EXPECT_LT(valid_noisy, valid_clean);
  EXPECT_GT(valid_noisy, valid_clean * 8 / 10);
  EXPECT_GT(changed, valid_noisy / 2);
  EXPECT_LT(std::abs(sum_error / valid_noisy), 0.003);
}

TEST(SimulatedScene, ScriptedPathIsSmoothClosedAndInsideTheRoom)
{
  const double period = scriptedPathDuration();
  EXPECT_GE(period, 20.0);
  EXPECT_LE(period, 40.0);
  const Isometry start = scriptedCameraPose(0.0), end = scriptedCameraPose(period);
  EXPECT_LT((start.translation() - end.translation()).norm(), 1e-9);
  EXPECT_TRUE(start.linear().isApprox(end.linear(), 1e-9));

  const double dt = 1.0 / 30.0;
  double max_speed = 0.0, max_turn_deg = 0.0;
  for (double t = 0.0; t < period; t += dt)
  {
    const Isometry a = scriptedCameraPose(t), b = scriptedCameraPose(t + dt);
    EXPECT_NEAR(a.linear().determinant(), 1.0, 1e-9);
    const Eigen::Vector3d p = a.translation();
    EXPECT_LT(std::abs(p.x()), 2.0);
    EXPECT_LT(std::abs(p.y()), 1.6);
    EXPECT_GE(p.z(), 1.2);
    EXPECT_LE(p.z(), 1.5);
    max_speed = std::max(max_speed, (b.translation() - a.translation()).norm() / dt);
    const Eigen::AngleAxisd turn(a.linear().transpose() * b.linear());
    max_turn_deg = std::max(max_turn_deg, turn.angle() * 180.0 / M_PI / dt);
  }
  std::printf("scripted path: %.0f s, max speed %.2f m/s, max turn rate %.1f deg/s\n", period, max_speed,
              max_turn_deg);
  EXPECT_LE(max_speed, 0.5);
  EXPECT_LE(max_turn_deg, 30.0);
}

TEST(SimulatedScene, EveryViewSeesStructureInRange)
{
  const SimulatedScene scene = makeIndoorRoom(1);
  const SimulatedCameraSettings settings;
  for (double t = 0.0; t < scriptedPathDuration(); t += 0.5)
  {
    const Isometry pose = scriptedCameraPose(t);
    const RenderedFrame frame = renderFrame(scene, pose, settings, static_cast<unsigned>(t * 30));
    size_t valid = 0;
    std::vector<uint16_t> depths;
    // Normals of the visible surface, from the rendered depth: geometry must not be one plane.
    Eigen::Matrix3d normal_scatter = Eigen::Matrix3d::Zero();
    const double fx = settings.intrinsics.fx, fy = settings.intrinsics.fy;
    const double cx = settings.intrinsics.cx, cy = settings.intrinsics.cy;
    auto point = [&](int u, int v) {
      const double z = frame.depth_mm[v * frame.width + u] / 1000.0;
      return Eigen::Vector3d((u - cx) / fx * z, (v - cy) / fy * z, z);
    };
    for (int v = 4; v < frame.height - 4; v += 4)
      for (int u = 4; u < frame.width - 4; u += 4)
      {
        const uint16_t d = frame.depth_mm[v * frame.width + u];
        if (d == 0)
          continue;
        ++valid;
        depths.push_back(d);
        if (frame.depth_mm[v * frame.width + u + 4] == 0 || frame.depth_mm[(v + 4) * frame.width + u] == 0)
          continue;
        const Eigen::Vector3d du = point(u + 4, v) - point(u, v), dv = point(u, v + 4) - point(u, v);
        if (du.norm() > 0.1 || dv.norm() > 0.1)
          continue;
        const Eigen::Vector3d normal = du.cross(dv).normalized();
        normal_scatter += normal * normal.transpose();
      }
    ASSERT_GT(valid, 0u);
    std::sort(depths.begin(), depths.end());
    const double median_m = depths[depths.size() / 2] / 1000.0;
    EXPECT_GT(valid, 0.8 * (frame.width / 4 - 2) * (frame.height / 4 - 2)) << "t " << t;
    EXPECT_GT(median_m, 0.8) << "t " << t;
    EXPECT_LT(median_m, 4.0) << "t " << t;
    // Surfaces facing at least three distinct directions: the smallest eigenvalue of the normal
    // scatter is well away from zero, so point-to-plane ICP is constrained in translation.
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver(normal_scatter / normal_scatter.trace());
    EXPECT_GT(solver.eigenvalues()[0], 0.01) << "t " << t;
  }
}

TEST(SimulatedScene, ViewConditioningSeparatesPlanesFromCorners)
{
  const SimulatedScene scene = emptyRoom();
  const SimulatedCameraSettings settings = noiseFree();
  // Facing the east wall from 2 m: one plane, sliding along it is unconstrained.
  EXPECT_LT(viewConditioning(scene, lookingAlong({1.0, 0.0, 1.3}, {1.0, 0.0, 0.0}), settings), 1e-6);
  // Into the north-east corner, tilted down to the floor: three planes constrain everything.
  const Isometry corner = lookingAlong({1.0, 0.5, 1.3}, {1.0, 1.0, -0.9});
  EXPECT_GT(viewConditioning(scene, corner, settings), 0.05);
  // A view entirely beyond the depth range measures nothing.
  SimulatedCameraSettings short_range = settings;
  short_range.max_depth = 0.4;
  EXPECT_EQ(viewConditioning(scene, corner, short_range), 0.0);
}

TEST(SimulatedScene, EveryViewConstrainsAllSixDegreesOfFreedom)
{
  const SimulatedScene scene = makeIndoorRoom(1);
  const SimulatedCameraSettings settings = noiseFree();
  std::vector<std::pair<double, double>> by_value;
  for (int step = 0; step * 0.1 < scriptedPathDuration() - 1e-9; ++step)
  {
    const double t = step * 0.1;
    by_value.emplace_back(viewConditioning(scene, scriptedCameraPose(t), settings), t);
  }
  std::sort(by_value.begin(), by_value.end());
  std::printf("view conditioning along the path, worst views:");
  for (size_t k = 0; k < std::min<size_t>(by_value.size(), 5); ++k)
    std::printf(" %.3f@%.1fs", by_value[k].first, by_value[k].second);
  std::printf("\n");
  EXPECT_GE(by_value.front().first, kMinConditioning) << "at t " << by_value.front().second << " s";
}

// Noise is keyed by (seed, frame index, pixel), never by thread or call order: a frame comes out
// the same from any thread count, and from the buffer-reusing overload after another frame of
// another size.
TEST(SimulatedScene, RenderIsIndependentOfThreadsAndBufferReuse)
{
  const SimulatedScene scene = makeIndoorRoom(1);
  const Isometry pose = scriptedCameraPose(11.0);
  SimulatedCameraSettings settings;
  settings.num_threads = 1;
  const RenderedFrame single = renderFrame(scene, pose, settings, 330);
  const auto valid = std::count_if(single.depth_mm.begin(), single.depth_mm.end(), [](uint16_t d) { return d > 0; });
  ASSERT_GT(valid, static_cast<long>(single.depth_mm.size() / 2));

  settings.num_threads = 3;
  const RenderedFrame threaded = renderFrame(scene, pose, settings, 330);
  EXPECT_EQ(threaded.depth_mm, single.depth_mm);
  EXPECT_EQ(threaded.rgb, single.rgb);

  SimulatedCameraSettings small = settings;
  small.intrinsics.width = 320;
  small.intrinsics.height = 240;
  RenderedFrame reused = renderFrame(scene, scriptedCameraPose(20.0), small, 600);
  renderFrame(scene, pose, settings, 330, &reused);
  EXPECT_EQ(reused.width, single.width);
  EXPECT_EQ(reused.height, single.height);
  EXPECT_EQ(reused.depth_mm, single.depth_mm);
  EXPECT_EQ(reused.rgb, single.rgb);
}

int main(int argc, char** argv)
{
  testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}
