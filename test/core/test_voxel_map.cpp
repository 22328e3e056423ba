// The voxel map: bounded memory for a static scene, pruning of noise seen once, rebuilding from
// the kept keyframes, and saving maps and trajectories atomically.
#include <gtest/gtest.h>

#include <sys/stat.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <string>

#include <pcl/io/pcd_io.h>
#include <pcl/io/ply_io.h>

#include <kinect_mapping/map_io.h>
#include <kinect_mapping/pipeline.h>
#include <kinect_mapping/sim/simulated_scene.h>
#include <kinect_mapping/voxel_map.h>

#include "simulated_keyframe.h"
#include "test_data.h"

namespace fs = std::filesystem;
using namespace kinect_mapping;

namespace
{
// The downsampled cloud of a rendered frame, as the Downsample nodelet makes it (1 cm).
CloudNormal::Ptr renderedCloud(const Isometry& T_world_camera, unsigned noise_sample, bool noise = true)
{
  static const SimulatedScene scene = makeIndoorRoom(1);
  return test::simulatedKeyframeCloud(scene, T_world_camera, noise_sample, noise);
}

CloudNormal pointsAt(const std::vector<Eigen::Vector3f>& positions, uint8_t gray = 100)
{
  CloudNormal cloud;
  for (const Eigen::Vector3f& p : positions)
  {
    PointNormal point;
    point.getVector3fMap() = p;
    point.r = point.g = point.b = gray;
    cloud.push_back(point);
  }
  return cloud;
}

class TempDir
{
public:
  TempDir()
  {
    char pattern[] = "/tmp/test_voxel_map.XXXXXX";
    path_ = ::mkdtemp(pattern);
  }
  ~TempDir()
  {
    std::error_code ignored;
    fs::permissions(path_, fs::perms::owner_all, ignored);
    fs::remove_all(path_, ignored);
  }
  std::string operator/(const std::string& name) const { return (path_ / name).string(); }

private:
  fs::path path_;
};

std::string readFile(const std::string& path)
{
  std::ifstream in(path, std::ios::binary);
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}
}  // namespace

// The bounded-memory test: the same static frame, inserted again and again, leaves the
// voxel table as it was after the second insertion (which confirms the voxels); only the copy of
// its points that each keyframe keeps for rebuild() adds memory.
TEST(VoxelMap, TheSameStaticFrameKeepsTheVoxelCountAndTheTableSize)
{
  const CloudNormal::Ptr frame = renderedCloud(scriptedCameraPose(0.0), 0);
  ASSERT_GT(frame->size(), 10000u);
  VoxelMap map{VoxelMapSettings()};
  const auto keyframeBytes = [&map] {
    size_t bytes = map.keyframes().capacity() * sizeof(MapKeyframe);
    for (const MapKeyframe& keyframe : map.keyframes()) bytes += keyframe.points->capacity() * sizeof(MapKeyframe::Point);
    return bytes;
  };
  map.insertKeyframe(*frame, Isometry::Identity());
  map.insertKeyframe(*frame, Isometry::Identity());
  const size_t voxels = map.voxelCount();
  const size_t table_bytes = map.bytes() - keyframeBytes();
  ASSERT_GT(voxels, 10000u);
  EXPECT_EQ(map.size(), voxels);
  for (int i = 2; i < 200; ++i)
  {
    map.insertKeyframe(*frame, Isometry::Identity());
    ASSERT_EQ(map.voxelCount(), voxels) << "insertion " << i;
    ASSERT_EQ(map.size(), voxels) << "insertion " << i;
    ASSERT_EQ(map.bytes() - keyframeBytes(), table_bytes) << "insertion " << i;
  }
  EXPECT_EQ(map.keyframes().size(), 200u);
  EXPECT_EQ(map.keyframes().back().points->size(), frame->size());
}

// A camera standing still in front of a static scene, through the whole chain: the odometry makes
// no new keyframe, so the map's points and bytes stay flat while the frames (each with fresh
// sensor noise) keep coming.
TEST(VoxelMap, AStillCameraLeavesTheMapFlat)
{
  MappingPipeline pipeline{PipelineSettings()};
  const SimulatedScene scene = makeIndoorRoom(1);
  SimulatedCameraSettings camera;
  const Isometry pose = scriptedCameraPose(0.0);
  size_t points = 0, bytes = 0;
  for (int i = 0; i < 60; ++i)
  {
    const RenderedFrame frame = renderFrame(scene, pose, camera, i);
    const DepthImageView depth{reinterpret_cast<const uint8_t*>(frame.depth_mm.data()), frame.width, frame.height,
                               2 * frame.width};
    const PipelineFrameResult result = pipeline.process(depth, camera.intrinsics, nullptr, 1.0 + i / 30.0);
    ASSERT_TRUE(result.odometry.tracked) << "frame " << i << ": " << result.odometry.reason;
    if (i == 0)
    {
      points = pipeline.map().size();
      bytes = pipeline.map().bytes();
      ASSERT_GT(points, 10000u);
      continue;
    }
    ASSERT_EQ(pipeline.map().size(), points) << "frame " << i;
    ASSERT_EQ(pipeline.map().bytes(), bytes) << "frame " << i;
  }
  EXPECT_EQ(pipeline.map().keyframes().size(), 1u);
}

// Keyframes of one view with fresh noise each (what a camera that keeps making keyframes in one
// place sees): the tails of the depth noise keep reaching voxels no keyframe saw before, at a
// falling rate. Without pruning every one of them stays; with it the ones no second keyframe
// confirms go, so the table grows far more slowly.
TEST(VoxelMap, PruningKeepsNoiseFromPilingUp)
{
  VoxelMapSettings keep_all;
  keep_all.prune_after_keyframes = 0;
  VoxelMap unpruned(keep_all), pruned{VoxelMapSettings()};
  const Isometry pose = scriptedCameraPose(0.0);
  std::vector<size_t> unpruned_counts, pruned_counts;
  for (unsigned i = 0; i < 30; ++i)
  {
    const CloudNormal::Ptr frame = renderedCloud(pose, i);
    unpruned.insertKeyframe(*frame, Isometry::Identity());
    pruned.insertKeyframe(*frame, Isometry::Identity());
    unpruned_counts.push_back(unpruned.voxelCount());
    pruned_counts.push_back(pruned.voxelCount());
  }
  std::printf("voxels after 10, 20, 30 noisy keyframes: unpruned %zu %zu %zu, pruned %zu %zu %zu\n",
              unpruned_counts[9], unpruned_counts[19], unpruned_counts[29], pruned_counts[9], pruned_counts[19],
              pruned_counts[29]);
  // Measured: 103738 -> 111465 unpruned, 99623 -> 104137 pruned.
  EXPECT_LT(pruned_counts[29], unpruned_counts[29] * 96 / 100);
  EXPECT_LT(pruned_counts[29] - pruned_counts[9], (unpruned_counts[29] - unpruned_counts[9]) * 7 / 10);
  EXPECT_LE(pruned.size(), pruned.voxelCount());
}

TEST(VoxelMap, VoxelsSeenByOneKeyframeShowOnlyWhileItIsTheNewest)
{
  VoxelMap map{VoxelMapSettings()};  // min_hits 2, prune after 5
  map.insertKeyframe(pointsAt({{0.005f, 0.005f, 0.005f}}), Isometry::Identity());
  EXPECT_EQ(map.size(), 1u) << "the newest keyframe's voxels are shown";
  map.insertKeyframe(pointsAt({{1.005f, 0.005f, 0.005f}}), Isometry::Identity());
  EXPECT_EQ(map.size(), 1u) << "a voxel the next keyframe missed is hidden";
  EXPECT_EQ(map.voxelCount(), 2u);
  map.insertKeyframe(pointsAt({{1.005f, 0.005f, 0.005f}}), Isometry::Identity());
  EXPECT_EQ(map.size(), 1u) << "seen twice: confirmed";
  for (int i = 0; i < 2; ++i) map.insertKeyframe(pointsAt({{1.005f, 0.005f, 0.005f}}), Isometry::Identity());
  EXPECT_EQ(map.voxelCount(), 2u) << "four keyframes missed the first voxel";
  map.insertKeyframe(pointsAt({{1.005f, 0.005f, 0.005f}}), Isometry::Identity());
  EXPECT_EQ(map.voxelCount(), 1u) << "five keyframes missed it: pruned";
  EXPECT_EQ(map.toCloud()->size(), map.size());

  VoxelMapSettings show_all;
  show_all.min_hits = 1;
  VoxelMap all(show_all);
  for (float x : {0.005f, 1.005f, 2.005f}) all.insertKeyframe(pointsAt({{x, 0.0f, 0.0f}}), Isometry::Identity());
  EXPECT_EQ(all.size(), 3u);
  EXPECT_EQ(all.toCloud()->size(), 3u);
}

TEST(VoxelMap, VoxelsKeepTheMeanPositionAndColor)
{
  VoxelMap map{VoxelMapSettings()};
  CloudNormal cloud = pointsAt({{0.002f, 0.002f, 0.002f}, {0.008f, 0.006f, 0.004f}}, 0);
  cloud.points[1].r = cloud.points[1].g = cloud.points[1].b = 200;
  PointNormal nan_point;
  nan_point.x = nan_point.y = nan_point.z = std::numeric_limits<float>::quiet_NaN();
  cloud.push_back(nan_point);
  map.insertKeyframe(cloud, Isometry::Identity());
  ASSERT_EQ(map.size(), 1u);
  ASSERT_EQ(map.keyframes().front().points->size(), 2u) << "NaN points are not kept";
  const Cloud::Ptr out = map.toCloud();
  ASSERT_EQ(out->size(), 1u);
  EXPECT_NEAR(out->points[0].x, 0.005f, 1e-6);
  EXPECT_NEAR(out->points[0].y, 0.004f, 1e-6);
  EXPECT_NEAR(out->points[0].z, 0.003f, 1e-6);
  EXPECT_EQ(out->points[0].r, 100);

  // Far from the origin, many hits still average to the right millimetre.
  VoxelMap far{VoxelMapSettings()};
  const CloudNormal distant = pointsAt({{1000.0013f, 0.0f, 0.0f}, {1000.0017f, 0.0f, 0.0f}});
  for (int i = 0; i < 5000; ++i) far.insertKeyframe(distant, Isometry::Identity());
  EXPECT_NEAR(far.toCloud()->points[0].x, 1000.0015f, 2e-4);

  EXPECT_FALSE(map.insertKeyframe(cloud, Isometry(Eigen::Matrix4d::Constant(std::nan("")))));
  EXPECT_EQ(map.keyframes().size(), 1u);
}

TEST(VoxelMap, CoarserOutputMergesVoxels)
{
  VoxelMapSettings settings;
  settings.min_hits = 1;
  VoxelMap map(settings);
  std::vector<Eigen::Vector3f> grid;
  for (int x = 0; x < 10; ++x)
    for (int y = 0; y < 10; ++y) grid.emplace_back(0.01f * x + 0.005f, 0.01f * y + 0.005f, 0.005f);
  map.insertKeyframe(pointsAt(grid), Isometry::Identity());
  EXPECT_EQ(map.toCloud()->size(), 100u);
  EXPECT_EQ(map.toCloud(0.005)->size(), 100u) << "finer than the map: the map's voxels";
  EXPECT_EQ(map.toCloud(0.05)->size(), 4u);
}

// After loop closure moves the keyframes, the map rebuilt from their kept points equals a map
// built at the corrected poses in the first place.
TEST(VoxelMap, RebuildEqualsInsertingAtTheNewPoses)
{
  const Isometry T0 = scriptedCameraPose(0.0), T1 = scriptedCameraPose(0.5), T2 = scriptedCameraPose(1.0);
  const CloudNormal::Ptr c0 = renderedCloud(T0, 0), c1 = renderedCloud(T1, 1), c2 = renderedCloud(T2, 2);
  const Isometry drift = test::motion(0.0, 0.0, 3.0, 0.05, 0.0, 0.0);
  VoxelMap rebuilt{VoxelMapSettings()}, reference{VoxelMapSettings()};
  rebuilt.insertKeyframe(*c0, T0, 0.0);
  rebuilt.insertKeyframe(*c1, T1 * drift, 0.5);
  rebuilt.insertKeyframe(*c2, T2 * drift, 1.0);
  reference.insertKeyframe(*c0, T0);
  reference.insertKeyframe(*c1, T1);
  reference.insertKeyframe(*c2, T2);

  std::string error;
  EXPECT_FALSE(rebuilt.rebuild({T0, T1}, &error));
  EXPECT_NE(error.find("2 poses for 3 keyframes"), std::string::npos) << error;
  ASSERT_TRUE(rebuilt.rebuild({T0, T1, T2}, &error)) << error;
  EXPECT_EQ(rebuilt.voxelCount(), reference.voxelCount());
  EXPECT_EQ(rebuilt.size(), reference.size());
  EXPECT_TRUE(rebuilt.keyframes()[1].T_map_camera.isApprox(T1));
  EXPECT_EQ(rebuilt.keyframes()[2].stamp, 1.0);

  rebuilt.clear();
  EXPECT_EQ(rebuilt.size(), 0u);
  EXPECT_EQ(rebuilt.voxelCount(), 0u);
  EXPECT_TRUE(rebuilt.keyframes().empty());
  EXPECT_TRUE(rebuilt.toCloud()->empty());
}

TEST(MapIo, SavesReadablePcdAndPly)
{
  TempDir dir;
  VoxelMapSettings settings;
  settings.min_hits = 1;
  VoxelMap map(settings);
  map.insertKeyframe(*renderedCloud(scriptedCameraPose(0.0), 0), Isometry::Identity());
  const Cloud::Ptr cloud = map.toCloud();

  MapFileFormat format = MapFileFormat::Pcd;
  EXPECT_TRUE(mapFileFormatFromPath("/a/b/map.PLY", &format));
  EXPECT_EQ(format, MapFileFormat::Ply);
  EXPECT_FALSE(mapFileFormatFromPath("/a/b.pcd/map", &format));
  EXPECT_FALSE(parseMapFileFormat("obj", &format));

  const SaveResult pcd = saveCloudAtomically(*cloud, dir / "map.pcd", MapFileFormat::Pcd);
  ASSERT_TRUE(pcd.success) << pcd.message;
  EXPECT_EQ(pcd.count, cloud->size());
  Cloud loaded;
  ASSERT_EQ(pcl::io::loadPCDFile(dir / "map.pcd", loaded), 0);
  EXPECT_EQ(loaded.size(), cloud->size());
  EXPECT_FALSE(fs::exists(dir / "map.pcd.tmp"));

  const SaveResult ply = saveCloudAtomically(*cloud, dir / "map.ply", MapFileFormat::Ply);
  ASSERT_TRUE(ply.success) << ply.message;
  Cloud loaded_ply;
  ASSERT_EQ(pcl::io::loadPLYFile(dir / "map.ply", loaded_ply), 0);
  ASSERT_EQ(loaded_ply.size(), cloud->size());
  EXPECT_EQ(loaded_ply.points[7].r, cloud->points[7].r);
  EXPECT_FLOAT_EQ(loaded_ply.points[7].z, cloud->points[7].z);

  // Read untyped, as loadCloud does: PCL's conversion to a typed cloud indexes the empty point
  // buffer of a zero-point file (undefined behaviour that UBSan reports, in PCL's header).
  for (const MapFileFormat empty_format : {MapFileFormat::Pcd, MapFileFormat::Ply})
  {
    const std::string path = dir / ("empty." + toString(empty_format));
    ASSERT_TRUE(saveCloudAtomically(Cloud(), path, empty_format).success);
    pcl::PCLPointCloud2 empty;
    const int status = empty_format == MapFileFormat::Pcd ? pcl::io::loadPCDFile(path, empty)
                                                          : pcl::io::loadPLYFile(path, empty);
    EXPECT_EQ(status, 0) << path;
    EXPECT_EQ(static_cast<size_t>(empty.width) * empty.height, 0u) << path;
    EXPECT_TRUE(empty.data.empty()) << path;
  }

  Trajectory trajectory(3);
  for (size_t i = 0; i < trajectory.size(); ++i) trajectory[i].timestamp = 10.0 + i;
  const SaveResult tum = saveTrajectoryAtomically(trajectory, dir / "trajectory.txt");
  ASSERT_TRUE(tum.success) << tum.message;
  EXPECT_EQ(readTumTrajectory(dir / "trajectory.txt").size(), 3u);
}

// An unwritable path fails with the reason and leaves an older file as it was.
TEST(MapIo, AFailedSaveLeavesTheOldFile)
{
  TempDir dir;
  Cloud cloud;
  cloud.push_back(Point());
  const SaveResult missing = saveCloudAtomically(cloud, dir / "no/such/dir/map.pcd", MapFileFormat::Pcd);
  EXPECT_FALSE(missing.success);
  EXPECT_NE(missing.message.find("No such file or directory"), std::string::npos) << missing.message;
  EXPECT_FALSE(saveCloudAtomically(cloud, "", MapFileFormat::Pcd).success);

  const std::string path = dir / "map.pcd";
  ASSERT_TRUE(saveCloudAtomically(cloud, path, MapFileFormat::Pcd).success);
  const std::string old = readFile(path);
  cloud.push_back(Point());
  // A read-only directory stops anyone but root; a directory in the temporary file's place stops
  // root too.
  fs::create_directory(path + ".tmp");
  fs::permissions(dir / "", fs::perms::owner_read | fs::perms::owner_exec);
  for (const MapFileFormat format : {MapFileFormat::Pcd, MapFileFormat::Ply})
  {
    const SaveResult failed = saveCloudAtomically(cloud, path, format);
    EXPECT_FALSE(failed.success);
    EXPECT_NE(failed.message.find(path + ".tmp"), std::string::npos) << failed.message;
    EXPECT_EQ(readFile(path), old);
  }
  const SaveResult tum = saveTrajectoryAtomically(Trajectory(1), path);
  EXPECT_FALSE(tum.success);
  EXPECT_EQ(readFile(path), old);
}

int main(int argc, char** argv)
{
  testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}

// Coordinates whose voxel index does not fit (beyond 10 km) are skipped, not turned into undefined
// float-to-integer conversions; the rest of the keyframe still goes in.
TEST(VoxelMap, PointsFarBeyondTheRoomAreSkipped)
{
  VoxelMapSettings settings;
  settings.min_hits = 1;
  VoxelMap map(settings);
  const CloudNormal cloud =
      pointsAt({{0.005f, 0.005f, 0.005f}, {1e30f, 0.0f, 0.0f}, {0.0f, -3e9f, 0.0f}, {0.0f, 0.0f, 2e4f}});
  ASSERT_TRUE(map.insertKeyframe(cloud, Isometry::Identity()));
  EXPECT_EQ(map.size(), 1u);
  EXPECT_EQ(map.pointsOutOfRange(), 3u);
  // In range in the camera frame, out of it in the map's.
  Isometry far_away = Isometry::Identity();
  far_away.translation() = Eigen::Vector3d(0.0, 1e12, 0.0);
  ASSERT_TRUE(map.insertKeyframe(pointsAt({{0.0f, 0.0f, 0.0f}}), far_away));
  EXPECT_EQ(map.size(), 1u);
  EXPECT_EQ(map.pointsOutOfRange(), 4u);
  Cloud prior;
  prior.push_back(Point());
  prior.back().x = -5e5f;
  EXPECT_EQ(map.insertPrior(prior), 0u);
  EXPECT_EQ(map.priorSize(), 0u);
  EXPECT_EQ(map.pointsOutOfRange(), 5u);
  map.clear();
  EXPECT_EQ(map.pointsOutOfRange(), 0u);
}

// Colors are means: they round to the nearest value and stay within 0..255.
TEST(VoxelMap, MeanColorsRoundToTheNearest)
{
  VoxelMap map{VoxelMapSettings()};
  CloudNormal cloud = pointsAt({{0.002f, 0.002f, 0.002f}, {0.004f, 0.004f, 0.004f}}, 255);
  cloud.points[1].r = 0;     // mean 127.5: 128
  cloud.points[1].g = 254;   // mean 254.5: 255
  map.insertKeyframe(cloud, Isometry::Identity());
  const Cloud::Ptr out = map.toCloud();
  ASSERT_EQ(out->size(), 1u);
  EXPECT_EQ(out->points[0].r, 128);
  EXPECT_EQ(out->points[0].g, 255);
  EXPECT_EQ(out->points[0].b, 255);
}

// A copy for a rebuild off the map's lock shares the keyframes' points and rebuilds to the same map.
TEST(VoxelMap, ACopyWithoutVoxelsSharesThePointsAndRebuildsTheSameMap)
{
  const Isometry T0 = scriptedCameraPose(0.0), T1 = scriptedCameraPose(0.5);
  VoxelMap map{VoxelMapSettings()};
  map.insertKeyframe(*renderedCloud(T0, 0), T0, 0.0);
  map.insertKeyframe(*renderedCloud(T1, 1), T1, 0.5);
  VoxelMap copy = map.withoutVoxels();
  EXPECT_EQ(copy.voxelCount(), 0u);
  ASSERT_EQ(copy.keyframes().size(), 2u);
  EXPECT_EQ(copy.keyframes()[1].points.get(), map.keyframes()[1].points.get()) << "the points are copied";
  EXPECT_LT(copy.bytes() * 2, map.bytes() * 1) << "the copy holds no voxels";
  std::string error;
  ASSERT_TRUE(copy.rebuild({T0, T1}, &error)) << error;
  EXPECT_EQ(copy.voxelCount(), map.voxelCount());
  EXPECT_EQ(copy.size(), map.size());
  EXPECT_EQ(copy.toCloud()->size(), map.toCloud()->size());
}

// overlap(): the share of a view that confirmed voxels already cover, tolerant of a few centimetres
// of drift; what the revisit check of KeyframeMapper decides by.
TEST(VoxelMap, OverlapMeasuresHowMuchOfAViewTheMapCovers)
{
  const Isometry T0 = scriptedCameraPose(0.0);
  const CloudNormal::Ptr view = renderedCloud(T0, 0), again = renderedCloud(T0, 7);
  VoxelMap map{VoxelMapSettings()};
  EXPECT_EQ(map.overlap(*view, T0), 0.0) << "an empty map covers nothing";
  map.insertKeyframe(*view, T0);
  EXPECT_EQ(map.overlap(*again, T0), 0.0) << "one keyframe confirms nothing";
  map.insertKeyframe(*renderedCloud(T0, 1), T0);
  const double same = map.overlap(*again, T0);
  const double drifted = map.overlap(*again, T0 * test::motion(0.0, 0.0, 0.5, 0.02, 0.0, 0.01));
  // Half a loop away, looking the other way: another part of the room.
  const Isometry T_other = scriptedCameraPose(15.0);
  const double other = map.overlap(*renderedCloud(T_other, 2), T_other);
  std::printf("overlap: same view %.3f, 2 cm / 0.5 deg off %.3f, another view %.3f\n", same, drifted, other);
  EXPECT_GT(same, 0.97);
  EXPECT_GT(drifted, 0.9);
  EXPECT_LT(other, 0.5);
  EXPECT_EQ(map.overlap(*again, Isometry(Eigen::Matrix4d::Constant(std::nan("")))), 0.0);
  EXPECT_EQ(map.overlap(CloudNormal(), T0), 0.0);
}
