// The map accumulator on keyframes of the simulated room: its worker inserts them, a full queue
// drops the oldest, pause and clear hold or empty the map, and the trajectory skips steps too
// small to matter.
#include <gtest/gtest.h>

#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <filesystem>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include <unistd.h>

#include <kinect_mapping/depth_to_cloud.h>
#include <kinect_mapping/downsample.h>
#include <kinect_mapping/map_accumulator.h>
#include <kinect_mapping/sim/simulated_scene.h>

#include "simulated_keyframe.h"
#include "test_data.h"

using namespace kinect_mapping;

namespace
{
constexpr double kSpacing = 1.25;  // s between keyframes (about 0.3 m)

struct Keyframe
{
  double stamp;
  Isometry T_odom_camera;
  CloudNormal::ConstPtr cloud;
};

// Consecutive keyframes along the scripted path, the first at the odometry's origin; rendered
// once for all tests.
const std::vector<Keyframe>& keyframes()
{
  static const std::vector<Keyframe> result = [] {
    std::vector<Keyframe> frames;
    const SimulatedScene scene = makeIndoorRoom(1);
    const Isometry T_odom_world = scriptedCameraPose(0.0).inverse();
    for (int k = 0; k < 8; ++k)
    {
      const double t = k * kSpacing;
      const Isometry T_world_camera = scriptedCameraPose(t);
      frames.push_back({1000.0 + t, orthonormalized(T_odom_world * T_world_camera),
                        test::simulatedKeyframeCloud(scene, T_world_camera, static_cast<unsigned>(100 + k))});
    }
    return frames;
  }();
  return result;
}

// Loop closure off: these tests are about the accumulator, not about closing loops.
MapAccumulatorSettings withoutLoops()
{
  MapAccumulatorSettings settings;
  settings.loop_closure.enabled = false;
  return settings;
}

// The camera's mount on the base; the path is of the base.
const Isometry kT_base_camera = test::motion(-90.0, 0.0, -90.0, 0.1, 0.0, 0.3);

// What the accumulator reports of the keyframes, and a gate that holds the worker inside a
// keyframe's locate() until the test opens it.
class Recorder
{
public:
  AccumulatorKeyframe keyframe(size_t k, bool gated = false)
  {
    AccumulatorKeyframe keyframe;
    keyframe.cloud = keyframes()[k].cloud;
    keyframe.stamp = keyframes()[k].stamp;
    keyframe.locate = [this, k, gated](Isometry* T_odom_camera, Isometry* T_camera_path) {
      if (gated)
      {
        std::unique_lock<std::mutex> lock(mutex_);
        ++located_in_gate_;
        changed_.notify_all();
        changed_.wait(lock, [this] { return gate_open_; });
      }
      *T_odom_camera = keyframes()[k].T_odom_camera;
      *T_camera_path = kT_base_camera.inverse();
      return true;
    };
    keyframe.inserted = [this](const Trajectory& path) {
      std::lock_guard<std::mutex> lock(mutex_);
      inserted_.push_back(path.empty() ? -1.0 : path.back().timestamp);
      last_path_ = path;
      changed_.notify_all();
    };
    return keyframe;
  }

  bool waitForInserted(size_t count)
  {
    std::unique_lock<std::mutex> lock(mutex_);
    return changed_.wait_for(lock, std::chrono::seconds(60), [&] { return inserted_.size() >= count; });
  }
  bool waitInGate()
  {
    std::unique_lock<std::mutex> lock(mutex_);
    return changed_.wait_for(lock, std::chrono::seconds(10), [&] { return located_in_gate_ > 0; });
  }
  void openGate()
  {
    std::lock_guard<std::mutex> lock(mutex_);
    gate_open_ = true;
    changed_.notify_all();
  }
  std::vector<double> inserted()
  {
    std::lock_guard<std::mutex> lock(mutex_);
    return inserted_;
  }
  Trajectory lastPath()
  {
    std::lock_guard<std::mutex> lock(mutex_);
    return last_path_;
  }

private:
  std::mutex mutex_;
  std::condition_variable changed_;
  std::vector<double> inserted_;  // the stamp of each inserted keyframe (the newest in its path)
  Trajectory last_path_;
  int located_in_gate_ = 0;
  bool gate_open_ = false;
};

std::string temporaryPath(const std::string& name)
{
  return "/tmp/test_map_accumulator_" + std::to_string(::getpid()) + "_" + name;
}
}  // namespace

TEST(MapAccumulator, KeyframesGoIntoTheMapAndThePath)
{
  Recorder recorder;
  MapAccumulator accumulator(withoutLoops(), {});
  for (size_t k = 0; k < 4; ++k) EXPECT_TRUE(accumulator.add(recorder.keyframe(k)).queued);
  ASSERT_TRUE(recorder.waitForInserted(4));
  EXPECT_EQ(recorder.inserted(), std::vector<double>({1000.0, 1000.0 + kSpacing, 1000.0 + 2 * kSpacing,
                                                      1000.0 + 3 * kSpacing}));

  const MapAccumulatorStats stats = accumulator.stats();
  EXPECT_EQ(stats.keyframes, 4u);
  EXPECT_EQ(stats.graph_keyframes, 4u);
  EXPECT_EQ(stats.revisits, 0u);
  EXPECT_EQ(stats.keyframes_dropped, 0u);
  EXPECT_GT(stats.points, 1000u);
  EXPECT_GE(stats.voxels, stats.points);
  EXPECT_GT(stats.bytes, 0u);
  EXPECT_EQ(accumulator.toCloud()->size(), stats.points);

  // Without a loop closure the path is the odometry's, moved to the base.
  const Trajectory path = recorder.lastPath();
  ASSERT_EQ(path.size(), 4u);
  for (size_t k = 0; k < path.size(); ++k)
  {
    const Isometry expected = keyframes()[k].T_odom_camera * kT_base_camera.inverse();
    EXPECT_LT(test::translationError(path[k].pose, expected), 1e-9);
    EXPECT_LT(test::rotationErrorDeg(path[k].pose, expected), 1e-6);
  }
  EXPECT_TRUE(accumulator.mapToOdom().isApprox(Isometry::Identity()));
}

TEST(MapAccumulator, AFullQueueDropsTheOldestAndCountsIt)
{
  Recorder recorder;
  MapAccumulator accumulator(withoutLoops(), {});
  ASSERT_EQ(accumulator.settings().max_pending_keyframes, 4u);
  accumulator.add(recorder.keyframe(0, true));
  ASSERT_TRUE(recorder.waitInGate()) << "the worker took the first keyframe";
  for (size_t k = 1; k <= 4; ++k)
  {
    const AccumulatorAdmission admission = accumulator.add(recorder.keyframe(k));
    EXPECT_TRUE(admission.queued);
    EXPECT_FALSE(admission.dropped) << "keyframe " << k << " fits";
  }
  const AccumulatorAdmission full = accumulator.add(recorder.keyframe(5));
  EXPECT_TRUE(full.queued);
  EXPECT_TRUE(full.dropped);
  EXPECT_EQ(full.dropped_stamp, keyframes()[1].stamp) << "the oldest waiting one";
  EXPECT_EQ(full.dropped_total, 1u);
  EXPECT_EQ(accumulator.stats().keyframes_dropped, 1u);

  recorder.openGate();
  ASSERT_TRUE(recorder.waitForInserted(5));
  std::vector<double> expected;
  for (const size_t k : {0, 2, 3, 4, 5}) expected.push_back(keyframes()[k].stamp);
  EXPECT_EQ(recorder.inserted(), expected);
  EXPECT_EQ(accumulator.stats().keyframes, 5u);
  EXPECT_EQ(accumulator.stats().keyframes_dropped, 1u);
}

// After a loss of tracking the keyframes join only the pose graph until a loop closes or
// max_relocalization_keyframes have come; the loss passes to the next keyframe when its own is
// dropped from the queue.
TEST(MapAccumulator, AfterALossOfTrackingKeyframesStayOutOfTheMapUntilRelocalized)
{
  Recorder recorder;
  std::vector<AccumulatorRelocalization> events;
  std::mutex events_mutex;
  MapAccumulatorCallbacks callbacks;
  callbacks.relocalization = [&](const AccumulatorRelocalization& event) {
    std::lock_guard<std::mutex> lock(events_mutex);
    events.push_back(event);
  };
  MapAccumulatorSettings settings;  // loop closure on: no loop is possible among these few keyframes
  settings.loop_closure.max_relocalization_keyframes = 3;
  MapAccumulator accumulator(settings, callbacks);
  accumulator.add(recorder.keyframe(0, true));
  ASSERT_TRUE(recorder.waitInGate());
  AccumulatorKeyframe lost = recorder.keyframe(1);
  lost.after_tracking_loss = true;
  accumulator.add(std::move(lost));
  for (size_t k = 2; k <= 5; ++k) accumulator.add(recorder.keyframe(k));
  ASSERT_EQ(accumulator.stats().keyframes_dropped, 1u) << "keyframe 1 was dropped, its loss passed on to 2";
  recorder.openGate();
  ASSERT_TRUE(recorder.waitForInserted(5));
  const MapAccumulatorStats stats = accumulator.stats();
  EXPECT_EQ(stats.graph_keyframes, 5u);
  // 0 mapped; 2, 3 and 4 relocalizing (4 the third: mapping resumes after it); 5 mapped.
  EXPECT_EQ(stats.keyframes, 2u);
  EXPECT_FALSE(stats.relocalizing);
  std::lock_guard<std::mutex> lock(events_mutex);
  ASSERT_EQ(events.size(), 2u);
  EXPECT_TRUE(events[0].started);
  EXPECT_EQ(events[0].stamp, keyframes()[2].stamp);
  EXPECT_FALSE(events[1].started);
  EXPECT_FALSE(events[1].by_loop_closure);
  EXPECT_EQ(events[1].stamp, keyframes()[4].stamp);
}

TEST(MapAccumulator, PauseStopsInsertion)
{
  Recorder recorder;
  MapAccumulator accumulator(withoutLoops(), {});
  EXPECT_FALSE(accumulator.pause()) << "was not paused";
  EXPECT_TRUE(accumulator.pause()) << "already paused";
  EXPECT_TRUE(accumulator.paused());
  const AccumulatorAdmission admission = accumulator.add(recorder.keyframe(0));
  EXPECT_FALSE(admission.queued);
  EXPECT_FALSE(admission.dropped);

  EXPECT_TRUE(accumulator.resume()) << "was paused";
  EXPECT_FALSE(accumulator.resume()) << "not paused any more";
  EXPECT_FALSE(accumulator.paused());
  EXPECT_TRUE(accumulator.add(recorder.keyframe(1)).queued);
  ASSERT_TRUE(recorder.waitForInserted(1));
  EXPECT_EQ(recorder.inserted(), std::vector<double>({keyframes()[1].stamp})) << "the paused keyframe is gone";
  EXPECT_EQ(accumulator.stats().keyframes, 1u);
  EXPECT_EQ(accumulator.stats().graph_keyframes, 1u);
}

TEST(MapAccumulator, ClearEmptiesTheMapAndTheTrajectory)
{
  Recorder recorder, after;
  int cleared = 0;
  MapAccumulatorCallbacks callbacks;
  callbacks.cleared = [&cleared] { ++cleared; };
  MapAccumulator accumulator(withoutLoops(), callbacks);
  for (size_t k = 0; k < 3; ++k) accumulator.add(recorder.keyframe(k));
  ASSERT_TRUE(recorder.waitForInserted(3));
  for (size_t k = 0; k < 3; ++k) accumulator.recordPose(keyframes()[k].stamp, keyframes()[k].T_odom_camera);
  ASSERT_EQ(accumulator.odometryTrajectory().size(), 3u);
  ASSERT_GT(accumulator.stats().points, 0u);

  accumulator.clear();
  EXPECT_EQ(cleared, 1);
  const MapAccumulatorStats stats = accumulator.stats();
  EXPECT_EQ(stats.points, 0u);
  EXPECT_EQ(stats.voxels, 0u);
  EXPECT_EQ(stats.keyframes, 0u);
  EXPECT_EQ(stats.loops_closed, 0u);
  EXPECT_TRUE(accumulator.toCloud()->empty());
  EXPECT_TRUE(accumulator.odometryTrajectory().empty());
  EXPECT_TRUE(accumulator.correctedTrajectory().empty());
  EXPECT_TRUE(accumulator.mapToOdom().isApprox(Isometry::Identity()));

  // A keyframe in work across a clear belongs to the old map; the next one starts the new map and
  // the pose graph afresh.
  accumulator.add(after.keyframe(3, true));
  ASSERT_TRUE(after.waitInGate());
  accumulator.clear();
  after.openGate();
  accumulator.add(after.keyframe(4));
  ASSERT_TRUE(after.waitForInserted(1));
  EXPECT_EQ(after.inserted(), std::vector<double>({keyframes()[4].stamp}));
  EXPECT_EQ(after.lastPath().size(), 1u);
  EXPECT_EQ(accumulator.stats().keyframes, 1u);
  EXPECT_EQ(accumulator.stats().graph_keyframes, 1u);
  EXPECT_EQ(cleared, 2);
}

TEST(MapAccumulator, TheTrajectorySkipsStepsBelowAMillimetreAndAMilliradian)
{
  MapAccumulator accumulator(withoutLoops(), {});
  const Isometry start = test::motion(10.0, 20.0, 30.0, 1.0, 2.0, 3.0);
  const auto moved = [&start](double metres, double radians) {
    return start * test::motion(0.0, 0.0, radians * 180.0 / M_PI, metres, 0.0, 0.0);
  };
  accumulator.recordPose(0.0, start);
  accumulator.recordPose(0.1, moved(0.0005, 0.0));     // skipped: both below
  accumulator.recordPose(0.2, moved(0.0005, 0.0005));  // skipped: both below
  accumulator.recordPose(0.3, moved(0.002, 0.0));      // kept: the translation
  accumulator.recordPose(0.4, moved(0.002, 0.0005));   // skipped: against the pose at 0.3
  accumulator.recordPose(0.5, moved(0.002, 0.002));    // kept: the rotation
  const Trajectory trajectory = accumulator.odometryTrajectory();
  ASSERT_EQ(trajectory.size(), 3u);
  EXPECT_EQ(trajectory[0].timestamp, 0.0);
  EXPECT_EQ(trajectory[1].timestamp, 0.3);
  EXPECT_EQ(trajectory[2].timestamp, 0.5);
  EXPECT_TRUE(trajectory[1].pose.isApprox(moved(0.002, 0.0)));

  // No keyframe, no loop: the corrected trajectory is the odometry's, and that is what is saved.
  const Trajectory corrected = accumulator.correctedTrajectory();
  ASSERT_EQ(corrected.size(), trajectory.size());
  for (size_t i = 0; i < corrected.size(); ++i) EXPECT_TRUE(corrected[i].pose.isApprox(trajectory[i].pose));
  const std::string path = temporaryPath("trajectory.txt");
  const SaveResult saved = accumulator.saveTrajectory(path);
  EXPECT_TRUE(saved.success) << saved.message;
  EXPECT_EQ(saved.count, 3u);
  EXPECT_EQ(readTumTrajectory(path).size(), 3u);
  std::remove(path.c_str());
}

// The odometry loses track after keyframe 2 and restarts, off by the motion it missed; with loop
// closure off nothing places what follows. The saved trajectory keeps to the first segment's frame
// and the rest goes to trajectory_segments/01.txt beside it, the poses tracked between the restart
// and the next keyframe with it.
TEST(MapAccumulator, WhatNoLoopPlacesAfterALossIsSavedAsASegmentOfItsOwn)
{
  Recorder recorder;
  MapAccumulator accumulator(withoutLoops(), {});
  const Isometry missed = test::motion(0.0, 30.0, 0.0, 0.4, 0.0, 0.1);
  const auto record = [&](size_t k, double after, bool lost) {
    const Isometry step = test::motion(0.0, 0.5, 0.0, 0.02, 0.0, 0.0);
    const Isometry T = (lost || k >= 3 ? missed : Isometry::Identity()) * keyframes()[k].T_odom_camera;
    accumulator.recordPose(keyframes()[k].stamp + after, after > 0.0 ? T * step : T, lost);
  };
  for (size_t k = 0; k < 3; ++k)
  {
    record(k, 0.0, false);
    accumulator.add(recorder.keyframe(k));
    ASSERT_TRUE(recorder.waitForInserted(k + 1));  // one at a time: a full queue drops the oldest
    record(k, 0.5, false);
  }
  // The restart: tracked poses before the keyframe that follows the loss, then that keyframe.
  accumulator.recordPose(keyframes()[2].stamp + 0.9, missed * keyframes()[2].T_odom_camera, true);
  record(3, 0.0, true);
  AccumulatorKeyframe after_loss = recorder.keyframe(3);
  after_loss.after_tracking_loss = true;
  after_loss.locate = [](Isometry* T_odom_camera, Isometry* T_camera_path) {
    *T_odom_camera = test::motion(0.0, 30.0, 0.0, 0.4, 0.0, 0.1) * keyframes()[3].T_odom_camera;
    *T_camera_path = kT_base_camera.inverse();
    return true;
  };
  accumulator.add(std::move(after_loss));
  ASSERT_TRUE(recorder.waitForInserted(4));
  record(3, 0.5, false);
  for (size_t k = 4; k < 6; ++k)
  {
    AccumulatorKeyframe keyframe = recorder.keyframe(k);
    keyframe.locate = [k, missed](Isometry* T_odom_camera, Isometry* T_camera_path) {
      *T_odom_camera = missed * keyframes()[k].T_odom_camera;
      *T_camera_path = kT_base_camera.inverse();
      return true;
    };
    record(k, 0.0, false);
    accumulator.add(std::move(keyframe));
    ASSERT_TRUE(recorder.waitForInserted(k + 1));
    record(k, 0.5, false);
  }

  const Trajectory main = accumulator.correctedTrajectory();
  const std::vector<Trajectory> others = accumulator.otherSegments();
  ASSERT_EQ(main.size(), 6u) << "the poses before the loss";
  EXPECT_EQ(main.back().timestamp, keyframes()[2].stamp + 0.5);
  ASSERT_EQ(others.size(), 1u);
  ASSERT_EQ(others[0].size(), 7u) << "the restart's pose, then keyframes 3 to 5 and a pose after each";
  EXPECT_EQ(others[0].front().timestamp, keyframes()[2].stamp + 0.9);

  const std::string dir = temporaryPath("segments");
  std::filesystem::create_directories(dir);
  const SaveResult saved = accumulator.saveTrajectory(dir + "/trajectory.txt");
  ASSERT_TRUE(saved.success) << saved.message;
  EXPECT_EQ(saved.count, main.size());
  EXPECT_NE(saved.message.find("1 other trajectory segment"), std::string::npos) << saved.message;
  EXPECT_EQ(readTumTrajectory(dir + "/trajectory.txt").size(), main.size());
  EXPECT_EQ(readTumTrajectory(dir + "/trajectory_segments/01.txt").size(), others[0].size());
  EXPECT_FALSE(std::filesystem::exists(dir + "/trajectory_segments/02.txt"));
  // A reset leaves one segment: the old segment file goes with the next save.
  accumulator.clear();
  accumulator.recordPose(1.0, Isometry::Identity());
  ASSERT_TRUE(accumulator.saveTrajectory(dir + "/trajectory.txt").success);
  EXPECT_FALSE(std::filesystem::exists(dir + "/trajectory_segments"));
  std::filesystem::remove_all(dir);
}

TEST(MapAccumulator, PublishesTheMapOnlyWhenChangedAndWanted)
{
  Recorder recorder;
  std::mutex mutex;
  std::condition_variable changed;
  bool wanted = false;
  int asked = 0;
  std::vector<size_t> published;
  MapAccumulatorCallbacks callbacks;
  callbacks.map_wanted = [&] {
    std::lock_guard<std::mutex> lock(mutex);
    ++asked;
    changed.notify_all();
    return wanted;
  };
  callbacks.publish_map = [&](Cloud::Ptr map) {
    std::lock_guard<std::mutex> lock(mutex);
    published.push_back(map->size());
    changed.notify_all();
  };
  MapAccumulator accumulator(withoutLoops(), callbacks);
  accumulator.add(recorder.keyframe(0));
  ASSERT_TRUE(recorder.waitForInserted(1));

  // Nobody wants it: the change stays pending.
  accumulator.requestPublish();
  {
    std::unique_lock<std::mutex> lock(mutex);
    ASSERT_TRUE(changed.wait_for(lock, std::chrono::seconds(10), [&] { return asked == 1; }));
    EXPECT_TRUE(published.empty());
    wanted = true;
  }
  accumulator.requestPublish();
  {
    std::unique_lock<std::mutex> lock(mutex);
    ASSERT_TRUE(changed.wait_for(lock, std::chrono::seconds(10), [&] { return published.size() == 1; }));
    EXPECT_EQ(published[0], accumulator.stats().points);
  }
  // Unchanged since: nothing to publish.
  accumulator.requestPublish();
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  {
    std::lock_guard<std::mutex> lock(mutex);
    EXPECT_EQ(published.size(), 1u);
    EXPECT_EQ(asked, 2);
  }
}

TEST(MapAccumulator, AutosavesOnlyAChangedMapAndLoadsItBack)
{
  Recorder recorder;
  MapAccumulator accumulator(withoutLoops(), {});
  const std::string path = temporaryPath("autosave.pcd");
  SaveResult result;
  EXPECT_FALSE(accumulator.autosave(path, MapFileFormat::Pcd, &result)) << "nothing mapped yet";
  for (size_t k = 0; k < 3; ++k) accumulator.add(recorder.keyframe(k));
  ASSERT_TRUE(recorder.waitForInserted(3));
  ASSERT_TRUE(accumulator.autosave(path, MapFileFormat::Pcd, &result));
  EXPECT_TRUE(result.success) << result.message;
  EXPECT_EQ(result.count, accumulator.stats().points);
  EXPECT_FALSE(accumulator.autosave(path, MapFileFormat::Pcd, &result)) << "unchanged";

  MapAccumulator next(withoutLoops(), {});
  const AccumulatorPrior prior = next.loadPrior(path);
  EXPECT_TRUE(prior.success) << prior.error;
  EXPECT_EQ(prior.points, accumulator.stats().points);
  EXPECT_GT(prior.voxels, 0u);
  EXPECT_GT(next.stats().points, 0u);
  EXPECT_FALSE(next.loadPrior(temporaryPath("missing.pcd")).success);

  accumulator.clear();
  EXPECT_TRUE(accumulator.autosave(path, MapFileFormat::Pcd, &result)) << "a clear is a change";
  EXPECT_EQ(result.count, 0u);
  std::remove(path.c_str());
}

TEST(MapAccumulator, SaveMapRefusesWhatItCannotWrite)
{
  MapAccumulator accumulator(withoutLoops(), {});
  bool refused = false;
  SaveResult result = accumulator.saveMap(temporaryPath("map.xyz"), "", 0.0, &refused);
  EXPECT_FALSE(result.success);
  EXPECT_TRUE(refused);
  EXPECT_NE(result.message.find("cannot tell the format"), std::string::npos) << result.message;
  result = accumulator.saveMap(temporaryPath("map.pcd"), "las", 0.0, &refused);
  EXPECT_TRUE(refused);
  result = accumulator.saveMap(temporaryPath("map.pcd"), "", -1.0, &refused);
  EXPECT_TRUE(refused);
  const std::string path = temporaryPath("map.ply");
  result = accumulator.saveMap(path, "", 0.0, &refused);
  EXPECT_FALSE(refused);
  EXPECT_TRUE(result.success) << result.message;
  std::remove(path.c_str());
}

// Two loops of the room, the second drifted by 1 cm and 0.3 deg: the revisit closes a loop, which
// moves map -> odom, rebuilds the map and corrects the trajectory.
TEST(MapAccumulator, ALoopClosureMovesMapToOdomAndRebuildsTheMap)
{
  constexpr double kPeriod = 30.0;  // s, one loop of the scripted path
  const SimulatedScene scene = makeIndoorRoom(1);
  const SimulatedCameraSettings camera;
  const Isometry T_odom_world = scriptedCameraPose(0.0).inverse();
  const Isometry drift = test::motion(0.0, 0.3, 0.0, 0.01, 0.0, 0.0);

  std::mutex mutex;
  std::condition_variable changed;
  size_t inserted = 0;
  std::vector<AccumulatorLoopClosure> closures;
  std::vector<AccumulatorRebuild> rebuilds;
  MapAccumulatorCallbacks callbacks;
  callbacks.loop_closed = [&](const AccumulatorLoopClosure& closure) {
    std::lock_guard<std::mutex> lock(mutex);
    closures.push_back(closure);
  };
  callbacks.rebuilt = [&](const AccumulatorRebuild& rebuild) {
    std::lock_guard<std::mutex> lock(mutex);
    rebuilds.push_back(rebuild);
  };
  MapAccumulator accumulator(MapAccumulatorSettings(), callbacks);
  const int per_loop = static_cast<int>(kPeriod / kSpacing);
  for (int k = 0; k < 2 * per_loop; ++k)
  {
    const double t = k * kSpacing + (k >= per_loop ? 0.5 * kSpacing : 0.0);
    const Isometry T_world_camera = scriptedCameraPose(t);
    const RenderedFrame frame = renderFrame(scene, T_world_camera, camera, static_cast<unsigned>(100 + k));
    const DepthImageView depth{reinterpret_cast<const uint8_t*>(frame.depth_mm.data()), frame.width, frame.height,
                               2 * frame.width};
    std::string error;
    const Cloud::Ptr organized = depthToCloud(depth, camera.intrinsics, DepthToCloudSettings(), nullptr, &error);
    ASSERT_TRUE(organized) << error;
    const Isometry T_odom_camera = (k >= per_loop ? drift : Isometry::Identity()) * T_odom_world * T_world_camera;
    accumulator.recordPose(t, T_odom_camera);
    AccumulatorKeyframe keyframe;
    keyframe.cloud = downsampleWithNormals(*organized, OrganizedNormalSettings(), DownsampleSettings());
    keyframe.stamp = t;
    keyframe.locate = [T_odom_camera](Isometry* T, Isometry* T_camera_path) {
      *T = T_odom_camera;
      *T_camera_path = Isometry::Identity();
      return true;
    };
    keyframe.inserted = [&](const Trajectory&) {
      std::lock_guard<std::mutex> lock(mutex);
      ++inserted;
      changed.notify_all();
    };
    // One at a time, as the odometry would pace them: a full queue would drop some.
    ASSERT_TRUE(accumulator.add(std::move(keyframe)).queued);
    std::unique_lock<std::mutex> lock(mutex);
    ASSERT_TRUE(changed.wait_for(lock, std::chrono::seconds(60), [&] { return inserted == size_t(k) + 1; }));
  }

  const MapAccumulatorStats stats = accumulator.stats();
  std::printf("%zu loops, %zu revisits, %zu map keyframes, %zu rebuilds\n", stats.loops_closed, stats.revisits,
              stats.keyframes, rebuilds.size());
  ASSERT_GT(stats.loops_closed, 0u) << "the drifted second loop closes no loop";
  EXPECT_EQ(stats.graph_keyframes, size_t(2 * per_loop));
  EXPECT_EQ(stats.keyframes + stats.revisits, stats.graph_keyframes);
  std::lock_guard<std::mutex> lock(mutex);
  ASSERT_FALSE(closures.empty());
  EXPECT_EQ(closures.back().loops_closed, stats.loops_closed);
  EXPECT_TRUE(closures.back().T_map_odom.isApprox(accumulator.mapToOdom()));
  EXPECT_GT(accumulator.mapToOdom().translation().norm(), 1e-4) << "the correction moved nothing";
  for (const AccumulatorRebuild& rebuild : rebuilds) EXPECT_TRUE(rebuild.success) << rebuild.error;
  // The last poses were tracked against corrected keyframes: they move with them.
  const Trajectory odometry = accumulator.odometryTrajectory(), corrected = accumulator.correctedTrajectory();
  ASSERT_EQ(corrected.size(), odometry.size());
  EXPECT_FALSE(corrected.back().pose.isApprox(odometry.back().pose));
}

int main(int argc, char** argv)
{
  testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}
