// A map loaded at start (loadCloud, VoxelMap::insertPrior): its voxels count as confirmed,
// survive pruning and rebuild(), and keyframes add to them; a bad file is a clear error.
#include <gtest/gtest.h>

#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <set>
#include <vector>

#include <kinect_mapping/map_io.h>
#include <kinect_mapping/voxel_map.h>

using namespace kinect_mapping;

namespace
{
CloudNormal keyframeAt(const std::vector<Eigen::Vector3f>& positions)
{
  CloudNormal cloud;
  for (const Eigen::Vector3f& p : positions)
  {
    PointNormal point;
    point.getVector3fMap() = p;
    point.r = point.g = point.b = 100;
    cloud.push_back(point);
  }
  return cloud;
}

// Points at the centres of `count` voxels of 1 cm along x, starting at x0 (m).
std::vector<Eigen::Vector3f> row(int count, float x0, float y = 0.005f)
{
  std::vector<Eigen::Vector3f> points;
  for (int i = 0; i < count; ++i) points.emplace_back(x0 + 0.01f * static_cast<float>(i) + 0.005f, y, 0.005f);
  return points;
}

Cloud asCloud(const std::vector<Eigen::Vector3f>& positions)
{
  Cloud cloud;
  for (const Eigen::Vector3f& p : positions)
  {
    Point point;
    point.getVector3fMap() = p;
    point.r = point.g = point.b = 50;
    point.a = 255;
    cloud.push_back(point);
  }
  return cloud;
}

std::set<std::tuple<int, int, int>> voxelsOf(const Cloud& cloud)
{
  std::set<std::tuple<int, int, int>> voxels;
  for (const Point& p : cloud.points)
    voxels.insert({static_cast<int>(std::floor(p.x / 0.01f)), static_cast<int>(std::floor(p.y / 0.01f)),
                   static_cast<int>(std::floor(p.z / 0.01f))});
  return voxels;
}

VoxelMapSettings settings()
{
  VoxelMapSettings s;
  s.voxel_size = 0.01;
  s.min_hits = 3;
  s.prune_after_keyframes = 2;
  return s;
}
}  // namespace

TEST(VoxelMapPrior, SavedMapReloadsAsConfirmedVoxels)
{
  // A first run: three keyframes confirm 50 voxels; the newest alone shows 10 more.
  VoxelMap first(settings());
  for (int i = 0; i < 3; ++i) ASSERT_TRUE(first.insertKeyframe(keyframeAt(row(50, 0.0f)), Isometry::Identity()));
  ASSERT_TRUE(first.insertKeyframe(keyframeAt(row(10, 1.0f)), Isometry::Identity()));
  const Cloud::Ptr saved = first.toCloud();
  ASSERT_EQ(saved->size(), 60u);

  // The restart: every saved point is a shown voxel, pruning never removes one.
  VoxelMap restarted(settings());
  EXPECT_EQ(restarted.insertPrior(*saved), 60u);
  EXPECT_EQ(restarted.size(), 60u);
  EXPECT_EQ(restarted.priorSize(), 60u);
  for (int i = 0; i < 5; ++i)
    ASSERT_TRUE(restarted.insertKeyframe(keyframeAt(row(5, 3.0f + 0.1f * static_cast<float>(i))), Isometry::Identity()));
  const Cloud::Ptr after = restarted.toCloud();
  const auto saved_voxels = voxelsOf(*saved), after_voxels = voxelsOf(*after);
  for (const auto& voxel : saved_voxels) EXPECT_TRUE(after_voxels.count(voxel)) << "a loaded voxel was lost";
  // The newest keyframe's 5 unconfirmed voxels are shown beside the prior.
  EXPECT_EQ(restarted.size(), 65u);

  // Keyframes seeing the prior refine it and confirm what they add beside it.
  for (int i = 0; i < 3; ++i) ASSERT_TRUE(restarted.insertKeyframe(keyframeAt(row(70, 0.0f)), Isometry::Identity()));
  EXPECT_EQ(restarted.size(), 80u) << "50 + 10 loaded, 20 new confirmed voxels beside them, the rest pruned";

  // rebuild() (loop closure) keeps the prior where it was; clear() forgets it.
  std::vector<Isometry> poses(restarted.keyframes().size(), Isometry::Identity());
  ASSERT_TRUE(restarted.rebuild(poses));
  EXPECT_EQ(restarted.size(), 80u);
  restarted.clear();
  EXPECT_EQ(restarted.size(), 0u);
  EXPECT_EQ(restarted.priorSize(), 0u);
}

TEST(VoxelMapPrior, PriorAfterKeyframesConfirmsTheirVoxelsOnce)
{
  // Keyframes may come in before the saved map has been read: the prior then confirms the
  // voxels the newest keyframe showed unconfirmed, counted once.
  VoxelMap map(settings());
  ASSERT_TRUE(map.insertKeyframe(keyframeAt(row(20, 0.0f)), Isometry::Identity()));
  EXPECT_EQ(map.size(), 20u);
  EXPECT_EQ(map.insertPrior(asCloud(row(30, 0.0f))), 30u);
  EXPECT_EQ(map.size(), 30u);
  EXPECT_EQ(map.toCloud()->size(), 30u);
}

TEST(VoxelMapPrior, NonFinitePointsAreSkipped)
{
  VoxelMap map(settings());
  Cloud cloud = asCloud(row(4, 0.0f));
  cloud.points[1].x = std::numeric_limits<float>::quiet_NaN();
  cloud.points[2].z = std::numeric_limits<float>::infinity();
  EXPECT_EQ(map.insertPrior(cloud), 2u);
  EXPECT_EQ(map.size(), 2u);
  EXPECT_EQ(map.insertPrior(Cloud()), 0u);
}

TEST(LoadCloud, ReadsWhatSaveWroteAndRejectsBadFiles)
{
  char pattern[] = "/tmp/test_voxel_map_prior.XXXXXX";
  ASSERT_TRUE(::mkdtemp(pattern));
  const std::filesystem::path dir = pattern;
  const Cloud saved = asCloud(row(100, 0.0f));
  std::string error;
  for (const std::string name : {"map.pcd", "map.ply"})
  {
    const std::string path = (dir / name).string();
    MapFileFormat format;
    ASSERT_TRUE(mapFileFormatFromPath(path, &format));
    ASSERT_TRUE(saveCloudAtomically(saved, path, format).success);
    Cloud loaded;
    ASSERT_TRUE(loadCloud(path, &loaded, &error)) << error;
    ASSERT_EQ(loaded.size(), saved.size()) << name;
    EXPECT_FLOAT_EQ(loaded.points[7].x, saved.points[7].x);
    EXPECT_EQ(loaded.points[7].r, 50);

    // Cut in the middle of its points: an error, not a shorter map.
    const auto size = std::filesystem::file_size(path);
    std::filesystem::resize_file(path, size - 100);
    EXPECT_FALSE(loadCloud(path, &loaded, &error)) << name << " truncated loaded " << loaded.size() << " points";
    EXPECT_TRUE(loaded.empty());
  }
  const std::string empty_pcd = (dir / "empty.pcd").string();
  ASSERT_TRUE(saveCloudAtomically(Cloud(), empty_pcd, MapFileFormat::Pcd).success);
  Cloud loaded = saved;
  EXPECT_TRUE(loadCloud(empty_pcd, &loaded, &error)) << error;
  EXPECT_TRUE(loaded.empty());
  const std::string empty_ply = (dir / "empty.ply").string();
  ASSERT_TRUE(saveCloudAtomically(Cloud(), empty_ply, MapFileFormat::Ply).success);
  loaded = saved;
  EXPECT_TRUE(loadCloud(empty_ply, &loaded, &error)) << error;
  EXPECT_TRUE(loaded.empty());

  EXPECT_FALSE(loadCloud((dir / "missing.pcd").string(), &loaded, &error));
  EXPECT_NE(error.find("missing.pcd"), std::string::npos) << error;
  EXPECT_FALSE(loadCloud((dir / "map.txt").string(), &loaded, &error));
  std::ofstream((dir / "zero.pcd").string()).close();
  EXPECT_FALSE(loadCloud((dir / "zero.pcd").string(), &loaded, &error));
  EXPECT_NE(error.find("empty"), std::string::npos) << error;
  std::filesystem::remove_all(dir);
}

int main(int argc, char** argv)
{
  testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}
