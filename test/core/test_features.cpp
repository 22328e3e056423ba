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
  const auto uniform = features(km::KeypointType::Uniform, km::DescriptorType::Fpfh);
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
  const Eigen::Isometry3d motion = km::test::motion(5, 20, -10, 0.05, -0.02, 0.1);
  km::CloudNormal moved;
  pcl::transformPointCloudWithNormals(scene(), moved, motion.matrix().cast<float>());
  km::FeatureSettings settings;
  settings.voxel_size = kVoxel;
  const km::FeatureSet a = km::computeFeatures(scene(), settings);
  const km::FeatureSet b = km::computeFeatures(moved, settings);
  ASSERT_FALSE(a.empty());
  ASSERT_FALSE(b.empty());

  auto cloud = std::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
  for (const auto& k : a.keypoints) cloud->emplace_back(k.x(), k.y(), k.z());
  pcl::KdTreeFLANN<pcl::PointXYZ> tree;
  tree.setInputCloud(cloud);
  pcl::Indices nn(1);
  std::vector<float> sq(1);
  int same_point = 0, top_one_percent = 0;
  for (std::size_t i = 0; i < b.keypoints.size(); ++i)
  {
    const Eigen::Vector3f back = motion.inverse().cast<float>() * b.keypoints[i];
    tree.nearestKSearch(pcl::PointXYZ(back.x(), back.y(), back.z()), 1, nn, sq);
    if (sq[0] > 1e-8f) continue;
    ++same_point;
    const float own = (a.descriptors.row(nn[0]) - b.descriptors.row(i)).squaredNorm();
    const Eigen::Index closer =
        ((a.descriptors.rowwise() - b.descriptors.row(i)).rowwise().squaredNorm().array() < own).count();
    top_one_percent += closer < a.descriptors.rows() / 100;
  }
  ASSERT_GT(same_point, 100);
  EXPECT_GT(top_one_percent, 0.8 * same_point) << top_one_percent << " of " << same_point;
}

int main(int argc, char** argv)
{
  testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}
