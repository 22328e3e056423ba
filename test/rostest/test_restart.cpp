// Crash and restart. The map accumulator runs in a process of its own (nodelet standalone, started
// by this test) beside the chain: it autosaves, is killed with SIGKILL, and started again with
// ~load_map continues on the saved map (every saved voxel is still in it) and grows on top of it.
// A process killed while it saves (again and again, at random moments) always leaves a complete
// file: the previous one or the new one, never a part.
#include <signal.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <random>
#include <set>
#include <string>
#include <tuple>

#include <gtest/gtest.h>
#include <ros/ros.h>

#include <kinect_mapping/SaveMap.h>
#include <kinect_mapping/map_io.h>
#include <kinect_mapping/types.h>

#include "map_services_client.h"

namespace fs = std::filesystem;
using namespace kinect_mapping;
using test::makeTempDir;
using test::waitFor;

namespace
{
const std::string kNode = "/mapping/map_accumulator";

// The voxels (1 cm, the map's leaf) the points of a cloud fall into.
std::set<std::tuple<int, int, int>> voxelsOf(const Cloud& cloud)
{
  std::set<std::tuple<int, int, int>> voxels;
  for (const Point& p : cloud.points)
    voxels.insert({static_cast<int>(std::floor(p.x / 0.01f)), static_cast<int>(std::floor(p.y / 0.01f)),
                   static_cast<int>(std::floor(p.z / 0.01f))});
  return voxels;
}

class RestartTest : public ::testing::Test
{
protected:
  void SetUp() override
  {
    dir_ = makeTempDir("test_restart");
    ASSERT_FALSE(dir_.empty());
  }

  void TearDown() override
  {
    stop(SIGTERM);
    std::error_code ignored;
    fs::remove_all(dir_, ignored);
  }

  // The map accumulator in a process of its own, with the chain's parameters plus these.
  void start(const std::string& load_map, double autosave_period, const std::string& autosave_path)
  {
    ros::param::set(kNode + "/load_map", load_map);
    ros::param::set(kNode + "/autosave_period", autosave_period);
    ros::param::set(kNode + "/autosave_path", autosave_path);
    diagnostics_.clear();
    pid_ = ::fork();
    ASSERT_GE(pid_, 0);
    if (pid_ == 0)
    {
      // rosrun execs the nodelet executable: this pid is the map accumulator's process.
      ::execlp("rosrun", "rosrun", "nodelet", "nodelet", "standalone", "kinect_mapping/MapAccumulator",
               "__name:=map_accumulator", "__ns:=/mapping", static_cast<char*>(nullptr));
      ::_exit(127);
    }
  }

  void stop(int signal)
  {
    if (pid_ <= 0) return;
    ::kill(pid_, signal);
    int status = 0;
    ::waitpid(pid_, &status, 0);
    pid_ = -1;
  }

  size_t points() { return diagnostics_.points(); }
  size_t keyframes() { return diagnostics_.keyframes(); }

  static SaveMap::Response saveMap(const std::string& path) { return test::saveMap(kNode, path, "", 0.0, 10.0); }

  fs::path dir_;
  pid_t pid_ = -1;
  test::MapDiagnostics diagnostics_{kNode};
};
}  // namespace

TEST_F(RestartTest, KilledMapAccumulatorContinuesOnTheSavedMap)
{
  const std::string autosave = (dir_ / "autosave.pcd").string();
  start("", 1.0, autosave);
  ASSERT_TRUE(waitFor([&] { return points() > 20000 && keyframes() >= 3; }, 45))
      << "the map did not grow: " << points() << " points, " << keyframes() << " keyframes";
  ASSERT_TRUE(waitFor([&] { return fs::exists(autosave); }, 5)) << "no autosave in " << autosave;

  const std::string saved_path = (dir_ / "saved.pcd").string();
  const SaveMap::Response saved_response = saveMap(saved_path);
  ASSERT_TRUE(saved_response.success) << saved_response.message;
  ros::WallDuration(1.5).sleep();  // one more autosave of the map as it grew
  stop(SIGKILL);

  // What the killed process left: the autosave is a whole map, at most a period old.
  Cloud autosaved, saved;
  std::string error;
  ASSERT_TRUE(loadCloud(autosave, &autosaved, &error)) << error;
  EXPECT_GE(autosaved.size(), saved_response.points) << "the autosave after ~save_map holds at least what it saved";
  ASSERT_TRUE(loadCloud(saved_path, &saved, &error)) << error;
  ASSERT_EQ(saved.size(), saved_response.points);

  // The restart continues on the saved map.
  start(saved_path, 0.0, "");
  ASSERT_TRUE(waitFor([&] { return points() >= saved.size(); }, 20))
      << "the restarted map has " << points() << " points, the saved map " << saved.size();
  ASSERT_TRUE(waitFor([&] { return points() > saved.size() + 2000 && keyframes() >= 2; }, 30))
      << "the map did not grow on top of the loaded one: " << points() << " points, " << keyframes()
      << " keyframes, " << saved.size() << " loaded";

  const std::string after_path = (dir_ / "after.pcd").string();
  const SaveMap::Response after_response = saveMap(after_path);
  ASSERT_TRUE(after_response.success) << after_response.message;
  Cloud after;
  ASSERT_TRUE(loadCloud(after_path, &after, &error)) << error;
  const auto saved_voxels = voxelsOf(saved), after_voxels = voxelsOf(after);
  size_t kept = 0;
  for (const auto& voxel : saved_voxels) kept += after_voxels.count(voxel);
  EXPECT_GE(static_cast<double>(kept), 0.999 * static_cast<double>(saved_voxels.size()))
      << kept << " of the " << saved_voxels.size() << " loaded voxels are still in the map";
  EXPECT_GT(after_voxels.size(), saved_voxels.size());
  std::printf("saved %zu points (autosave at the kill: %zu); restarted map: %zu points, %zu of the saved voxels kept\n",
              saved.size(), autosaved.size(), after.size(), kept);
}

// A child process writes maps of changing sizes in a loop and is killed at random moments; the
// file it writes must always load whole, as one of the maps it wrote.
TEST(AtomicSave, KilledDuringSaveLeavesACompleteFile)
{
  const fs::path dir = makeTempDir("test_restart_kill");
  ASSERT_FALSE(dir.empty());
  const std::string path = (dir / "map.pcd").string();
  // Map i: 150000 + 1000 * (i % 50) points; point j at (i, j, 0).
  const auto makeMap = [](int i) {
    Cloud cloud;
    const int count = 150000 + 1000 * (i % 50);
    cloud.resize(static_cast<size_t>(count));
    for (int j = 0; j < count; ++j)
    {
      cloud.points[j].getVector3fMap() = Eigen::Vector3f(static_cast<float>(i), static_cast<float>(j), 0.0f);
      cloud.points[j].rgba = 0xff808080u;
    }
    cloud.width = static_cast<uint32_t>(count);
    cloud.height = 1;
    return cloud;
  };
  ASSERT_TRUE(saveCloudAtomically(makeMap(0), path, MapFileFormat::Pcd).success);

  std::mt19937 random(7);
  std::uniform_int_distribution<int> delay_ms(30, 400);
  int killed_during_save = 0;
  for (int round = 0; round < 12; ++round)
  {
    const pid_t child = ::fork();
    ASSERT_GE(child, 0);
    if (child == 0)
    {
      for (int i = 1 + 100 * round;; ++i) saveCloudAtomically(makeMap(i), path, MapFileFormat::Pcd);
    }
    ros::WallDuration(delay_ms(random) / 1000.0).sleep();
    ::kill(child, SIGKILL);
    int status = 0;
    ::waitpid(child, &status, 0);
    ASSERT_TRUE(WIFSIGNALED(status));
    killed_during_save += fs::exists(path + ".tmp") && fs::file_size(path + ".tmp") > 0;

    Cloud loaded;
    std::string error;
    ASSERT_TRUE(loadCloud(path, &loaded, &error)) << "round " << round << ": " << error;
    ASSERT_FALSE(loaded.empty());
    const int i = static_cast<int>(loaded.points[0].x);
    ASSERT_EQ(loaded.size(), static_cast<size_t>(150000 + 1000 * (i % 50))) << "round " << round << ", map " << i;
    for (size_t j = 0; j < loaded.size(); j += 997)
      ASSERT_EQ(loaded.points[j].y, static_cast<float>(j)) << "round " << round << ", map " << i << ", point " << j;
    ASSERT_EQ(loaded.points.back().x, static_cast<float>(i));
  }
  std::printf("%d of 12 kills hit a save in progress; the file was whole every time\n", killed_during_save);
  // Most of a save's time is the writing: most kills must have hit one.
  EXPECT_GE(killed_during_save, 4) << "the kills did not hit saves; the test did not test";
  std::error_code ignored;
  fs::remove_all(dir, ignored);
}

int main(int argc, char** argv)
{
  ::testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "test_restart");
  ros::AsyncSpinner spinner(1);
  spinner.start();
  return RUN_ALL_TESTS();
}
