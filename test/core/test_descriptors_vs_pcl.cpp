// Our FPFH and PFH against PCL's own estimators (pcl::FPFHEstimation, pcl::PFHEstimation) on the
// same keypoints, surface and normals of a real Kinect frame.
#include <algorithm>
#include <cstdio>
#include <limits>
#include <vector>

#include <gtest/gtest.h>
#include <pcl/features/fpfh.h>
#include <pcl/features/pfh.h>
#include <pcl/filters/voxel_grid.h>
#include <pcl/io/pcd_io.h>
#include <pcl/search/kdtree.h>

#include <kinect_mapping/features.h>
#include <kinect_mapping/normals.h>

#include "test_data.h"

namespace km = kinect_mapping;
using km::test::dataPath;

namespace
{
constexpr double kVoxel = 0.01;

/// The milk table-top scene at 1 cm with normals, finite points and normals only: PCL's estimators
/// do not skip non-finite normals, ours do.
const km::CloudNormal& scene()
{
  static const km::CloudNormal cloud = [] {
    km::CloudNormal finite;
    auto raw = std::make_shared<km::Cloud>();
    if (pcl::io::loadPCDFile(dataPath("pcl/objects/milk_cartoon_all_small_clorox.pcd"), *raw) != 0) return finite;
    pcl::VoxelGrid<km::Point> grid;
    grid.setInputCloud(raw);
    grid.setLeafSize(kVoxel, kVoxel, kVoxel);
    km::Cloud down;
    grid.filter(down);
    const km::CloudNormal::Ptr with_normals = km::computeNormals(down, km::NormalSettings());
    for (const auto& p : *with_normals)
      if (p.getVector3fMap().allFinite() && p.getNormalVector3fMap().allFinite()) finite.push_back(p);
    return finite;
  }();
  return cloud;
}

/// Settings under which our histograms are built from the cloud as it is: no thinning (spacing of
/// one voxel) and the given normals kept (a refit radius too small to hold a plane's neighbours).
km::FeatureSettings plainSettings(km::DescriptorType descriptor, double radius)
{
  km::FeatureSettings settings;
  settings.voxel_size = kVoxel;
  settings.descriptor_type = descriptor;
  settings.keypoint_radius = 4.0 * kVoxel;
  settings.max_keypoints = 1 << 20;
  settings.descriptor_radius = radius;
  settings.descriptor_spacing = kVoxel;
  settings.normal_radius = 0.5 * kVoxel;
  return settings;
}

/// PCL's descriptors of `keypoints` over the whole scene, one row each.
template <typename Estimator, typename Signature>
km::FeatureSet::Descriptors pclDescriptors(const std::vector<Eigen::Vector3f>& keypoints, double radius, int size)
{
  auto surface = std::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
  auto normals = std::make_shared<pcl::PointCloud<pcl::Normal>>();
  for (const auto& p : scene())
  {
    surface->emplace_back(p.x, p.y, p.z);
    normals->emplace_back(p.normal_x, p.normal_y, p.normal_z);
  }
  auto input = std::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
  for (const auto& k : keypoints) input->emplace_back(k.x(), k.y(), k.z());
  Estimator estimator;
  estimator.setInputCloud(input);
  estimator.setSearchSurface(surface);
  estimator.setInputNormals(normals);
  estimator.setSearchMethod(std::make_shared<pcl::search::KdTree<pcl::PointXYZ>>());
  estimator.setRadiusSearch(radius);
  pcl::PointCloud<Signature> out;
  estimator.compute(out);
  km::FeatureSet::Descriptors rows(static_cast<Eigen::Index>(out.size()), size);
  for (std::size_t i = 0; i < out.size(); ++i)
    for (int b = 0; b < size; ++b) rows(static_cast<Eigen::Index>(i), b) = out[i].histogram[b];
  return rows;
}

struct Agreement
{
  double mean_l1 = 0.0;        ///< Mean over keypoints of the L1 distance of ours to PCL's.
  double mean_other_l1 = 0.0;  ///< The same to PCL's descriptor of another keypoint, for scale.
  double p90_l1 = 0.0;            ///< The 90th percentile of those distances.
  double top_fraction = 0.0;      ///< Keypoints whose own PCL descriptor is among the 1 % nearest to ours.
  int compared = 0;
};

Agreement compare(const km::FeatureSet::Descriptors& ours, const km::FeatureSet::Descriptors& theirs)
{
  Agreement a;
  const Eigen::Index n = ours.rows();
  int top = 0;
  std::vector<float> distances;
  for (Eigen::Index i = 0; i < n; ++i)
  {
    if (!theirs.row(i).allFinite()) continue;
    const float own = (ours.row(i) - theirs.row(i)).cwiseAbs().sum();
    a.mean_l1 += own;
    distances.push_back(own);
    a.mean_other_l1 += (ours.row(i) - theirs.row((i + n / 2) % n)).cwiseAbs().sum();
    const Eigen::Index closer = ((theirs.rowwise() - ours.row(i)).cwiseAbs().rowwise().sum().array() < own).count();
    top += closer < n / 100;
    ++a.compared;
  }
  if (a.compared > 0)
  {
    a.mean_l1 /= a.compared;
    a.mean_other_l1 /= a.compared;
    a.top_fraction = static_cast<double>(top) / a.compared;
    std::sort(distances.begin(), distances.end());
    a.p90_l1 = distances[distances.size() * 9 / 10];
  }
  return a;
}
}  // namespace

// FPFH: three 11-bin histograms each summing to 100, so two descriptors are at most 600 apart in L1.
// Ours differs from PCL's by design in one respect: a neighbour's SPFH is weighted by
// 1 / max(d^2, voxel^2) instead of 1 / d^2 (and its atan2 is good to 1e-5 rad, which moves a pair
// across a bin edge now and then). Tolerance: a mean L1 difference below 10 (under 2 % of the
// range; 6.2 measured) and at most a tenth of what separates two keypoints' descriptors, 90 % of
// the keypoints below 25 (14.8 measured), and PCL's descriptor of the same keypoint among the 1 %
// nearest (L1) to ours for at least 90 % of the keypoints (0.97 measured; a table top's keypoints
// look alike, so the very nearest is often another's).
TEST(DescriptorsVsPcl, FpfhAgreesWithPclFpfhEstimation)
{
  ASSERT_GT(scene().size(), 5000u) << "missing " << dataPath("pcl/objects");
  const double radius = 5.0 * kVoxel;
  const km::FeatureSet ours = km::computeFeatures(scene(), plainSettings(km::DescriptorType::Fpfh, radius));
  ASSERT_GT(ours.keypoints.size(), 300u);
  const auto theirs =
      pclDescriptors<pcl::FPFHEstimation<pcl::PointXYZ, pcl::Normal, pcl::FPFHSignature33>, pcl::FPFHSignature33>(
          ours.keypoints, radius, 33);
  ASSERT_EQ(theirs.rows(), ours.descriptors.rows());
  const Agreement a = compare(ours.descriptors, theirs);
  std::printf("[fpfh] %d keypoints: L1 to PCL's mean %.2f, 90th percentile %.2f (to another keypoint's mean %.2f); "
              "own among the nearest 1 %%: %.3f\n",
              a.compared, a.mean_l1, a.p90_l1, a.mean_other_l1, a.top_fraction);
  EXPECT_GT(a.compared, 300);
  EXPECT_LT(a.mean_l1, 10.0);
  EXPECT_LT(a.mean_l1, 0.1 * a.mean_other_l1);
  EXPECT_LT(a.p90_l1, 25.0);
  EXPECT_GT(a.top_fraction, 0.9);
}

// PFH: one 125-bin histogram summing to 100 (L1 distances at most 200). With the radius small enough
// that no neighbourhood exceeds the 48 nearest points ours pairs, both use the same pairs; only the
// atan2 approximation and pairs PCL keeps but ours drops as degenerate (a neighbour on the line
// along the normal) differ. Tolerance: a mean L1 difference below 1 (0.5 % of the range; 0.15
// measured) and at most a tenth of what separates two keypoints' descriptors, 90 % of the keypoints
// below 1 (0 measured: identical), and PCL's descriptor of the same keypoint among the 1 % nearest
// to ours for at least 95 % of the keypoints (0.999 measured).
TEST(DescriptorsVsPcl, PfhAgreesWithPclPfhEstimation)
{
  ASSERT_GT(scene().size(), 5000u) << "missing " << dataPath("pcl/objects");
  const double radius = 3.0 * kVoxel;
  const km::FeatureSet ours = km::computeFeatures(scene(), plainSettings(km::DescriptorType::Pfh, radius));
  ASSERT_GT(ours.keypoints.size(), 300u);
  const auto theirs =
      pclDescriptors<pcl::PFHEstimation<pcl::PointXYZ, pcl::Normal, pcl::PFHSignature125>, pcl::PFHSignature125>(
          ours.keypoints, radius, 125);
  ASSERT_EQ(theirs.rows(), ours.descriptors.rows());
  const Agreement a = compare(ours.descriptors, theirs);
  std::printf("[pfh] %d keypoints: L1 to PCL's mean %.2f, 90th percentile %.2f (to another keypoint's mean %.2f); "
              "own among the nearest 1 %%: %.3f\n",
              a.compared, a.mean_l1, a.p90_l1, a.mean_other_l1, a.top_fraction);
  EXPECT_GT(a.compared, 300);
  EXPECT_LT(a.mean_l1, 1.0);
  EXPECT_LT(a.mean_l1, 0.1 * a.mean_other_l1);
  EXPECT_LT(a.p90_l1, 1.0);
  EXPECT_GT(a.top_fraction, 0.95);
}

int main(int argc, char** argv)
{
  testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}
