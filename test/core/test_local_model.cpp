// The odometry's local model: bounded in memory however long the path, one point per voxel at the
// mean of the keyframes' points in it, and in the frame asked for.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>

#include <kinect_mapping/local_model.h>
#include <kinect_mapping/sim/path.h>

#include "../../src/core/radix_sort.h"

using namespace kinect_mapping;

namespace
{
// A wall `depth` ahead of the camera, 1 m x 1 m at 1 cm spacing, its depth noisy by `sigma` (m).
CloudNormal noisyWall(double sigma, unsigned seed, float depth = 2.0f)
{
  std::mt19937 random(seed);
  std::normal_distribution<float> noise(0.f, static_cast<float>(sigma));
  CloudNormal cloud;
  for (int i = 0; i < 100; ++i)
    for (int j = 0; j < 100; ++j)
    {
      PointNormal p;
      p.x = -0.5f + 0.01f * i + 0.005f;
      p.y = -0.5f + 0.01f * j + 0.005f;
      p.z = depth + noise(random);
      p.normal_x = 0.f;
      p.normal_y = 0.f;
      p.normal_z = -1.f;
      cloud.push_back(p);
    }
  return cloud;
}

double rmsDepthError(const CloudNormal& cloud, double depth)
{
  double sum = 0.0;
  for (const PointNormal& p : cloud.points) sum += (p.z - depth) * (p.z - depth);
  return std::sqrt(sum / std::max<size_t>(cloud.size(), 1));
}
}  // namespace

// The fused model's voxel sort: the order std::stable_sort gives, on keys that share their high
// bytes (one room's voxels) and on keys that differ in every byte.
TEST(LocalModel, RadixSortIsStableSort)
{
  std::mt19937_64 random(7);
  for (const uint64_t mask : {uint64_t{0x3FF}, ~uint64_t{0}})
  {
    std::vector<std::pair<uint64_t, int>> items;
    for (int i = 0; i < 5000; ++i) items.emplace_back((random() & mask) | (uint64_t{42} << 50), i);
    for (int i = 0; i < 500; ++i) items.push_back({items[random() % items.size()].first, 5000 + i});
    std::vector<std::pair<uint64_t, int>> expected = items;
    std::stable_sort(expected.begin(), expected.end(),
                     [](const auto& a, const auto& b) { return a.first < b.first; });
    stableSortByKey(&items, [](const std::pair<uint64_t, int>& item) { return item.first; });
    EXPECT_EQ(items, expected);
  }
}

TEST(LocalModel, NamesParseBack)
{
  for (LocalModelType type : {LocalModelType::Keyframe, LocalModelType::Window, LocalModelType::Fused})
  {
    LocalModelType parsed = LocalModelType::Keyframe;
    ASSERT_TRUE(parseLocalModelType(toString(type), &parsed)) << toString(type);
    EXPECT_EQ(parsed, type);
  }
  LocalModelType unchanged = LocalModelType::Window;
  EXPECT_FALSE(parseLocalModelType("tsdf", &unchanged));
  EXPECT_EQ(unchanged, LocalModelType::Window);
}

// Five keyframes of one wall, each 1 mm nearer than the last, within one layer of voxels: fused,
// one point per voxel at the mean of the five, with the mean color of those that have one (one
// keyframe has none: all channels zero); side by side (window), all five walls.
TEST(LocalModel, FusedKeepsOnePointPerVoxelAtTheMeanOfItsObservations)
{
  LocalModelSettings fused_settings;
  fused_settings.type = LocalModelType::Fused;
  LocalModelSettings window_settings = fused_settings;
  window_settings.type = LocalModelType::Window;
  LocalModel fused(fused_settings), window(window_settings);
  for (int k = 0; k < 5; ++k)
  {
    Isometry T_odom_camera = Isometry::Identity();
    T_odom_camera.translation().z() = 0.0015 + 0.001 * k;
    CloudNormal wall = noisyWall(0.0, 1);
    for (PointNormal& p : wall.points)
    {
      p.r = k == 2 ? 0 : static_cast<uint8_t>(10 + 10 * k);
      p.g = k == 2 ? 0 : 100;
      p.b = 0;
    }
    fused.add(wall, T_odom_camera);
    window.add(wall, T_odom_camera);
  }
  const CloudNormal::Ptr fused_cloud = fused.cloudIn(Isometry::Identity());
  const CloudNormal::Ptr window_cloud = window.cloudIn(Isometry::Identity());
  EXPECT_EQ(window_cloud->size(), 5u * 10000u);
  ASSERT_EQ(fused_cloud->size(), 10000u);
  EXPECT_NEAR(rmsDepthError(*fused_cloud, 2.0035), 0.0, 1e-5);
  for (const PointNormal& p : fused_cloud->points)
  {
    ASSERT_NEAR(p.normal_z, -1.f, 1e-5f);
    ASSERT_EQ(p.r, 30) << "the mean of 10, 20, 40 and 50: the keyframe without color left out";
    ASSERT_EQ(p.g, 100);
    ASSERT_EQ(p.b, 0);
  }
}

// One wall seen from 1 m exactly and from 3 m 6 mm too far, in one layer of voxels: fused, it lies
// where the near view put it, as the depth noise says (weights 1 and 0.018); unweighted, half-way.
TEST(LocalModel, FusedWeighsEachViewByItsDepthNoise)
{
  for (bool weighted : {true, false})
  {
    LocalModelSettings settings;
    settings.depth_noise_weighting = weighted;
    LocalModel model(settings);
    Isometry T_odom_near = Isometry::Identity(), T_odom_far = Isometry::Identity();
    T_odom_near.translation().z() = 1.503;
    T_odom_far.translation().z() = -0.497;
    model.add(noisyWall(0.0, 1, 1.0f), T_odom_near);
    model.add(noisyWall(0.0, 1, 3.006f), T_odom_far);
    const CloudNormal::Ptr fused = model.cloudIn(Isometry::Identity());
    ASSERT_EQ(fused->size(), 10000u) << "weighted " << weighted;
    EXPECT_NEAR(rmsDepthError(*fused, weighted ? 2.5031 : 2.506), 0.0, 5e-5) << "weighted " << weighted;
  }
}

// The model is expressed in the camera frame asked for; points behind that camera are left out.
TEST(LocalModel, TheCloudIsInTheFrameAskedForWithoutWhatIsBehindTheCamera)
{
  LocalModel model{LocalModelSettings()};
  const CloudNormal wall = noisyWall(0.0, 1);
  Isometry T_odom_camera = Isometry::Identity();
  T_odom_camera.translation() = Eigen::Vector3d(0.0, 0.0, 1.0);
  model.add(wall, T_odom_camera);
  const CloudNormal::Ptr seen = model.cloudIn(Isometry::Identity());
  ASSERT_EQ(seen->size(), wall.size());
  EXPECT_NEAR(rmsDepthError(*seen, 3.0), 0.0, 1e-5);
  Isometry turned = Isometry::Identity();
  turned.linear() = Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitY()).toRotationMatrix();
  EXPECT_TRUE(model.cloudIn(turned)->empty()) << "the wall is behind a camera turned round";
}

// Ten minutes of the simulated loop with a keyframe every half second: the model never holds
// more than its `kept_keyframes`, nor keyframes farther than max_distance from the newest.
TEST(LocalModel, StaysWithinItsBoundOverTenMinutes)
{
  LocalModelSettings settings;
  settings.keyframes = 5;
  settings.kept_keyframes = 8;
  settings.max_distance = 0.5;
  LocalModel model(settings);
  const CloudNormal wall = noisyWall(0.002, 3);
  const size_t one_keyframe = wall.size() * sizeof(PointNormal);
  size_t largest = 0;
  for (double t = 0.0; t < 600.0; t += 0.5)
  {
    model.add(wall, scriptedCameraPose(t));
    ASSERT_LE(model.keyframes(), 8u) << t;
    largest = std::max(largest, model.bytes());
  }
  std::printf("largest model: %zu keyframes' worth, %.1f MB\n", largest / one_keyframe, largest / 1048576.0);
  EXPECT_LE(largest, 8 * one_keyframe + 8 * 4096);
  // A jump farther than max_distance leaves the newest keyframe alone.
  Isometry far = scriptedCameraPose(0.0);
  far.translation() += Eigen::Vector3d(5.0, 0.0, 0.0);
  model.add(wall, far);
  EXPECT_EQ(model.keyframes(), 1u);
  model.clear();
  EXPECT_EQ(model.keyframes(), 0u);
  EXPECT_EQ(model.bytes(), 0u);
}

// A camera that turned aside and back: of the kept keyframes with points in its view, the target
// takes the newest and the one facing its way (the first), not the most recent ones turned aside.
// Each keyframe's points carry its number as their red channel.
TEST(LocalModel, ATargetTakesTheKeyframesFacingTheNewestsWay)
{
  LocalModelSettings settings;
  settings.type = LocalModelType::Window;
  settings.keyframes = 2;
  settings.max_distance = 0.0;
  settings.view_margin_deg = 90.0;
  LocalModel model(settings);
  const auto turned = [](double degrees) {
    Isometry T = Isometry::Identity();
    T.linear() = Eigen::AngleAxisd(degrees * M_PI / 180.0, Eigen::Vector3d::UnitY()).toRotationMatrix();
    return T;
  };
  const double turns[] = {0.0, 15.0, 30.0, 45.0, 0.0};
  for (int k = 0; k < 5; ++k)
  {
    CloudNormal wall = noisyWall(0.0, 1);
    for (PointNormal& p : wall.points) p.r = static_cast<uint8_t>(k + 1);
    model.add(wall, turned(turns[k]));
  }
  const auto keyframesIn = [](const CloudNormal& cloud) {
    std::vector<int> found;
    for (const PointNormal& p : cloud.points)
      if (std::find(found.begin(), found.end(), p.r) == found.end()) found.push_back(p.r);
    std::sort(found.begin(), found.end());
    return found;
  };
  EXPECT_EQ(keyframesIn(*model.cloudIn(turned(0.0))), (std::vector<int>{1, 5}));

  // With room for all of them, every keyframe with points in view.
  settings.keyframes = 5;
  LocalModel all(settings);
  for (int k = 0; k < 5; ++k)
  {
    CloudNormal wall = noisyWall(0.0, 1);
    for (PointNormal& p : wall.points) p.r = static_cast<uint8_t>(k + 1);
    all.add(wall, turned(turns[k]));
  }
  EXPECT_EQ(keyframesIn(*all.cloudIn(turned(0.0))), (std::vector<int>{1, 2, 3, 4, 5}));
}

int main(int argc, char** argv)
{
  testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}

// What lies outside the newest keyframe's field of view, widened by view_margin_deg, is left out;
// 90 keeps everything in front of the camera. The newest keyframe, the 1 m wall at 2 m, sees
// 14 deg to each side: 10 deg more reaches a point 21.8 deg off the axis but not one 37 deg off.
TEST(LocalModel, LeavesOutWhatLiesBeyondTheNewestKeyframesView)
{
  CloudNormal aside;
  for (const float x : {0.8f, 1.5f})
  {
    PointNormal p;
    p.x = x;
    p.y = 0.f;
    p.z = 2.f;
    p.normal_x = p.normal_y = 0.f;
    p.normal_z = -1.f;
    aside.push_back(p);
  }
  const CloudNormal wall = noisyWall(0.0, 1);
  for (const LocalModelType type : {LocalModelType::Fused, LocalModelType::Window})
  {
    LocalModelSettings settings;
    settings.type = type;
    LocalModel margin10(settings);
    settings.view_margin_deg = 90.0;
    LocalModel everything(settings);
    for (LocalModel* model : {&margin10, &everything})
    {
      model->add(aside, Isometry::Identity());
      model->add(wall, Isometry::Identity());
    }
    const CloudNormal::Ptr culled = margin10.cloudIn(Isometry::Identity());
    ASSERT_EQ(culled->size(), wall.size() + 1) << toString(type);
    EXPECT_TRUE(std::any_of(culled->points.begin(), culled->points.end(),
                            [](const PointNormal& p) { return std::fabs(p.x - 0.8f) < 1e-5f; }))
        << toString(type) << ": the point 21.8 deg off the axis";
    EXPECT_EQ(everything.cloudIn(Isometry::Identity())->size(), wall.size() + 2) << toString(type);
  }
}
