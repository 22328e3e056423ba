// The map's memory follows the explored volume: driving the simulated loop a second time adds no
// keyframes to the map (the revisits join only the pose graph), so its voxels, points and bytes
// stay where the first loop left them; with the revisit check off they keep growing.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <string>
#include <vector>

#include <kinect_mapping/depth_to_cloud.h>
#include <kinect_mapping/downsample.h>
#include <kinect_mapping/keyframe_mapper.h>
#include <kinect_mapping/sim/simulated_scene.h>

#include "simulated_keyframe.h"
#include "test_data.h"

using namespace kinect_mapping;

namespace
{
constexpr double kPeriod = 30.0;   // s, one loop of the scripted path
constexpr double kSpacing = 1.25;  // s between keyframes (about 0.3 m)

struct Keyframe
{
  double stamp;
  Isometry T_world_camera;
  CloudNormal::ConstPtr cloud;
};

// Two loops of keyframes; the second loop's are half a spacing later along the path (they do not
// repeat the first loop's poses) with fresh noise. Rendered once for all tests.
const std::vector<Keyframe>& twoLoops()
{
  static const std::vector<Keyframe> keyframes = [] {
    std::vector<Keyframe> result;
    const SimulatedScene scene = makeIndoorRoom(1);
    const int per_loop = static_cast<int>(kPeriod / kSpacing);
    for (int k = 0; k < 2 * per_loop; ++k)
    {
      const double t = k * kSpacing + (k >= per_loop ? 0.5 * kSpacing : 0.0);
      const Isometry T_world_camera = scriptedCameraPose(t);
      result.push_back({t, T_world_camera, test::simulatedKeyframeCloud(scene, T_world_camera, static_cast<unsigned>(100 + k))});
    }
    return result;
  }();
  return keyframes;
}

struct Pass
{
  size_t map_keyframes = 0, voxels = 0, points = 0, bytes = 0;
};

// The odometry's pose of keyframe k: off by 1 cm and 0.3 deg more on the second loop (the drift
// between passes).
Isometry driftedOdometry(size_t k)
{
  const std::vector<Keyframe>& keyframes = twoLoops();
  const Isometry drift = test::motion(0.0, 0.3, 0.0, 0.01, 0.0, 0.0);
  const Isometry T_odom_world = keyframes.front().T_world_camera.inverse();
  const bool second = keyframes[k].stamp >= kPeriod;
  return (second ? drift : Isometry::Identity()) * T_odom_world * keyframes[k].T_world_camera;
}

// Maps the two loops at driftedOdometry(); with loop closure off only the revisit check bounds
// the map.
std::vector<Pass> mapTwoLoops(KeyframeMapper* mapper, VoxelMap* map)
{
  const std::vector<Keyframe>& keyframes = twoLoops();
  std::vector<Pass> passes;
  for (size_t k = 0; k < keyframes.size(); ++k)
  {
    const KeyframeInsertion insertion =
        mapper->insertKeyframe(map, keyframes[k].cloud, driftedOdometry(k), keyframes[k].stamp);
    EXPECT_TRUE(insertion.inserted) << insertion.reason;
    if (k + 1 == keyframes.size() / 2 || k + 1 == keyframes.size())
      passes.push_back({map->keyframes().size(), map->voxelCount(), map->size(), map->bytes()});
  }
  return passes;
}
}  // namespace

TEST(KeyframeMapper, ASecondLoopAddsNoKeyframeToTheMap)
{
  LoopClosureSettings no_loops;
  no_loops.enabled = false;
  const VoxelMapSettings settings;
  KeyframeMapper mapper(no_loops);
  VoxelMap map(settings);
  const std::vector<Pass> bounded = mapTwoLoops(&mapper, &map);

  VoxelMapSettings insert_all = settings;
  insert_all.revisit_min_overlap = 2.0;  // off
  KeyframeMapper unbounded_mapper(no_loops);
  VoxelMap unbounded_map(insert_all);
  const std::vector<Pass> unbounded = mapTwoLoops(&unbounded_mapper, &unbounded_map);

  ASSERT_EQ(bounded.size(), 2u);
  ASSERT_EQ(unbounded.size(), 2u);
  for (const auto& [name, p] : {std::make_pair("revisits skipped", bounded), std::make_pair("all inserted", unbounded)})
    std::printf("%s: map keyframes %zu -> %zu, voxels %zu -> %zu, points %zu -> %zu, %.1f -> %.1f MB\n", name,
                p[0].map_keyframes, p[1].map_keyframes, p[0].voxels, p[1].voxels, p[0].points, p[1].points,
                p[0].bytes / 1e6, p[1].bytes / 1e6);

  // The first loop maps the room: the same either way (a first pass has no revisits).
  EXPECT_EQ(bounded[0].map_keyframes, unbounded[0].map_keyframes);
  EXPECT_EQ(bounded[0].voxels, unbounded[0].voxels);
  // The second loop: at most a few keyframes (views the first loop confirmed too little of: its
  // start, seen by one keyframe before), and the map's voxels and bytes within 15 % (measured:
  // 3 keyframes, +10 % voxels, +9 % bytes; every pixel voxelized, 2 keyframes and +6 %; all
  // inserted: 24 keyframes, +44 % voxels, +58 % bytes).
  EXPECT_LE(bounded[1].map_keyframes, bounded[0].map_keyframes + 3);
  EXPECT_LT(bounded[1].voxels, bounded[0].voxels * 115 / 100);
  EXPECT_LT(bounded[1].bytes, bounded[0].bytes * 115 / 100);
  EXPECT_EQ(mapper.size(), twoLoops().size()) << "every keyframe is in the pose graph";
  EXPECT_EQ(mapper.mapKeyframes(), map.keyframes().size());
  // Without the revisit check the second loop adds its keyframes and the drift's voxels.
  EXPECT_EQ(unbounded[1].map_keyframes, 2 * unbounded[0].map_keyframes);
  EXPECT_GT(unbounded[1].voxels, unbounded[0].voxels * 125 / 100);
}

// A loop closure rebuilds the map only once the corrections have moved a keyframe by more than
// rebuild_tolerance; what is left below it is there for a final rebuild (MappingPipeline::settleMap).
TEST(KeyframeMapper, TheMapIsRebuiltOnceACorrectionExceedsTheTolerance)
{
  const LoopClosureSettings loops;
  const std::vector<Keyframe>& keyframes = twoLoops();
  for (const double tolerance : {0.01, 1.0})
  {
    VoxelMapSettings settings;
    settings.rebuild_tolerance = tolerance;
    KeyframeMapper mapper(loops);
    VoxelMap map(settings);
    int rebuilds = 0;
    for (size_t k = 0; k < keyframes.size(); ++k)
      rebuilds += mapper.insertKeyframe(&map, keyframes[k].cloud, driftedOdometry(k), keyframes[k].stamp).rebuilt;
    ASSERT_GT(mapper.loopsClosed(), 0u) << "tolerance " << tolerance;
    // The second loop's 1 cm and 0.3 deg of drift (1.6 cm at 3 m) exceed 1 cm, not 1 m.
    if (tolerance < 0.1)
    {
      EXPECT_GT(rebuilds, 0);
    }
    else
    {
      EXPECT_EQ(rebuilds, 0);
      EXPECT_TRUE(mapper.rebuildNeeded(map, 1e-6)) << "the corrections wait below the tolerance";
    }
    EXPECT_FALSE(mapper.rebuildNeeded(map));
    ASSERT_TRUE(map.rebuild(mapper.mapPoses()));
    EXPECT_FALSE(mapper.rebuildNeeded(map, 1e-6));
  }
}

// The check itself: near an older map keyframe and covered, near but looking elsewhere, far.
TEST(KeyframeMapper, ARevisitNeedsAnOlderKeyframeNearbyAndAHighOverlap)
{
  LoopClosureSettings no_loops;
  no_loops.enabled = false;
  KeyframeMapper mapper(no_loops);
  VoxelMap map{VoxelMapSettings()};
  const std::vector<Keyframe>& keyframes = twoLoops();
  const Isometry T_odom_world = keyframes.front().T_world_camera.inverse();
  const size_t per_loop = keyframes.size() / 2;
  for (size_t k = 0; k < per_loop; ++k)
    mapper.insertKeyframe(&map, keyframes[k].cloud, T_odom_world * keyframes[k].T_world_camera, keyframes[k].stamp);
  ASSERT_EQ(map.keyframes().size(), per_loop);

  // A third of the way along the second loop, between two keyframes of the first.
  const Keyframe& back_at_start = keyframes[per_loop + 8];
  const RevisitCheck revisit =
      mapper.revisit(map, *back_at_start.cloud, T_odom_world * back_at_start.T_world_camera);
  std::printf("second loop, %.2f s: nearest map keyframe %ld, %.3f m, overlap %.3f\n", back_at_start.stamp,
              revisit.nearest, revisit.distance, revisit.overlap);
  EXPECT_TRUE(revisit.revisit);
  EXPECT_TRUE(revisit.nearest == 8 || revisit.nearest == 9) << revisit.nearest;
  EXPECT_LE(revisit.distance, VoxelMapSettings().revisit_radius);
  EXPECT_GT(revisit.overlap, 0.9);

  // The same view placed 2 m away: no keyframe nearby, whatever the overlap.
  Isometry moved = T_odom_world * back_at_start.T_world_camera;
  moved.translation() += Eigen::Vector3d(2.0, 0.0, 0.0);
  EXPECT_FALSE(mapper.revisit(map, *back_at_start.cloud, moved).revisit);
  // The newest keyframes (within the loop closure's separation) do not count: a first pass.
  const Keyframe& last = keyframes[per_loop - 1];
  const RevisitCheck newest = mapper.revisit(map, *last.cloud, T_odom_world * last.T_world_camera);
  EXPECT_FALSE(newest.revisit);
  EXPECT_LT(newest.nearest, 0);
  // Another view from the start's position: turned by 90 deg, it looks at what the map may not have.
  Isometry turned = T_odom_world * back_at_start.T_world_camera;
  turned.linear() = turned.linear() * Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitY()).toRotationMatrix();
  EXPECT_FALSE(mapper.revisit(map, *back_at_start.cloud, turned).revisit);
}

// The trajectory a user saves after a loop closure: every frame moves with the keyframe it was
// tracked against, not with the correction known when it was recorded.
TEST(KeyframeMapper, TheCorrectedTrajectoryMovesEachFrameWithItsKeyframe)
{
  KeyframeMapper mapper{LoopClosureSettings()};
  VoxelMap map{VoxelMapSettings()};
  mapTwoLoops(&mapper, &map);
  ASSERT_GT(mapper.loopsClosed(), 0u) << "the drifted second loop closes no loop: nothing to correct";

  const std::vector<Keyframe>& keyframes = twoLoops();
  Trajectory odometry{{keyframes.front().stamp - 1.0, Isometry::Identity()}};
  for (size_t k = 0; k < keyframes.size(); ++k)
  {
    odometry.push_back({keyframes[k].stamp, driftedOdometry(k)});
    odometry.push_back({keyframes[k].stamp + 0.5 * kSpacing, driftedOdometry(k) * test::motion(0, 1, 0, 0.02, 0, 0)});
  }
  const Trajectory corrected = mapper.corrected(odometry);
  ASSERT_EQ(corrected.size(), odometry.size());
  EXPECT_TRUE(corrected.front().pose.isApprox(Isometry::Identity(), 1e-9)) << "before the first keyframe";
  double largest_correction = 0.0;
  for (size_t k = 0; k < keyframes.size(); ++k)
  {
    const Isometry& at_keyframe = corrected[1 + 2 * k].pose;
    const Isometry& between = corrected[2 + 2 * k].pose;
    EXPECT_LT((at_keyframe.translation() - mapper.poses()[k].translation()).norm(), 1e-6) << k;
    EXPECT_LT((between.matrix() - (mapper.correction(k) * odometry[2 + 2 * k].pose).matrix()).norm(), 1e-6) << k;
    largest_correction = std::max(largest_correction, (at_keyframe.translation() - odometry[1 + 2 * k].pose.translation()).norm());
  }
  EXPECT_GT(largest_correction, 0.003) << "the loop closure moved no keyframe";
}

namespace
{
struct LossRun
{
  size_t first_loop_keyframes = 0, map_keyframes = 0, first_loop_voxels = 0, voxels = 0;
  bool relocalizing_after_loss = false, relocalizing_at_end = false;
  size_t loops_closed_after_loss = 0;
  // The trajectory segment of the keyframe at the loss, and of the last keyframe, at the end.
  int segment_at_loss = 0, segment_at_end = 0;
  Isometry T_map_last, truth_last;
  double errorMm() const { return 1e3 * (T_map_last.translation() - truth_last.translation()).norm(); }
  double errorDeg() const { return Eigen::AngleAxisd((T_map_last.inverse() * truth_last).linear()).angle() * 180.0 / M_PI; }
};

// The two loops with the odometry losing track 4 keyframes into the second and coming back off by
// `missed`, the motion it did not see; 12 keyframes after the loss. `tell_loss`: the keyframe after
// the loss says so.
LossRun mapAcrossALoss(const Isometry& missed, const LoopClosureSettings& settings, bool tell_loss)
{
  const std::vector<Keyframe>& keyframes = twoLoops();
  const size_t per_loop = keyframes.size() / 2;
  const size_t loss = per_loop + 4;
  const size_t end = std::min(keyframes.size(), loss + 12);
  const Isometry T_odom_world = keyframes.front().T_world_camera.inverse();
  const auto odometry = [&](size_t k) {
    return (k >= loss ? missed : Isometry::Identity()) * T_odom_world * keyframes[k].T_world_camera;
  };
  KeyframeMapper mapper(settings);
  VoxelMap map{VoxelMapSettings()};
  LossRun result;
  for (size_t k = 0; k < end; ++k)
  {
    const KeyframeInsertion insertion =
        mapper.insertKeyframe(&map, keyframes[k].cloud, odometry(k), keyframes[k].stamp, nullptr, tell_loss && k == loss);
    EXPECT_TRUE(insertion.inserted) << insertion.reason;
    if (k + 1 == per_loop)
    {
      result.first_loop_keyframes = map.keyframes().size();
      result.first_loop_voxels = map.voxelCount();
    }
    if (k == loss) result.relocalizing_after_loss = mapper.relocalizing() || mapper.loopsClosed() > 0;
    if (k >= loss) result.loops_closed_after_loss += insertion.loop_closure.loops_closed;
  }
  result.map_keyframes = map.keyframes().size();
  result.voxels = map.voxelCount();
  result.T_map_last = mapper.poses().back();
  result.truth_last = T_odom_world * keyframes[end - 1].T_world_camera;
  result.relocalizing_at_end = mapper.relocalizing();
  result.segment_at_loss = mapper.segment(loss);
  result.segment_at_end = mapper.segment(end - 1);
  return result;
}

void print(const char* name, const LossRun& r)
{
  std::printf("%s: map keyframes %zu -> %zu, voxels %zu -> %zu, %zu loops closed after the loss, last keyframe off "
              "by %.1f mm, %.2f deg%s\n",
              name, r.first_loop_keyframes, r.map_keyframes, r.first_loop_voxels, r.voxels, r.loops_closed_after_loss,
              r.errorMm(), r.errorDeg(), r.relocalizing_at_end ? ", still relocalizing" : "");
}
}  // namespace

// The odometry loses track on the second loop and comes back off by the motion it missed (20 cm,
// 12 deg): the keyframes after the loss stay out of the map until one of them closes a loop, and
// the weak edge across the loss lets the loop place them; told nothing, the pose graph holds them
// between the odometry and the loop.
TEST(KeyframeMapper, AfterALossOfTrackingTheMapWaitsForALoopClosure)
{
  const Isometry missed = test::motion(0.0, 12.0, 0.0, 0.2, 0.1, 0.0);
  const LossRun told = mapAcrossALoss(missed, LoopClosureSettings(), true);
  const LossRun untold = mapAcrossALoss(missed, LoopClosureSettings(), false);
  print("loss told", told);
  print("loss not told", untold);
  EXPECT_TRUE(told.relocalizing_after_loss);
  EXPECT_FALSE(told.relocalizing_at_end) << "never relocalized on a loop through the mapped room";
  // Placed by the loops: one trajectory segment.
  EXPECT_EQ(told.segment_at_loss, 0);
  EXPECT_EQ(told.segment_at_end, 0);
  EXPECT_LE(told.map_keyframes, told.first_loop_keyframes + 3);
  EXPECT_LT(told.voxels, told.first_loop_voxels * 115 / 100);
  EXPECT_LT(told.errorMm(), 20.0);
  // Told nothing, the strong odometry edge across the loss holds the keyframes after it away from
  // where the loops put them; the Huber loss on loop edges lets the loops pull them most of the way
  // back (measured: 5.3 mm, 0.26 deg off, and one keyframe more in the map; told: 1.4 mm).
  EXPECT_GT(untold.errorMm(), 2.5 * told.errorMm()) << "the loss did no harm either way: the test shows nothing";
}

// A loss that misses more than a loop may correct (58 cm and 40 deg): only the relocalization
// bounds find and accept the loops that place the keyframes after it (measured: 19 loops, the last
// keyframe 1.6 mm off); with the loop bounds alone no loop closes and the map waits in vain (873 mm).
TEST(KeyframeMapper, AFarLossIsRelocalizedWithinTheRelocalizationBounds)
{
  const Isometry missed = test::motion(0.0, 40.0, 0.0, 0.5, 0.0, 0.3);
  LoopClosureSettings loop_bounds_only;
  loop_bounds_only.relocalization_radius = 0.0;
  loop_bounds_only.relocalization_max_angle_deg = 0.0;
  loop_bounds_only.relocalization_max_candidates = 0;
  const LossRun relocalized = mapAcrossALoss(missed, LoopClosureSettings(), true);
  const LossRun waiting = mapAcrossALoss(missed, loop_bounds_only, true);
  print("relocalization bounds", relocalized);
  print("loop bounds only", waiting);
  EXPECT_FALSE(relocalized.relocalizing_at_end);
  EXPECT_LT(relocalized.errorMm(), 20.0);
  EXPECT_LE(relocalized.map_keyframes, relocalized.first_loop_keyframes + 3);
  EXPECT_TRUE(waiting.relocalizing_at_end) << "the loss was within the loop bounds: the test shows nothing";
  EXPECT_GT(waiting.errorMm(), 100.0);
  // Placed by the relocalization's loops, one segment; not placed, the keyframes from the loss on
  // are a segment of their own.
  EXPECT_EQ(relocalized.segment_at_end, 0);
  EXPECT_EQ(waiting.segment_at_loss, 1);
  EXPECT_EQ(waiting.segment_at_end, 1);
}

// The odometry loses track 4 keyframes into the first loop, misses the next 5 s of the path (60 deg
// of the loop: nothing it sees then was mapped) and comes back off by 25 deg and 30 cm. The
// relocalization keyframes find nothing, the new segment is mapped as it is, and only at the start
// of the second loop does a keyframe see the first segment's again: a loop across the loss may
// correct the whole missed motion (more than max_correction_deg), which joins the segments and
// places the second one; within one segment such a correction would be a wrong match.
TEST(KeyframeMapper, ASegmentIsPlacedWhenTheCameraComesBackToTheFirstOne)
{
  const std::vector<Keyframe>& keyframes = twoLoops();
  const size_t per_loop = keyframes.size() / 2;
  const size_t loss = 4, resumed = 8, end = per_loop + 5;
  const Isometry missed = test::motion(0.0, 25.0, 0.0, 0.3, 0.0, 0.1);
  const Isometry T_odom_world = keyframes.front().T_world_camera.inverse();
  const LoopClosureSettings settings;
  ASSERT_GT(25.0, settings.max_correction_deg) << "the missed motion is a plain loop's correction: the test shows nothing";
  const auto run = [&](bool tell_loss, int* segment_at_resume, double* largest_correction_deg) {
    KeyframeMapper mapper(settings);
    VoxelMap map{VoxelMapSettings()};
    *largest_correction_deg = 0.0;
    for (size_t k = 0; k < end; ++k)
    {
      if (k >= loss && k < resumed) continue;
      const Isometry T_odom_camera =
          (k >= resumed ? missed : Isometry::Identity()) * T_odom_world * keyframes[k].T_world_camera;
      const KeyframeInsertion insertion = mapper.insertKeyframe(&map, keyframes[k].cloud, T_odom_camera,
                                                                keyframes[k].stamp, nullptr, tell_loss && k == resumed);
      EXPECT_TRUE(insertion.inserted) << insertion.reason;
      for (const LoopCheck& check : insertion.loop_closure.checks)
        if (check.accepted) *largest_correction_deg = std::max(*largest_correction_deg, check.correction_deg);
      if (k == resumed) *segment_at_resume = mapper.segment(mapper.size() - 1);
    }
    EXPECT_FALSE(mapper.relocalizing());
    const Isometry error = (T_odom_world * keyframes[end - 1].T_world_camera).inverse() * mapper.poses().back();
    std::printf("loss %s: last keyframe in segment %d, off by %.1f mm, %.2f deg; largest accepted correction %.1f deg\n",
                tell_loss ? "told" : "not told", mapper.segment(mapper.size() - 1), 1e3 * error.translation().norm(),
                Eigen::AngleAxisd(error.linear()).angle() * 180.0 / M_PI, *largest_correction_deg);
    return std::make_pair(mapper.segment(mapper.size() - 1), 1e3 * error.translation().norm());
  };
  int segment_at_resume = -1, untold_segment_at_resume = -1;
  double largest_correction_deg = 0.0, untold_largest_correction_deg = 0.0;
  const auto told = run(true, &segment_at_resume, &largest_correction_deg);
  EXPECT_EQ(segment_at_resume, 1) << "the loss started no segment";
  EXPECT_EQ(told.first, 0) << "the camera came back, but no loop joined the segments";
  EXPECT_LT(told.second, 20.0);
  EXPECT_GT(largest_correction_deg, settings.max_correction_deg);
  // Not told, the keyframes after the loss count as drifted odometry of one segment: the loop that
  // would place them corrects too much and is refused.
  const auto untold = run(false, &untold_segment_at_resume, &untold_largest_correction_deg);
  EXPECT_LE(untold_largest_correction_deg, settings.max_correction_deg);
  EXPECT_GT(untold.second, 100.0) << "the loss did no harm: the test shows nothing";
}

// With revisit_loop_interval 4 a revisit is verified only 4 keyframes after the last one that
// closed a loop; the map's keyframes are verified as always.
TEST(KeyframeMapper, RevisitsAreVerifiedEveryRevisitLoopIntervalKeyframes)
{
  LoopClosureSettings settings;
  settings.revisit_loop_interval = 4;
  KeyframeMapper mapper(settings);
  VoxelMap map{VoxelMapSettings()};
  const std::vector<Keyframe>& keyframes = twoLoops();
  long last_loop = -1;
  size_t revisits = 0, checked_revisits = 0;
  for (size_t k = 0; k < keyframes.size(); ++k)
  {
    const KeyframeInsertion insertion = mapper.insertKeyframe(&map, keyframes[k].cloud, driftedOdometry(k), keyframes[k].stamp);
    ASSERT_TRUE(insertion.inserted) << insertion.reason;
    const bool checked = !insertion.loop_closure.checks.empty();
    if (insertion.revisit.revisit)
    {
      ++revisits;
      checked_revisits += checked ? 1 : 0;
      if (last_loop >= 0 && static_cast<long>(k) < last_loop + 4)
      {
        EXPECT_FALSE(checked) << "keyframe " << k;
      }
    }
    if (insertion.loop_closure.loops_closed > 0) last_loop = static_cast<long>(k);
  }
  std::printf("%zu revisits, %zu verified, %zu loops closed\n", revisits, checked_revisits, mapper.loopsClosed());
  EXPECT_GT(revisits, 10u);
  EXPECT_GT(mapper.loopsClosed(), 0u);
  EXPECT_LT(checked_revisits, revisits / 2);
}

int main(int argc, char** argv)
{
  testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}
