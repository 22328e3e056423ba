// The depth correction (depth_correction.h): learned from simulated Kinect views of a flat wall,
// it matches the camera's own bias field less its affine part; a camera without a bias learns
// none; a view that is not a wall is left out; depthToCloud applies it, also into a cloud it
// reuses; the file round-trips and the depth_to_cloud parameter reads it.
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <string>
#include <vector>

#include <Eigen/Dense>
#include <gtest/gtest.h>

#include <kinect_mapping/depth_correction.h>
#include <kinect_mapping/depth_to_cloud.h>
#include <kinect_mapping/parameters.h>
#include <kinect_mapping/sim/simulated_scene.h>

using namespace kinect_mapping;

namespace
{
DepthImageView viewOf(const RenderedFrame& frame)
{
  DepthImageView view;
  view.data = reinterpret_cast<const uint8_t*>(frame.depth_mm.data());
  view.width = frame.width;
  view.height = frame.height;
  view.step = frame.width * 2;
  return view;
}

// The correction learned from `frames` views along one period of calibrationWallPose.
// Views of the wall a test learns from, spread over its path: the Kinect model's noise is
// correlated between neighbouring pixels, so a view holds fewer independent readings than pixels
// (120 views learn the field to a correlation of 0.955, 240 to 0.975, 400 to 0.984).
constexpr int kWallViews = 240;

DepthCorrection learnFromWall(const SimulatedCameraSettings& camera, int frames, size_t* used = nullptr)
{
  const SimulatedScene wall = makeCalibrationWall(camera.seed);
  DepthCalibration calibration;
  RenderedFrame frame;
  for (int i = 0; i < frames; ++i)
  {
    const double t = i * calibrationWallDuration() / frames;
    renderFrame(wall, calibrationWallPose(t), camera, static_cast<unsigned>(i), &frame);
    calibration.addFrame(viewOf(frame), camera.intrinsics);
  }
  DepthCorrection correction;
  std::string error;
  EXPECT_TRUE(calibration.result(&correction, &error)) << error;
  if (used) *used = calibration.framesUsed();
  return correction;
}

// The camera's true inverse-depth offset at each cell centre (the bias is k z^2, so 1/z' = 1/z - k
// and the correction is +k), less its least-squares affine part.
std::vector<double> trueOffsetsWithoutAffine(const SimulatedCameraSettings& camera, const DepthCorrection& grid)
{
  const int n = grid.grid_columns * grid.grid_rows;
  std::vector<double> offsets(n);
  Eigen::MatrixXd basis(n, 3);
  Eigen::VectorXd values(n);
  for (int y = 0; y < grid.grid_rows; ++y)
    for (int x = 0; x < grid.grid_columns; ++x)
    {
      const double u = (x + 0.5) * grid.image_width / grid.grid_columns - 0.5;
      const double v = (y + 0.5) * grid.image_height / grid.grid_rows - 0.5;
      const int i = y * grid.grid_columns + x;
      values(i) = kinectDepthBias(camera, u, v, 1.0);
      basis.row(i) << 1.0, u, v;
    }
  const Eigen::Vector3d affine = basis.colPivHouseholderQr().solve(values);
  const Eigen::VectorXd rest = values - basis * affine;
  for (int i = 0; i < n; ++i) offsets[i] = rest(i);
  return offsets;
}

double rms(const std::vector<float>& values)
{
  double squares = 0.0;
  for (const float value : values) squares += double(value) * value;
  return std::sqrt(squares / values.size());
}

// A 4 x 2 camera and a correction of two cells across it, 0.01 and 0.03 in inverse depth.
CameraIntrinsics smallCamera()
{
  CameraIntrinsics intrinsics;
  intrinsics.width = 4;
  intrinsics.height = 2;
  intrinsics.cx = 1.5;
  intrinsics.cy = 0.5;
  return intrinsics;
}

DepthCorrection twoCellCorrection()
{
  DepthCorrection correction;
  correction.image_width = 4;
  correction.image_height = 2;
  correction.grid_columns = 2;
  correction.grid_rows = 1;
  correction.inverse_depth_offset = {0.01f, 0.03f};
  return correction;
}

DepthImageView smallView(const std::vector<uint16_t>& depth_mm)
{
  DepthImageView view;
  view.data = reinterpret_cast<const uint8_t*>(depth_mm.data());
  view.width = 4;
  view.height = 2;
  view.step = 8;
  return view;
}
}  // namespace

TEST(DepthCorrection, LearnsTheKinectBiasFieldFromViewsOfAWall)
{
  SimulatedCameraSettings camera;
  camera.seed = 3;
  size_t used = 0;
  const DepthCorrection correction = learnFromWall(camera, kWallViews, &used);
  EXPECT_EQ(used, static_cast<size_t>(kWallViews));
  ASSERT_TRUE(isValid(correction));
  const std::vector<double> truth = trueOffsetsWithoutAffine(camera, correction);
  double dot = 0.0, truth_squares = 0.0, learned_squares = 0.0, error_squares = 0.0;
  for (size_t i = 0; i < truth.size(); ++i)
  {
    const double learned = correction.inverse_depth_offset[i];
    dot += learned * truth[i];
    truth_squares += truth[i] * truth[i];
    learned_squares += learned * learned;
    error_squares += (learned - truth[i]) * (learned - truth[i]);
  }
  std::printf("learned field: correlation %.3f with the true one, %.2f of its size, error %.2f of its RMS %.2e 1/m\n",
              dot / std::sqrt(truth_squares * learned_squares), dot / truth_squares,
              std::sqrt(error_squares / truth_squares), std::sqrt(truth_squares / truth.size()));
  // The field less its affine part is about 1.5e-4 1/m RMS (0.6 mm at 2 m): learned to within a
  // quarter of it.
  EXPECT_GT(std::sqrt(truth_squares / truth.size()), 1e-4);
  EXPECT_GT(dot / std::sqrt(truth_squares * learned_squares), 0.96);
  EXPECT_NEAR(dot / truth_squares, 1.0, 0.1);
  EXPECT_LT(std::sqrt(error_squares / truth_squares), 0.25);
}

TEST(DepthCorrection, ACameraWithoutABiasLearnsNone)
{
  SimulatedCameraSettings camera;
  camera.seed = 3;
  camera.kinect.depth_bias = 0.0;
  const DepthCorrection correction = learnFromWall(camera, kWallViews);
  std::printf("learned from a camera without a bias: %.2e 1/m RMS\n", rms(correction.inverse_depth_offset));
  // A quarter of what the biased camera learns (1.5e-4), left from the noise.
  EXPECT_LT(rms(correction.inverse_depth_offset), 3.8e-5);
}

TEST(DepthCorrection, AViewOfTheRoomIsNotAWallAndIsLeftOut)
{
  SimulatedCameraSettings camera;
  const RenderedFrame frame = renderFrame(makeIndoorRoom(1), scriptedCameraPose(0.0), camera, 0);
  DepthCalibration calibration;
  const DepthCalibrationFrame result = calibration.addFrame(viewOf(frame), camera.intrinsics);
  EXPECT_FALSE(result.used) << "plane fraction " << result.plane_fraction;
  EXPECT_NE(result.reason.find("not a view of a flat wall"), std::string::npos) << result.reason;
  EXPECT_EQ(calibration.framesUsed(), 0u);
  DepthCorrection correction;
  std::string error;
  EXPECT_FALSE(calibration.result(&correction, &error));
  EXPECT_NE(error.find("0 wall views used"), std::string::npos) << error;
}

TEST(DepthCorrection, DepthToCloudAddsTheOffsetToTheInverseDepth)
{
  CameraIntrinsics intrinsics = smallCamera();
  const std::vector<uint16_t> depth_mm(8, 2000);
  DepthImageView view = smallView(depth_mm);
  DepthToCloudSettings settings;
  settings.depth_correction_table = makeDepthCorrectionTable(twoCellCorrection());
  std::string error;
  const Cloud::Ptr cloud = depthToCloud(view, intrinsics, settings, nullptr, &error);
  ASSERT_TRUE(cloud) << error;
  // Columns 0 and 3 sit on the two cell centres' far sides (clamped), 1 and 2 between them.
  EXPECT_NEAR(cloud->points[0].z, 1.0 / (0.5 + 0.01), 1e-6);
  EXPECT_NEAR(cloud->points[3].z, 1.0 / (0.5 + 0.03), 1e-6);
  EXPECT_NEAR(cloud->points[1].z, 1.0 / (0.5 + 0.015), 1e-6);
  EXPECT_NEAR(cloud->points[5].z, 1.0 / (0.5 + 0.015), 1e-6);
  EXPECT_NEAR(cloud->points[1].x, (1 - 1.5) * cloud->points[1].z / intrinsics.fx, 1e-7);

  // An image of twice the size is corrected at the same relative positions.
  std::vector<uint16_t> larger_mm(32, 2000);
  view.data = reinterpret_cast<const uint8_t*>(larger_mm.data());
  view.width = 8;
  view.height = 4;
  view.step = 16;
  intrinsics.width = 8;
  intrinsics.height = 4;
  const Cloud::Ptr larger = depthToCloud(view, intrinsics, settings, nullptr, &error);
  ASSERT_TRUE(larger) << error;
  EXPECT_NEAR(larger->points[0].z, 1.0 / (0.5 + 0.01), 1e-6);
  EXPECT_NEAR(larger->points[7].z, 1.0 / (0.5 + 0.03), 1e-6);
}

// The pipeline converts every frame into one cloud: a pixel valid in one frame and not in the next,
// and the corrected depth, must come out as a fresh conversion gives them, however many threads
// share the rows.
TEST(DepthCorrection, AReusedCloudHoldsWhatAFreshOneWould)
{
  CameraIntrinsics intrinsics = smallCamera();
  DepthToCloudSettings settings;
  settings.depth_correction_table = makeDepthCorrectionTable(twoCellCorrection());
  const std::vector<uint16_t> first = {1000, 2000, 3000, 0, 1500, 2500, 0, 900};
  const std::vector<uint16_t> second = {0, 2100, 0, 1200, 1600, 0, 3100, 950};
  Cloud reused;
  std::string error;
  ASSERT_TRUE(depthToCloud(smallView(first), intrinsics, settings, nullptr, &reused, &error)) << error;
  ASSERT_TRUE(depthToCloud(smallView(second), intrinsics, settings, nullptr, &reused, &error)) << error;
  // The fresh one on one thread, where the reused one's rows were split between two.
  DepthToCloudSettings one_thread = settings;
  one_thread.num_threads = 1;
  ASSERT_EQ(settings.num_threads, 2);
  const Cloud::Ptr fresh = depthToCloud(smallView(second), intrinsics, one_thread, nullptr, &error);
  ASSERT_TRUE(fresh) << error;
  ASSERT_EQ(reused.size(), fresh->size());
  EXPECT_EQ(reused.width, 4u);
  EXPECT_EQ(reused.height, 2u);
  for (size_t i = 0; i < fresh->size(); ++i)
  {
    const Point& a = reused.points[i];
    const Point& b = fresh->points[i];
    EXPECT_EQ(std::isnan(a.z), std::isnan(b.z)) << "pixel " << i;
    if (!std::isnan(b.z))
    {
      EXPECT_EQ(a.getVector4fMap(), b.getVector4fMap()) << "pixel " << i;
    }
    EXPECT_EQ(a.rgba, b.rgba) << "pixel " << i;
  }
  EXPECT_TRUE(std::isnan(reused.points[0].z));  // valid in the first frame, not in the second

  // A wrong image leaves the cloud as it was and says why.
  intrinsics.width = 5;
  EXPECT_FALSE(depthToCloud(smallView(second), intrinsics, settings, nullptr, &reused, &error));
  EXPECT_NE(error.find("camera_info"), std::string::npos) << error;
  EXPECT_EQ(reused.size(), fresh->size());
}

TEST(DepthCorrection, FileRoundTripsAndABadFileIsReportedByTheParameter)
{
  DepthCorrection correction;
  correction.image_width = 640;
  correction.image_height = 480;
  correction.grid_columns = 3;
  correction.grid_rows = 2;
  correction.inverse_depth_offset = {1e-4f, -2e-4f, 3e-4f, 0.0f, 5e-5f, -1e-5f};
  const std::string path = testing::TempDir() + "depth_correction_test.yaml";
  std::string error;
  ASSERT_TRUE(writeDepthCorrection(path, correction, &error)) << error;
  DepthCorrection read;
  ASSERT_TRUE(readDepthCorrection(path, &read, &error)) << error;
  EXPECT_EQ(read.image_width, 640);
  EXPECT_EQ(read.grid_columns, 3);
  EXPECT_EQ(read.grid_rows, 2);
  EXPECT_EQ(read.inverse_depth_offset, correction.inverse_depth_offset);

  class Text : public ParameterSource
  {
  public:
    explicit Text(std::string path) : path_(std::move(path)) {}
    bool get(const std::string&, double*) const override { return false; }
    bool get(const std::string&, int*) const override { return false; }
    bool get(const std::string&, bool*) const override { return false; }
    bool get(const std::string& name, std::string* value) const override
    {
      if (name != "depth_correction") return false;
      *value = path_;
      return true;
    }
    bool get(const std::string&, std::vector<double>*) const override { return false; }

  private:
    std::string path_;
  };
  DepthToCloudSettings settings;
  EXPECT_TRUE(readDepthToCloudSettings(Text(path), &settings).empty());
  ASSERT_TRUE(settings.depth_correction_table);
  EXPECT_EQ(settings.depth_correction_table->pixel_offsets.size(), 640u * 480u);

  const std::string bad = testing::TempDir() + "not_a_depth_correction.yaml";
  std::ofstream(bad) << "%YAML:1.0\n---\nsomething: 1\n";
  const auto problems = readDepthToCloudSettings(Text(bad), &settings);
  ASSERT_EQ(problems.size(), 1u);
  EXPECT_NE(problems[0].find("is not a depth correction"), std::string::npos) << problems[0];
  EXPECT_NE(problems[0].find("keeping " + path), std::string::npos) << problems[0];
  EXPECT_EQ(settings.depth_correction, path);

  DepthToCloudSettings fresh;
  const auto missing = readDepthToCloudSettings(Text(testing::TempDir() + "no_such_file.yaml"), &fresh);
  ASSERT_EQ(missing.size(), 1u);
  EXPECT_NE(missing[0].find("the depth is used uncorrected"), std::string::npos) << missing[0];
  EXPECT_FALSE(fresh.depth_correction_table);
  std::remove(path.c_str());
  std::remove(bad.c_str());
}

int main(int argc, char** argv)
{
  testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}
