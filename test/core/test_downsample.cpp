// The voxel grid against PCL's own on a real Kinect frame, and on the inputs that must not break it.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <map>
#include <set>
#include <tuple>

#include <pcl/filters/voxel_grid.h>
#include <pcl/io/pcd_io.h>

#include <kinect_mapping/downsample.h>
#include <kinect_mapping/normals.h>

#include "test_data.h"

namespace kinect_mapping
{
namespace
{
using VoxelIndex = std::tuple<int, int, int>;

// The voxel grid's definition of a voxel: floor(coordinate / leaf) in single precision.
VoxelIndex indexOf(const Eigen::Vector3f& p, double leaf)
{
  const float inv = 1.0f / static_cast<float>(leaf);
  return VoxelIndex(static_cast<int>(std::floor(p.x() * inv)), static_cast<int>(std::floor(p.y() * inv)),
                    static_cast<int>(std::floor(p.z() * inv)));
}

Cloud loadOffice()
{
  Cloud cloud;
  if (pcl::io::loadPCDFile(test::dataPath("pcl/objects/office1.pcd"), cloud) != 0) ADD_FAILURE() << "no office1.pcd";
  return cloud;
}

TEST(Downsample, SameVoxelsAndCentroidsAsPclVoxelGrid)
{
  const Cloud office = loadOffice();
  ASSERT_EQ(office.width, 640u);
  for (const double leaf : {0.005, 0.007, 0.01})
  {
    DownsampleSettings settings;
    settings.voxel_size = leaf;
    settings.min_range = 0.0;
    settings.max_range = 100.0;
    const Cloud::Ptr ours = downsample(office, settings);

    pcl::VoxelGrid<Point> grid;
    grid.setInputCloud(std::make_shared<Cloud>(office));
    grid.setLeafSize(leaf, leaf, leaf);
    Cloud theirs;
    grid.filter(theirs);

    // PCL anchors its lattice at the cloud's minimum, ours at the origin: the counts agree only
    // roughly, so the exact check is against an independent computation on our lattice below.
    ASSERT_GT(ours->size(), 1000u) << "leaf " << leaf;
    const double ratio = static_cast<double>(ours->size()) / theirs.size();
    EXPECT_NEAR(ratio, 1.0, 0.05) << "leaf " << leaf << ": " << ours->size() << " vs " << theirs.size();

    std::map<VoxelIndex, std::pair<Eigen::Vector3d, int>> expected;
    for (const Point& p : office.points)
    {
      if (!p.getVector3fMap().allFinite()) continue;
      auto& voxel = expected[indexOf(p.getVector3fMap(), leaf)];
      if (voxel.second == 0) voxel.first.setZero();
      voxel.first += p.getVector3fMap().cast<double>();
      ++voxel.second;
    }
    ASSERT_EQ(ours->size(), expected.size()) << "leaf " << leaf;
    size_t matched = 0;
    for (const Point& q : ours->points)
    {
      const auto it = expected.find(indexOf(q.getVector3fMap(), leaf));
      if (it == expected.end()) continue;
      const Eigen::Vector3d mean = it->second.first / it->second.second;
      if ((mean - q.getVector3fMap().cast<double>()).norm() < 1e-5) ++matched;
    }
    // A centroid can sit exactly on a face of its voxel and index into the neighbour: allow a few.
    EXPECT_GE(matched, ours->size() - ours->size() / 1000) << "leaf " << leaf;
  }
}

TEST(Downsample, RangeLimitsAndMinimumPointsPerVoxel)
{
  const Cloud office = loadOffice();
  DownsampleSettings settings;
  // office1 spans 2.2 to 6.2 m from the sensor.
  settings.min_range = 2.5;
  settings.max_range = 3.5;
  const Cloud::Ptr ranged = downsample(office, settings);
  ASSERT_FALSE(ranged->empty());
  for (const Point& p : ranged->points)
  {
    // A centroid lies within the hull of its points, and those within the range shell up to one voxel.
    EXPECT_GT(p.getVector3fMap().norm(), 2.5 - 0.01);
    EXPECT_LT(p.getVector3fMap().norm(), 3.5 + 0.01);
  }
  settings.min_range = 0.0;
  settings.max_range = 100.0;
  const size_t all = downsample(office, settings)->size();
  settings.min_points_per_voxel = 3;
  const size_t dense = downsample(office, settings)->size();
  EXPECT_LT(dense, all);
  EXPECT_GT(dense, 0u);
}

TEST(Downsample, NanEmptyAndDegenerateInputs)
{
  DownsampleSettings settings;
  Cloud empty;
  EXPECT_TRUE(downsample(empty, settings)->empty());

  Cloud nans;
  nans.resize(1000);
  for (Point& p : nans.points) p.x = p.y = p.z = std::numeric_limits<float>::quiet_NaN();
  nans.points[10].x = std::numeric_limits<float>::infinity();
  EXPECT_TRUE(downsample(nans, settings)->empty());

  settings.voxel_size = 0.0;
  EXPECT_TRUE(downsample(loadOffice(), settings)->empty());
}

TEST(Downsample, ManyMoreVoxelsThanTheInitialTableHolds)
{
  // Every point in a voxel of its own: the table has to grow many times and keep every voxel.
  Cloud scattered;
  for (int i = 0; i < 200000; ++i)
  {
    Point p;
    p.x = 0.02f * (i % 100) + 0.5f;
    p.y = 0.02f * ((i / 100) % 100);
    p.z = 0.02f * (i / 10000) + 0.5f;
    scattered.push_back(p);
  }
  DownsampleSettings settings;
  settings.max_range = 100.0;
  EXPECT_EQ(downsample(scattered, settings)->size(), scattered.size());
}

TEST(Downsample, NormalsAreAveragedAndRenormalized)
{
  const Cloud office = loadOffice();
  const CloudNormal::Ptr organized = computeOrganizedNormals(office, OrganizedNormalSettings());
  const CloudNormal::Ptr down = downsample(*organized, DownsampleSettings());
  ASSERT_GT(down->size(), 1000u);
  for (const PointNormal& p : down->points)
  {
    ASSERT_TRUE(p.getNormalVector3fMap().allFinite());
    EXPECT_NEAR(p.getNormalVector3fMap().norm(), 1.0f, 1e-4f);
    // Normals face the sensor at the origin.
    EXPECT_LE(p.getNormalVector3fMap().dot(p.getVector3fMap()), 1e-3f);
  }
}
TEST(Downsample, OnePassWithNormalsEqualsNormalsThenVoxelGrid)
{
  const Cloud office = loadOffice();
  for (const int threads : {1, 2, 3})
  {
    DownsampleSettings settings;
    settings.max_range = 5.0;
    settings.num_threads = threads;
    // The two-pass path has no image grid to stride over.
    settings.pixel_stride = 1;
    const OrganizedNormalSettings normal_settings;
    const CloudNormal::Ptr two_pass = downsample(*computeOrganizedNormals(office, normal_settings), settings);
    const CloudNormal::Ptr one_pass = downsampleWithNormals(office, normal_settings, settings);
    ASSERT_EQ(one_pass->size(), two_pass->size()) << threads << " threads";
    ASSERT_GT(one_pass->size(), 10000u);
    // Same first-seen order; sums differ only in rounding where the chunks meet.
    for (size_t i = 0; i < one_pass->size(); ++i)
    {
      const PointNormal& a = one_pass->points[i];
      const PointNormal& b = two_pass->points[i];
      ASSERT_LT((a.getVector3fMap() - b.getVector3fMap()).norm(), 1e-5f) << i;
      ASSERT_LT((a.getNormalVector3fMap() - b.getNormalVector3fMap()).norm(), 1e-4f) << i;
      ASSERT_EQ(a.rgba, b.rgba) << i;
    }
  }
  Cloud unorganized = office;
  unorganized.width = office.size();
  unorganized.height = 1;
  EXPECT_TRUE(downsampleWithNormals(unorganized, OrganizedNormalSettings(), DownsampleSettings())->empty());
}

// A pixel stride skips only pixels whose neighbours on the stride grid are less than a leaf away:
// its voxels are a subset of the full image's, and nearly every full-image voxel has one of them
// within a voxel.
TEST(Downsample, PixelStrideKeepsTheSurfacesCovered)
{
  const Cloud office = loadOffice();
  DownsampleSettings settings;
  settings.max_range = 5.0;
  settings.pixel_stride = 1;
  const CloudNormal::Ptr full = downsampleWithNormals(office, OrganizedNormalSettings(), settings);
  settings.pixel_stride = 2;
  const CloudNormal::Ptr strided = downsampleWithNormals(office, OrganizedNormalSettings(), settings);
  ASSERT_GT(full->size(), 10000u);
  ASSERT_LT(strided->size(), full->size());
  const float inv_leaf = static_cast<float>(1.0 / settings.voxel_size);
  const auto cell = [inv_leaf](const PointNormal& p) {
    return Eigen::Vector3i((p.getVector3fMap() * inv_leaf).array().floor().cast<int>());
  };
  std::set<std::tuple<int, int, int>> full_cells, strided_cells;
  for (const PointNormal& p : full->points) full_cells.insert({cell(p).x(), cell(p).y(), cell(p).z()});
  for (const PointNormal& p : strided->points) strided_cells.insert({cell(p).x(), cell(p).y(), cell(p).z()});
  size_t outside = 0, covered = 0;
  for (const auto& c : strided_cells) outside += !full_cells.count(c);
  for (const auto& [x, y, z] : full_cells)
  {
    bool near = false;
    for (int dx = -1; dx <= 1 && !near; ++dx)
      for (int dy = -1; dy <= 1 && !near; ++dy)
        for (int dz = -1; dz <= 1 && !near; ++dz) near = strided_cells.count({x + dx, y + dy, z + dz}) > 0;
    covered += near;
  }
  // A voxel whose normal came out differently can be missing; none can be new.
  EXPECT_EQ(outside, 0u);
  EXPECT_GT(static_cast<double>(covered) / full_cells.size(), 0.99);
  for (const PointNormal& p : strided->points) ASSERT_NEAR(p.getNormalVector3fMap().norm(), 1.0f, 1e-4f);
}

TEST(Downsample, ThreadCountDoesNotChangeTheVoxels)
{
  const Cloud office = loadOffice();
  DownsampleSettings settings;
  settings.max_range = 100.0;
  settings.num_threads = 1;
  const Cloud::Ptr one = downsample(office, settings);
  settings.num_threads = 2;
  const Cloud::Ptr two = downsample(office, settings);
  ASSERT_EQ(one->size(), two->size());
  for (size_t i = 0; i < one->size(); ++i)
    ASSERT_LT((one->points[i].getVector3fMap() - two->points[i].getVector3fMap()).norm(), 1e-5f) << i;
}

// Called from threads of a parallel region (a tool mapping several bags at once, say), the chunks
// of each call run on fewer threads than asked for, one thread taking several in order: the
// voxels are still those of a call from one thread.
TEST(Downsample, CallsFromParallelThreadsGiveTheSameVoxels)
{
  const Cloud office = loadOffice();
  DownsampleSettings settings;
  settings.max_range = 5.0;
  settings.num_threads = 3;
  const CloudNormal::Ptr alone = downsampleWithNormals(office, OrganizedNormalSettings(), settings);
  std::vector<CloudNormal::Ptr> concurrent(2);
#pragma omp parallel for num_threads(2)
  for (int i = 0; i < 2; ++i) concurrent[i] = downsampleWithNormals(office, OrganizedNormalSettings(), settings);
  for (const CloudNormal::Ptr& cloud : concurrent)
  {
    ASSERT_EQ(cloud->size(), alone->size());
    for (size_t i = 0; i < cloud->size(); ++i)
    {
      ASSERT_EQ(cloud->points[i].getVector3fMap(), alone->points[i].getVector3fMap()) << i;
      ASSERT_EQ(cloud->points[i].getNormalVector3fMap(), alone->points[i].getNormalVector3fMap()) << i;
    }
  }
}
}  // namespace
}  // namespace kinect_mapping

int main(int argc, char** argv)
{
  ::testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}
