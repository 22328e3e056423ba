// The simulated Kinect's noise models: ideal and basic render what they always rendered, and
// every effect of the kinect model is there with its documented size.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

#include <Eigen/Eigenvalues>

#include <kinect_mapping/sim/simulated_scene.h>

using namespace kinect_mapping;

namespace
{
constexpr double kDegToRad = M_PI / 180.0;

Isometry lookingAlong(const Eigen::Vector3d& position, const Eigen::Vector3d& forward)
{
  const Eigen::Vector3d z = forward.normalized();
  const Eigen::Vector3d x = z.cross(Eigen::Vector3d::UnitZ()).normalized();
  Isometry pose = Isometry::Identity();
  pose.linear().col(0) = x;
  pose.linear().col(1) = z.cross(x);
  pose.linear().col(2) = z;
  pose.translation() = position;
  return pose;
}

// A camera at the origin looking along +x (image right is world -y, image up world +z).
const Isometry kFacingX = lookingAlong(Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitX());

SceneBox box(const Eigen::Vector3d& center, const Eigen::Vector3d& half, float albedo = 0.7f)
{
  SceneBox result;
  result.center = center;
  result.half_extents = half;
  result.look.color = Eigen::Vector3f::Constant(albedo);
  result.look.pattern = SurfacePattern::kPlain;
  return result;
}

// A wall facing the camera of kFacingX at `distance`, 20 m wide and high.
SimulatedScene wallAt(double distance, float albedo = 0.7f)
{
  SimulatedScene scene;
  scene.boxes.push_back(box({distance + 0.05, 0.0, 0.0}, {0.05, 10.0, 10.0}, albedo));
  return scene;
}

// The wall at 3 m with a 0.6 m wide pillar 1.5 m from the camera in front of it.
SimulatedScene pillarBeforeWall()
{
  SimulatedScene scene = wallAt(3.0);
  scene.boxes.push_back(box({1.5 + 0.1, 0.0, 0.0}, {0.1, 0.3, 10.0}));
  return scene;
}

SimulatedCameraSettings withModel(NoiseModel model)
{
  SimulatedCameraSettings settings;
  settings.noise_model = model;
  return settings;
}

uint64_t fnv1a(const void* data, size_t bytes)
{
  const auto* p = static_cast<const uint8_t*>(data);
  uint64_t hash = 1469598103934665603ull;
  for (size_t i = 0; i < bytes; ++i)
    hash = (hash ^ p[i]) * 1099511628211ull;
  return hash;
}

uint16_t depthAt(const RenderedFrame& frame, int u, int v) { return frame.depth_mm[v * frame.width + u]; }

// RMS distance (m) of the points of the depth patch [u0, u1) x [v0, v1) from their best plane.
double planeResidual(const RenderedFrame& frame, const CameraIntrinsics& intrinsics, int u0, int u1, int v0, int v1)
{
  std::vector<Eigen::Vector3d> points;
  for (int v = v0; v < v1; ++v)
    for (int u = u0; u < u1; ++u)
    {
      const double z = depthAt(frame, u, v) / 1000.0;
      if (z > 0.0)
        points.emplace_back((u - intrinsics.cx) / intrinsics.fx * z, (v - intrinsics.cy) / intrinsics.fy * z, z);
    }
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& p : points)
    mean += p;
  mean /= static_cast<double>(points.size());
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  for (const auto& p : points)
    scatter += (p - mean) * (p - mean).transpose();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver(scatter / static_cast<double>(points.size()));
  return std::sqrt(solver.eigenvalues()(0));
}

// First column of row v (scanning from the left) nearer than `depth_mm`; -1 if none.
int firstColumnNearer(const RenderedFrame& frame, int v, int depth_mm)
{
  for (int u = 0; u < frame.width; ++u)
  {
    const uint16_t d = depthAt(frame, u, v);
    if (d > 0 && d < depth_mm)
      return u;
  }
  return -1;
}
}  // namespace

// Hashes of the images the renderer made before the kinect model existed (same poses, frame
// indices 5..9): ideal and basic must go on rendering them bit for bit.
TEST(SensorModel, IdealAndBasicRenderTheirImagesBitForBit)
{
  struct Expected
  {
    double t;
    uint64_t depth, rgb;
  };
  const Expected ideal[] = {{0.0, 0xa71273829b72eaddull, 0x1c11c5f820a42a50ull},
                            {3.0, 0xb67a85b124ff3e0dull, 0x51099b645eaac54dull},
                            {7.5, 0xadac8bf8ac0225baull, 0x070bff4c80d2f27bull},
                            {13.0, 0x7af4918fe74e4de7ull, 0x7dfb2836b349f8feull},
                            {21.0, 0xb56524d1f9275d72ull, 0x8e79c5e4617989aeull}};
  const Expected basic[] = {{0.0, 0x8021c0e71e8a6924ull, 0x01eb644a31c86e2cull},
                            {3.0, 0x7cf5835b636b3cb3ull, 0xa3002cbe4943aab9ull},
                            {7.5, 0xe178ec4aefe9b981ull, 0x37487aff1ead8603ull},
                            {13.0, 0xd6164aaac8cc2958ull, 0x2b1569122cf98218ull},
                            {21.0, 0x2a2104e6940d0803ull, 0x67ef88392444007aull}};
  const SimulatedScene scene = makeIndoorRoom(1);
  for (const NoiseModel model : {NoiseModel::ideal, NoiseModel::basic})
  {
    const SimulatedCameraSettings settings = withModel(model);
    const Expected* expected = model == NoiseModel::ideal ? ideal : basic;
    for (int i = 0; i < 5; ++i)
    {
      const double t = expected[i].t;
      // The moving-camera overload renders these models still, at time 0, and the path without
      // the kinect model's shake is the loop.
      const RenderedFrame frame = renderFrame(
          scene, [t, model](double offset) { return simulatedCameraPose(SimulatedPath::loop, t + offset, model); },
          settings, 5 + i);
      EXPECT_EQ(fnv1a(frame.depth_mm.data(), 2 * frame.depth_mm.size()), expected[i].depth)
          << noiseModelName(model) << " at " << t;
      EXPECT_EQ(fnv1a(frame.rgb.data(), frame.rgb.size()), expected[i].rgb) << noiseModelName(model) << " at " << t;
    }
  }
}

TEST(SensorModel, NamesParse)
{
  for (const NoiseModel model : {NoiseModel::ideal, NoiseModel::basic, NoiseModel::kinect})
  {
    NoiseModel parsed = NoiseModel::ideal;
    ASSERT_TRUE(parseNoiseModel(noiseModelName(model), &parsed));
    EXPECT_EQ(parsed, model);
  }
  NoiseModel unchanged = NoiseModel::basic;
  EXPECT_FALSE(parseNoiseModel("noisy", &unchanged));
  EXPECT_EQ(unchanged, NoiseModel::basic);
  EXPECT_EQ(SimulatedCameraSettings().noise_model, NoiseModel::kinect);
  for (const SimulatedPath path : {SimulatedPath::loop, SimulatedPath::desk_sweep, SimulatedPath::fast_rotation})
  {
    SimulatedPath parsed = SimulatedPath::loop;
    ASSERT_TRUE(parseSimulatedPath(simulatedPathName(path), &parsed));
    EXPECT_EQ(parsed, path);
  }
  SimulatedPath path = SimulatedPath::desk_sweep;
  EXPECT_FALSE(parseSimulatedPath("spiral", &path));
  EXPECT_EQ(path, SimulatedPath::desk_sweep);
}

// simulate_bag --kinect NAME=VALUE: every field named is the one set; unknown names, negative values
// and a switch other than 0 or 1 change nothing.
TEST(SensorModel, KinectSettingsAreSetByName)
{
  KinectSensorSettings settings;
  ASSERT_TRUE(setKinectSetting("depth_bias", 0.0, &settings));
  EXPECT_EQ(settings.depth_bias, 0.0);
  ASSERT_TRUE(setKinectSetting("readout_time", 0.01, &settings));
  EXPECT_EQ(settings.readout_time, 0.01);
  ASSERT_TRUE(setKinectSetting("grazing_dropout", 0.0, &settings));
  EXPECT_FALSE(settings.grazing_dropout);
  const KinectSensorSettings before = settings;
  EXPECT_FALSE(setKinectSetting("grazing_dropout", 0.5, &settings));
  EXPECT_FALSE(setKinectSetting("axial_sigma", -1.0, &settings));
  EXPECT_FALSE(setKinectSetting("bias", 0.0, &settings));
  EXPECT_EQ(settings.axial_sigma, before.axial_sigma);
  EXPECT_EQ(settings.grazing_dropout, before.grazing_dropout);
  // Every name listed is accepted.
  const std::string names = kinectSettingNames();
  size_t start = 0;
  int count = 0;
  while (start < names.size())
  {
    const size_t end = std::min(names.find(", ", start), names.size());
    KinectSensorSettings any;
    EXPECT_TRUE(setKinectSetting(names.substr(start, end - start), 1.0, &any)) << names.substr(start, end - start);
    start = end + 2;
    ++count;
  }
  EXPECT_EQ(count, 15);
}

// The residual about a fitted plane is the axial noise with the disparity quantization added:
// sqrt(sigma^2 + q^2 / 12), sigma = 1.5 mm z^2 facing the wall.
TEST(SensorModel, WallResidualMatchesTheAxialModel)
{
  const SimulatedCameraSettings settings;
  for (const double z : {1.0, 2.0, 3.0})
  {
    const RenderedFrame frame = renderFrame(wallAt(z), kFacingX, settings, 3);
    const double measured = planeResidual(frame, settings.intrinsics, 270, 370, 190, 290);
    const double sigma = kinectAxialSigma(settings.kinect, z, 0.0);
    const double quantum = kinectDepthQuantum(z);
    const double expected = std::sqrt(sigma * sigma + quantum * quantum / 12.0);
    std::printf("wall at %.0f m: residual %.2f mm, model %.2f mm (sigma %.2f, quantum %.2f)\n", z, 1000 * measured,
                1000 * expected, 1000 * sigma, 1000 * quantum);
    EXPECT_NEAR(measured, expected, 0.25 * expected) << "z " << z;
    EXPECT_NEAR(depthAt(frame, 320, 240) / 1000.0, z, 4.0 * expected + 0.01);
  }
  // Noise grows with the angle of incidence (Nguyen et al. 2012): little to 60 degrees, steeply
  // towards grazing.
  EXPECT_NEAR(kinectAxialSigma(settings.kinect, 2.0, 60 * kDegToRad) - kinectAxialSigma(settings.kinect, 2.0, 0.0),
              0.0001 / std::sqrt(2.0) * 4.0, 1e-9);
  EXPECT_GT(kinectAxialSigma(settings.kinect, 2.0, 80 * kDegToRad), 1.5 * kinectAxialSigma(settings.kinect, 2.0, 0.0));
  EXPECT_NEAR(kinectAxialSigma(settings.kinect, 2.0, 10 * kDegToRad), kinectAxialSigma(settings.kinect, 2.0, 0.0),
              1e-4);
  // Turned off, the wall is flat up to the bias and the millimetre rounding.
  SimulatedCameraSettings quiet = settings;
  quiet.kinect.axial_sigma = quiet.kinect.angle_sigma = quiet.kinect.disparity_subpixel = 0.0;
  quiet.kinect.depth_bias = 0.0;
  EXPECT_LT(planeResidual(renderFrame(wallAt(3.0), kFacingX, quiet, 3), quiet.intrinsics, 270, 370, 190, 290), 0.0005);
}

// Neighbours share their noise as a real Kinect's do: the correlation of the depth errors of
// pixels L apart is the kernel's, exp(-L^2 / (4 sigma^2)), along the rows and the columns; turned
// off, neighbours are independent.
TEST(SensorModel, AxialNoiseIsCorrelatedBetweenNeighbours)
{
  SimulatedCameraSettings settings;
  // A wall facing the camera at 2 m, continuous and unbiased: the error is the depth less 2 m.
  settings.kinect.disparity_subpixel = 0.0;
  settings.kinect.depth_bias = 0.0;
  const auto correlation = [](const RenderedFrame& frame, int du, int dv) {
    double sum = 0.0, squares = 0.0;
    int pairs = 0, points = 0;
    for (int v = 140; v < 340; ++v)
      for (int u = 220; u < 420; ++u)
      {
        const double error = depthAt(frame, u, v) / 1000.0 - 2.0;
        squares += error * error;
        ++points;
        sum += error * (depthAt(frame, u + du, v + dv) / 1000.0 - 2.0);
        ++pairs;
      }
    return (sum / pairs) / (squares / points);
  };
  const RenderedFrame frame = renderFrame(wallAt(2.0), kFacingX, settings, 3);
  const double su = settings.kinect.noise_correlation_u_px, sv = settings.kinect.noise_correlation_v_px;
  for (const int lag : {1, 2, 4})
  {
    const double along_rows = correlation(frame, lag, 0), along_columns = correlation(frame, 0, lag);
    const double expected_u = std::exp(-lag * lag / (4.0 * su * su)), expected_v = std::exp(-lag * lag / (4.0 * sv * sv));
    std::printf("lag %d px: correlation %.3f along the rows (kernel %.3f), %.3f along the columns (%.3f)\n", lag,
                along_rows, expected_u, along_columns, expected_v);
    EXPECT_NEAR(along_rows, expected_u, 0.05) << "lag " << lag;
    EXPECT_NEAR(along_columns, expected_v, 0.05) << "lag " << lag;
  }
  // The correlation keeps the noise's size.
  const double sigma = kinectAxialSigma(settings.kinect, 2.0, 0.0);
  EXPECT_NEAR(planeResidual(frame, settings.intrinsics, 220, 420, 140, 340), sigma, 0.1 * sigma);

  SimulatedCameraSettings independent = settings;
  independent.kinect.noise_correlation_u_px = independent.kinect.noise_correlation_v_px = 0.0;
  const RenderedFrame white = renderFrame(wallAt(2.0), kFacingX, independent, 3);
  EXPECT_NEAR(correlation(white, 1, 0), 0.0, 0.03);
  EXPECT_NEAR(correlation(white, 0, 1), 0.0, 0.03);
  EXPECT_NEAR(planeResidual(white, independent.intrinsics, 220, 420, 140, 340), sigma, 0.1 * sigma);
}

TEST(SensorModel, NothingOutsideTheWorkingRange)
{
  const SimulatedCameraSettings settings;
  EXPECT_EQ(depthAt(renderFrame(wallAt(4.8), kFacingX, settings), 320, 240), 0);
  EXPECT_EQ(depthAt(renderFrame(wallAt(0.4), kFacingX, settings), 320, 240), 0);
  const RenderedFrame room = renderFrame(makeIndoorRoom(1), scriptedCameraPose(4.0), settings, 4);
  for (const uint16_t d : room.depth_mm)
    ASSERT_TRUE(d == 0 || (d >= 500 && d <= 4500)) << d;
}

// The projector 7.5 cm to the right of the IR camera cannot light the wall just left of the
// pillar: 525 px * 0.075 m * (1/1.5 - 1/3) / m = 13 px of shadow there, none on the right.
TEST(SensorModel, ProjectorShadowFallsLeftOfAForegroundEdge)
{
  const SimulatedScene scene = pillarBeforeWall();
  const SimulatedCameraSettings settings;
  const RenderedFrame ideal = renderFrame(scene, kFacingX, withModel(NoiseModel::ideal));
  const RenderedFrame frame = renderFrame(scene, kFacingX, settings, 2);
  const int left_edge = firstColumnNearer(ideal, 240, 2000);
  ASSERT_NEAR(left_edge, 320 - 105, 2);
  int right_edge = left_edge;
  while (depthAt(ideal, right_edge + 1, 240) < 2000)
    ++right_edge;
  const double expected_width = settings.intrinsics.fx * 0.075 * (1.0 / 1.5 - 1.0 / 3.0);
  int shadow_left = 0, missing_right = 0, rows = 0;
  for (int v = 40; v < 440; v += 5, ++rows)
  {
    for (int u = left_edge - static_cast<int>(expected_width) + 1; u < left_edge - 1; ++u)
      shadow_left += depthAt(frame, u, v) == 0;
    for (int u = right_edge + 2; u < right_edge + expected_width - 1; ++u)
      missing_right += depthAt(frame, u, v) == 0;
    // Past the shadow's width the wall reads again.
    EXPECT_GT(depthAt(frame, left_edge - static_cast<int>(expected_width) - 3, v), 0) << v;
  }
  const int strip = rows * (static_cast<int>(expected_width) - 2);
  EXPECT_GT(shadow_left, 0.97 * strip);
  EXPECT_LT(missing_right, 0.05 * strip);

  SimulatedCameraSettings no_projector = settings;
  no_projector.kinect.projector_baseline = 0.0;
  const RenderedFrame lit = renderFrame(scene, kFacingX, no_projector, 2);
  int missing = 0;
  for (int u = left_edge - 11; u < left_edge - 2; ++u)
    missing += depthAt(lit, u, 240) == 0;
  EXPECT_EQ(missing, 0);
}

// Edges are ragged and partly missing; a flat wall away from them is not.
TEST(SensorModel, DepthDiscontinuitiesLoseAndShiftPixels)
{
  const SimulatedScene scene = pillarBeforeWall();
  SimulatedCameraSettings settings;
  settings.kinect.projector_baseline = 0.0;
  const RenderedFrame ideal = renderFrame(scene, kFacingX, withModel(NoiseModel::ideal));
  const RenderedFrame frame = renderFrame(scene, kFacingX, settings, 2);
  int right_edge = firstColumnNearer(ideal, 240, 2000);
  while (depthAt(ideal, right_edge + 1, 240) < 2000)
    ++right_edge;
  int lost = 0, swapped = 0, rows = 0;
  for (int v = 20; v < 460; ++v, ++rows)
  {
    // The pillar's last column and the wall's first.
    for (int u = right_edge; u <= right_edge + 1; ++u)
    {
      const int d = depthAt(frame, u, v), truth = depthAt(ideal, u, v);
      lost += d == 0;
      swapped += d > 0 && std::abs(d - truth) > 500;
    }
  }
  const double edge_pixels = 2.0 * rows;
  std::printf("edge pixels: %.0f%% lost, %.0f%% read the other side\n", 100 * lost / edge_pixels,
              100 * swapped / edge_pixels);
  EXPECT_NEAR(lost / edge_pixels, settings.kinect.edge_dropout, 0.08);
  EXPECT_GT(swapped / edge_pixels, 0.1);
  EXPECT_LT(swapped / edge_pixels, 0.5);
}

TEST(SensorModel, DarkSurfacesLoseMoreDepth)
{
  const SimulatedCameraSettings settings;
  auto lost = [&settings](float albedo) {
    const RenderedFrame frame = renderFrame(wallAt(2.0, albedo), kFacingX, settings, 1);
    return std::count(frame.depth_mm.begin(), frame.depth_mm.end(), 0) / static_cast<double>(frame.depth_mm.size());
  };
  const double black = lost(0.05f), grey = lost(0.15f), light = lost(0.7f);
  std::printf("depth lost on a wall at 2 m: albedo 0.05 %.0f%%, 0.15 %.0f%%, 0.7 %.1f%%\n", 100 * black, 100 * grey,
              100 * light);
  const KinectSensorSettings& kinect = settings.kinect;
  EXPECT_NEAR(black, kinect.dark_dropout * (1.0 - 0.05 / kinect.dark_albedo), 0.03);
  EXPECT_NEAR(grey, kinect.dark_dropout * (1.0 - 0.15 / kinect.dark_albedo), 0.03);
  EXPECT_LT(light, 0.001);
}

// A fixed field per camera seed: a few millimetres at 2 m, smooth, larger in the corners.
TEST(SensorModel, DepthBiasIsSmoothAndAFewMillimetres)
{
  const SimulatedCameraSettings settings;
  double max_bias = 0.0, max_step = 0.0, corners = 0.0, middle = 0.0;
  for (int v = 0; v < 480; v += 4)
    for (int u = 0; u < 640; u += 4)
    {
      const double bias = kinectDepthBias(settings, u, v, 2.0);
      max_bias = std::max(max_bias, std::abs(bias));
      max_step = std::max(max_step, std::abs(kinectDepthBias(settings, u + 1, v, 2.0) - bias));
      max_step = std::max(max_step, std::abs(kinectDepthBias(settings, u, v + 1, 2.0) - bias));
    }
  for (const auto& corner : {Eigen::Vector2d(10, 10), Eigen::Vector2d(630, 10), Eigen::Vector2d(10, 470),
                             Eigen::Vector2d(630, 470)})
    corners += std::abs(kinectDepthBias(settings, corner.x(), corner.y(), 2.0)) / 4.0;
  middle = std::abs(kinectDepthBias(settings, 320, 240, 2.0));
  std::printf("depth bias at 2 m: max %.2f mm, corners %.2f mm, middle %.2f mm, max step %.4f mm/px\n",
              1000 * max_bias, 1000 * corners, 1000 * middle, 1000 * max_step);
  EXPECT_GT(max_bias, 0.002);
  EXPECT_LE(max_bias, 1.3 * settings.kinect.depth_bias);
  EXPECT_GT(corners, 1.5 * middle);
  EXPECT_LT(max_step, 0.0001);
  // It grows with z^2, as an error in disparity does.
  EXPECT_NEAR(kinectDepthBias(settings, 600, 50, 3.0), 9.0 * kinectDepthBias(settings, 600, 50, 1.0), 1e-12);
  SimulatedCameraSettings other = settings;
  other.seed = 2;
  EXPECT_NE(kinectDepthBias(other, 600, 50, 1.0), kinectDepthBias(settings, 600, 50, 1.0));

  // In the image: a wall at 1 m without the random errors reads 1 m plus the bias (a quarter of
  // the bias at 2 m).
  SimulatedCameraSettings quiet = settings;
  quiet.kinect.axial_sigma = quiet.kinect.angle_sigma = quiet.kinect.disparity_subpixel = 0.0;
  const RenderedFrame frame = renderFrame(wallAt(1.0), kFacingX, quiet, 1);
  for (const auto& pixel : {Eigen::Vector2i(320, 240), Eigen::Vector2i(20, 20), Eigen::Vector2i(600, 450)})
  {
    const double ray_depth = 1.0;  // the wall is perpendicular to the optical axis
    EXPECT_NEAR(depthAt(frame, pixel.x(), pixel.y()) / 1000.0,
                ray_depth + kinectDepthBias(quiet, pixel.x(), pixel.y(), ray_depth), 0.0006);
  }
}

// Turning at 60 deg/s, each row is exposed at its own time over the 30 ms readout: a vertical
// edge leans, each row where a still camera at that row's time sees it.
TEST(SensorModel, RollingShutterSkewsAVerticalEdgeUnderRotation)
{
  const SimulatedScene scene = pillarBeforeWall();
  SimulatedCameraSettings settings = withModel(NoiseModel::kinect);
  settings.kinect.projector_baseline = 0.0;
  settings.kinect.edge_dropout = 0.0;
  settings.kinect.lateral_sigma_px = 0.0;
  const double rate = 60.0 * kDegToRad;
  const auto pose_at = [rate](double t) {
    Isometry pose = kFacingX;
    pose.linear() = Eigen::AngleAxisd(rate * t, Eigen::Vector3d::UnitZ()).toRotationMatrix() * pose.linear();
    return pose;
  };
  const RenderedFrame frame = renderFrame(scene, pose_at, settings, 1);
  const int top = firstColumnNearer(frame, 40, 2000), bottom = firstColumnNearer(frame, 440, 2000);
  // Rows 40 and 440 are 400 / 480 of the readout apart.
  const double expected = settings.intrinsics.fx * rate * settings.kinect.readout_time * 400.0 / 480.0;
  std::printf("rolling shutter: edge at column %d in row 40, %d in row 440 (expected skew %.1f px)\n", top, bottom,
              expected);
  EXPECT_NEAR(std::abs(top - bottom), expected, 0.15 * expected);
  for (const int v : {40, 240, 440})
  {
    const double row_time = settings.kinect.readout_time * ((v + 0.5) / 480.0 - 0.5);
    const RenderedFrame still = renderFrame(scene, pose_at(row_time), settings, 1);
    EXPECT_NEAR(firstColumnNearer(frame, v, 2000), firstColumnNearer(still, v, 2000), 1) << "row " << v;
  }
  // A global shutter keeps it straight.
  settings.kinect.readout_time = 0.0;
  const RenderedFrame global = renderFrame(scene, pose_at, settings, 1);
  EXPECT_NEAR(firstColumnNearer(global, 40, 2000), firstColumnNearer(global, 440, 2000), 1);
}

// The color image is the one a still camera takes color_offset after the depth image.
TEST(SensorModel, ColorIsTakenOffTheDepthImagesTime)
{
  const SimulatedScene scene = makeIndoorRoom(1);
  SimulatedCameraSettings settings;
  settings.kinect.readout_time = 0.0;
  const auto pose_at = [](double t) { return simulatedCameraPose(SimulatedPath::fast_rotation, 6.0 + t); };
  const RenderedFrame moving = renderFrame(scene, pose_at, settings, 9);
  const RenderedFrame at_depth_time = renderFrame(scene, pose_at(0.0), settings, 9);
  const RenderedFrame at_color_time = renderFrame(scene, pose_at(settings.kinect.color_offset), settings, 9);
  EXPECT_EQ(moving.depth_mm, at_depth_time.depth_mm);
  EXPECT_EQ(moving.rgb, at_color_time.rgb);
  EXPECT_NE(moving.rgb, at_depth_time.rgb);
  EXPECT_GE(settings.kinect.color_offset, 0.01);
  EXPECT_LE(settings.kinect.color_offset, 0.03);
}

TEST(SensorModel, MovingRendersRepeatAndIgnoreThreads)
{
  const SimulatedScene scene = makeIndoorRoom(1);
  SimulatedCameraSettings settings;
  settings.num_threads = 1;
  const auto pose_at = [](double t) { return simulatedCameraPose(SimulatedPath::desk_sweep, 5.0 + t); };
  const RenderedFrame single = renderFrame(scene, pose_at, settings, 150);
  settings.num_threads = 3;
  const RenderedFrame threaded = renderFrame(scene, pose_at, settings, 150);
  EXPECT_EQ(single.depth_mm, threaded.depth_mm);
  EXPECT_EQ(single.rgb, threaded.rgb);
  EXPECT_NE(renderFrame(scene, pose_at, settings, 151).depth_mm, single.depth_mm);
}

// Each path: smooth, periodic, in the room, every view constraining six degrees of freedom (the
// loop's lower bound, kMinConditioning of test_simulated_scene), with the hand's shake.
TEST(SensorModel, EveryPathIsSmoothAndWellConditioned)
{
  const SimulatedScene scene = makeIndoorRoom(1);
  const SimulatedCameraSettings settings;
  for (const SimulatedPath path : {SimulatedPath::loop, SimulatedPath::desk_sweep, SimulatedPath::fast_rotation})
  {
    const double period = simulatedPathDuration(path);
    const Isometry start = simulatedCameraPose(path, 0.0, NoiseModel::basic);
    const Isometry end = simulatedCameraPose(path, period, NoiseModel::basic);
    EXPECT_LT((start.translation() - end.translation()).norm(), 1e-9) << simulatedPathName(path);
    EXPECT_TRUE(start.linear().isApprox(end.linear(), 1e-9)) << simulatedPathName(path);
    double worst = 1e9, worst_t = 0.0, max_turn = 0.0, max_speed = 0.0, max_shake = 0.0;
    const double dt = 1.0 / 30.0;
    for (double t = 0.0; t < period; t += dt)
    {
      const Isometry a = simulatedCameraPose(path, t), b = simulatedCameraPose(path, t + dt);
      const Eigen::Vector3d p = a.translation();
      EXPECT_LT(std::abs(p.x()), 2.9);
      EXPECT_LT(std::abs(p.y()), 2.4);
      EXPECT_GT(p.z(), 1.0);
      EXPECT_LT(p.z(), 1.7);
      max_speed = std::max(max_speed, (b.translation() - a.translation()).norm() / dt);
      max_turn = std::max(max_turn, Eigen::AngleAxisd(a.linear().transpose() * b.linear()).angle() / kDegToRad / dt);
      const Isometry steady = simulatedCameraPose(path, t, NoiseModel::ideal);
      max_shake = std::max(max_shake, Eigen::AngleAxisd(steady.linear().transpose() * a.linear()).angle() / kDegToRad);
      if (std::fmod(t + 1e-9, 0.2) < dt)
      {
        const double conditioning = viewConditioning(scene, a, settings);
        if (conditioning < worst)
        {
          worst = conditioning;
          worst_t = t;
        }
      }
    }
    std::printf("%s: %.0f s, max speed %.2f m/s, max turn %.0f deg/s, shake up to %.2f deg, worst conditioning "
                "%.3f at %.1f s\n",
                simulatedPathName(path), period, max_speed, max_turn, max_shake, worst, worst_t);
    // The desk's views (table top, wall, boxes) measured 0.041 at worst, the others 0.053.
    EXPECT_GE(worst, path == SimulatedPath::desk_sweep ? 0.035 : 0.045) << simulatedPathName(path) << " at " << worst_t;
    EXPECT_GT(max_shake, 0.3);
    EXPECT_LT(max_shake, 1.2);
    EXPECT_LT(max_speed, 0.8);
    if (path == SimulatedPath::fast_rotation)
    {
      EXPECT_GT(max_turn, 80.0);
      EXPECT_LT(max_turn, 115.0);
    }
    else
      EXPECT_LT(max_turn, 50.0);
  }
  // Without the shake the loop is the scripted loop.
  for (double t = 0.0; t < 30.0; t += 0.7)
  {
    EXPECT_TRUE(simulatedCameraPose(SimulatedPath::loop, t, NoiseModel::basic).isApprox(scriptedCameraPose(t), 0.0));
  }
}

// The desk sweep stays 0.8-1.5 m from what it looks at.
TEST(SensorModel, DeskSweepLooksAtTheTableFromArmsLength)
{
  const SimulatedScene scene = makeIndoorRoom(1);
  for (double t = 0.0; t < simulatedPathDuration(SimulatedPath::desk_sweep); t += 0.5)
  {
    const Isometry pose = simulatedCameraPose(SimulatedPath::desk_sweep, t);
    const double center = castRay(scene, pose.translation(), pose.linear().col(2));
    EXPECT_GT(center, 0.8) << t;
    EXPECT_LT(center, 1.5) << t;
  }
}

int main(int argc, char** argv)
{
  testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}
