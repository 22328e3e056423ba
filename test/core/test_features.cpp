// Keypoints and descriptors on a real Kinect frame.
#include <chrono>
#include <cstdio>
#include <limits>

#include <gtest/gtest.h>
#include <pcl/common/transforms.h>
#include <pcl/filters/voxel_grid.h>
#include <pcl/io/pcd_io.h>
#include <pcl/kdtree/kdtree_flann.h>

#include <kinect_mapping/features.h>
#include <kinect_mapping/normals.h>

#include "test_data.h"

namespace km = kinect_mapping;
using km::test::dataPath;

namespace
{
constexpr double kVoxel = 0.01;

/// The milk table-top scene at 1 cm, with normals.
const km::CloudNormal& scene()
{
  static const km::CloudNormal::Ptr cloud = [] {
    auto raw = std::make_shared<km::Cloud>();
    if (pcl::io::loadPCDFile(dataPath("pcl/objects/milk_cartoon_all_small_clorox.pcd"), *raw) != 0)
      return std::make_shared<km::CloudNormal>();
    pcl::VoxelGrid<km::Point> grid;
    grid.setInputCloud(raw);
    grid.setLeafSize(kVoxel, kVoxel, kVoxel);
    km::Cloud down;
    grid.filter(down);
    return km::computeNormals(down, km::NormalSettings());
  }();
  return *cloud;
}

km::FeatureSet features(km::KeypointType keypoints, km::DescriptorType descriptors, double keypoint_radius = 0.0)
{
  km::FeatureSettings settings;
  settings.keypoint_radius = keypoint_radius;
  if (keypoint_radius > 0.0) settings.max_keypoints = 1 << 20;
  settings.voxel_size = kVoxel;
  settings.keypoint_type = keypoints;
  settings.descriptor_type = descriptors;
  const auto start = std::chrono::steady_clock::now();
  km::FeatureSet set = km::computeFeatures(scene(), settings);
  std::printf("[scene %zu points] %s/%s: %zu keypoints in %.1f ms\n", scene().size(),
              km::toString(keypoints).c_str(), km::toString(descriptors).c_str(), set.keypoints.size(),
              std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count());
  return set;
}

/// Every keypoint is a point of the cloud, every row finite and of the type's size.
void expectWellFormed(const km::FeatureSet& set, km::KeypointType keypoints, km::DescriptorType descriptors)
{
  EXPECT_EQ(set.keypoint_type, keypoints);
  EXPECT_EQ(set.descriptor_type, descriptors);
  ASSERT_EQ(set.descriptors.rows(), static_cast<Eigen::Index>(set.keypoints.size()));
  EXPECT_EQ(set.descriptors.cols(), km::descriptorSize(descriptors));
  EXPECT_TRUE(set.descriptors.allFinite());

  auto cloud = std::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
  for (const auto& p : scene()) cloud->emplace_back(p.x, p.y, p.z);
  pcl::KdTreeFLANN<pcl::PointXYZ> tree;
  tree.setInputCloud(cloud);
  pcl::Indices nn(1);
  std::vector<float> sq(1);
  for (const auto& k : set.keypoints)
  {
    ASSERT_EQ(tree.nearestKSearch(pcl::PointXYZ(k.x(), k.y(), k.z()), 1, nn, sq), 1);
    EXPECT_LT(sq[0], 1e-10f);
  }
}

/// Of the keypoints of the moved scene that are the same points as keypoints of the scene, the
/// fraction whose descriptor is among the 1 % of the scene's nearest to the original one.
double repeatedDescriptorFraction(const km::FeatureSettings& settings, int* same_point)
{
  const Eigen::Isometry3d motion = km::test::motion(5, 20, -10, 0.05, -0.02, 0.1);
  km::CloudNormal moved;
  pcl::transformPointCloudWithNormals(scene(), moved, motion.matrix().cast<float>());
  const km::FeatureSet a = km::computeFeatures(scene(), settings);
  const km::FeatureSet b = km::computeFeatures(moved, settings);
  if (a.empty() || b.empty()) return 0.0;

  auto cloud = std::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
  for (const auto& k : a.keypoints) cloud->emplace_back(k.x(), k.y(), k.z());
  pcl::KdTreeFLANN<pcl::PointXYZ> tree;
  tree.setInputCloud(cloud);
  pcl::Indices nn(1);
  std::vector<float> sq(1);
  int top_one_percent = 0;
  *same_point = 0;
  for (std::size_t i = 0; i < b.keypoints.size(); ++i)
  {
    const Eigen::Vector3f back = motion.inverse().cast<float>() * b.keypoints[i];
    tree.nearestKSearch(pcl::PointXYZ(back.x(), back.y(), back.z()), 1, nn, sq);
    if (sq[0] > 1e-8f) continue;
    ++*same_point;
    const float own = (a.descriptors.row(nn[0]) - b.descriptors.row(i)).squaredNorm();
    const Eigen::Index closer =
        ((a.descriptors.rowwise() - b.descriptors.row(i)).rowwise().squaredNorm().array() < own).count();
    top_one_percent += closer < a.descriptors.rows() / 100;
  }
  return *same_point > 0 ? static_cast<double>(top_one_percent) / *same_point : 0.0;
}
}  // namespace

TEST(Features, ParseAndPrintRoundTrip)
{
  for (auto type : {km::KeypointType::Narf, km::KeypointType::Iss, km::KeypointType::Uniform})
  {
    km::KeypointType parsed = km::KeypointType::Narf;
    ASSERT_TRUE(km::parseKeypointType(km::toString(type), &parsed));
    EXPECT_EQ(parsed, type);
  }
  for (auto type : {km::DescriptorType::Fpfh, km::DescriptorType::Pfh, km::DescriptorType::Narf})
  {
    km::DescriptorType parsed = km::DescriptorType::Narf;
    ASSERT_TRUE(km::parseDescriptorType(km::toString(type), &parsed));
    EXPECT_EQ(parsed, type);
  }
  km::KeypointType k = km::KeypointType::Iss;
  EXPECT_FALSE(km::parseKeypointType("sift", &k));
  EXPECT_FALSE(km::parseKeypointType("", &k));
  EXPECT_EQ(k, km::KeypointType::Iss);
  km::DescriptorType d = km::DescriptorType::Pfh;
  EXPECT_FALSE(km::parseDescriptorType("FPFH ", &d));
  EXPECT_EQ(d, km::DescriptorType::Pfh);
}

TEST(Features, RadiiDeriveFromVoxelUnlessSet)
{
  km::FeatureSettings settings;
  settings.voxel_size = 0.01;
  const double r = km::descriptorRadius(settings);
  settings.voxel_size = 0.02;
  EXPECT_NEAR(km::descriptorRadius(settings), 2.0 * r, 1e-12);
  EXPECT_GT(km::keypointRadius(settings), settings.voxel_size);
  settings.descriptor_radius = 0.07;
  settings.keypoint_radius = 0.03;
  EXPECT_EQ(km::descriptorRadius(settings), 0.07);
  EXPECT_EQ(km::keypointRadius(settings), 0.03);
}

TEST(Features, EmptyAndInvalidInputGiveEmptySets)
{
  km::FeatureSettings settings;
  EXPECT_TRUE(km::computeFeatures(km::CloudNormal(), settings).empty());

  km::CloudNormal nan_cloud;
  km::PointNormal p;
  p.x = p.y = p.z = std::numeric_limits<float>::quiet_NaN();
  nan_cloud.resize(100, p);
  for (auto descriptor : {km::DescriptorType::Fpfh, km::DescriptorType::Pfh, km::DescriptorType::Narf})
  {
    settings.descriptor_type = descriptor;
    const km::FeatureSet set = km::computeFeatures(nan_cloud, settings);
    EXPECT_TRUE(set.empty());
    EXPECT_EQ(set.descriptors.rows(), 0);
  }

  ASSERT_FALSE(scene().empty());
  settings.descriptor_type = km::DescriptorType::Fpfh;
  settings.voxel_size = 0.0;
  EXPECT_TRUE(km::computeFeatures(scene(), settings).empty());
}

TEST(Features, UniformFpfhOnKinectFrame)
{
  ASSERT_FALSE(scene().empty());
  const auto set = features(km::KeypointType::Uniform, km::DescriptorType::Fpfh);
  expectWellFormed(set, km::KeypointType::Uniform, km::DescriptorType::Fpfh);
  // A 2 cm grid over the visible surfaces: hundreds of keypoints, far fewer than points.
  EXPECT_GT(set.keypoints.size(), 500u);
  EXPECT_LT(set.keypoints.size(), scene().size() / 2);
  // FPFH is three 11-bin histograms, each summing to 100.
  for (Eigen::Index i = 0; i < set.descriptors.rows(); ++i)
    for (int h = 0; h < 3; ++h) EXPECT_NEAR(set.descriptors.row(i).segment(11 * h, 11).sum(), 100.0f, 0.1f);
}

TEST(Features, PfhAndNarfDescriptors)
{
  ASSERT_FALSE(scene().empty());
  for (auto descriptor : {km::DescriptorType::Pfh, km::DescriptorType::Narf})
  {
    // A coarse grid: PFH costs O(k^2) per keypoint, seconds for the default one.
    const auto set = features(km::KeypointType::Uniform, descriptor, 0.05);
    expectWellFormed(set, km::KeypointType::Uniform, descriptor);
    EXPECT_GT(set.keypoints.size(), 300u);
  }
}

TEST(Features, IssAndNarfKeypointsAreSparse)
{
  ASSERT_FALSE(scene().empty());
  // Against a grid of 2 voxels, as dense as the detectors' own suppression radii.
  const auto uniform = features(km::KeypointType::Uniform, km::DescriptorType::Fpfh, 2.0 * kVoxel);
  for (auto keypoints : {km::KeypointType::Iss, km::KeypointType::Narf})
  {
    const auto set = features(keypoints, km::DescriptorType::Fpfh);
    expectWellFormed(set, keypoints, km::DescriptorType::Fpfh);
    EXPECT_GT(set.keypoints.size(), 20u);
    EXPECT_LT(set.keypoints.size(), uniform.keypoints.size());
  }
}


TEST(Features, DescriptorsFollowTheSurfaceNotTheFrame)
{
  // The same surface seen after a rigid motion: the descriptor at a moved keypoint should be nearer to
  // the original keypoint's descriptor than to almost all others.
  ASSERT_FALSE(scene().empty());
  km::FeatureSettings settings;
  settings.voxel_size = kVoxel;
  // A dense grid, so that many keypoints of the moved cloud are the same points as in the original.
  settings.keypoint_radius = 2.0 * kVoxel;
  settings.max_keypoints = 1 << 20;
  for (auto descriptor : {km::DescriptorType::Fpfh, km::DescriptorType::Pfh})
  {
    settings.descriptor_type = descriptor;
    // On the cloud itself, the histograms depend on the surface alone.
    settings.descriptor_spacing = kVoxel;
    settings.descriptor_radius = 5.0 * kVoxel;
    int same_point = 0;
    const double unthinned = repeatedDescriptorFraction(settings, &same_point);
    EXPECT_GT(same_point, 100);
    EXPECT_GT(unthinned, 0.8) << km::toString(descriptor);
    // Thinned (the default), the cubes the surface is averaged over move with the frame: the
    // histograms change a little, and fewer are the very nearest (PFH, from its 48 nearest points
    // only, more so).
    settings.descriptor_spacing = 0.0;
    settings.descriptor_radius = 0.0;
    const double thinned = repeatedDescriptorFraction(settings, &same_point);
    EXPECT_GT(thinned, descriptor == km::DescriptorType::Fpfh ? 0.5 : 0.25) << km::toString(descriptor);
    std::printf("[%s] repeated descriptors: %.2f on the cloud, %.2f thinned\n", km::toString(descriptor).c_str(),
                unthinned, thinned);
  }
}

TEST(Features, UniformKeypointsAreCappedAndSpread)
{
  ASSERT_FALSE(scene().empty());
  km::FeatureSettings settings;
  settings.voxel_size = kVoxel;
  settings.keypoint_radius = 2.0 * kVoxel;
  settings.max_keypoints = 500;
  const km::FeatureSet capped = km::computeFeatures(scene(), settings);
  EXPECT_LE(capped.keypoints.size(), 500u);
  // The grid is coarsened, not cut: the keypoints still span the scene.
  EXPECT_GT(capped.keypoints.size(), 300u);
  Eigen::AlignedBox3f all, kept;
  for (const auto& p : scene()) all.extend(p.getVector3fMap());
  for (const auto& k : capped.keypoints) kept.extend(k);
  EXPECT_GT(kept.volume(), 0.6f * all.volume());
}

TEST(Features, SameResultWhateverTheThreads)
{
  ASSERT_FALSE(scene().empty());
  for (auto descriptor : {km::DescriptorType::Fpfh, km::DescriptorType::Pfh, km::DescriptorType::Narf})
  {
    km::FeatureSettings settings;
    settings.voxel_size = kVoxel;
    settings.descriptor_type = descriptor;
    settings.num_threads = 1;
    const km::FeatureSet one = km::computeFeatures(scene(), settings);
    settings.num_threads = 2;
    const km::FeatureSet two = km::computeFeatures(scene(), settings);
    ASSERT_FALSE(one.empty()) << km::toString(descriptor);
    ASSERT_EQ(one.keypoints.size(), two.keypoints.size()) << km::toString(descriptor);
    EXPECT_TRUE(one.descriptors == two.descriptors) << km::toString(descriptor);
  }
}

int main(int argc, char** argv)
{
  testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}
