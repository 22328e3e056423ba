// Fault injection at run time (test_faults_runtime.test): invalid parameters at start and through
// dynamic_reconfigure, valid ones taking effect between frames, and bursts of frames faster than
// the chain processes them. docs/reliability.md lists them.
#include <dynamic_reconfigure/Reconfigure.h>
#include <nodelet/NodeletLoad.h>
#include <nodelet/NodeletUnload.h>

#include "fault_fixture.h"

using namespace kinect_mapping;
using namespace kinect_mapping::test;

namespace
{
// A set_parameters call; the config the node answers with is the one it uses.
dynamic_reconfigure::Config reconfigure(const std::string& node, const std::map<std::string, double>& doubles,
                                        const std::map<std::string, int>& ints = {})
{
  dynamic_reconfigure::Reconfigure call;
  for (const auto& d : doubles)
  {
    dynamic_reconfigure::DoubleParameter p;
    p.name = d.first;
    p.value = d.second;
    call.request.config.doubles.push_back(p);
  }
  for (const auto& i : ints)
  {
    dynamic_reconfigure::IntParameter p;
    p.name = i.first;
    p.value = i.second;
    call.request.config.ints.push_back(p);
  }
  // Each call opens a connection of its own; right after a burst of frames the manager can be slow
  // to take it, so a call that fails is made once more before the test fails.
  const std::string service = node + "/set_parameters";
  EXPECT_TRUE(ros::service::waitForService(service, ros::Duration(kWait))) << service << " is not advertised";
  EXPECT_TRUE(ros::service::call(service, call) || ros::service::call(service, call)) << service << " failed";
  return call.response.config;
}

double valueOf(const dynamic_reconfigure::Config& config, const std::string& name)
{
  for (const auto& d : config.doubles)
    if (d.name == name) return d.value;
  for (const auto& i : config.ints)
    if (i.name == name) return i.value;
  return std::nan("");
}

class RuntimeFaultTest : public FaultTest
{
protected:
  void SetUp() override
  {
    FaultTest::SetUp();
    downsampled_sub_ = nh_.subscribe<sensor_msgs::PointCloud2>("cloud_downsampled", 5,
                                                              [this](const sensor_msgs::PointCloud2ConstPtr& cloud) {
                                                                std::lock_guard<std::mutex> lock(mutex_);
                                                                downsampled_[cloud->header.stamp] = cloud->width;
                                                                changed_.notify_all();
                                                              });
    ASSERT_TRUE(waitUntil([&] { return downsampled_sub_.getNumPublishers() > 0; })) << "no cloud_downsampled";
  }

  // The values the tests change go back to the defaults, even after a failed test: the next test
  // runs on the same chain.
  void TearDown() override
  {
    reconfigure("downsample", {{"voxel_size", 0.01}, {"min_range", 0.3}, {"max_range", 4.5}});
    reconfigure("odometry", {{"max_translation", 0.3}, {"min_fitness", 0.3}}, {{"max_lost_frames", 3}});
    reconfigure("depth_to_cloud", {{"min_depth", 0.3}, {"max_depth", 8.0}});
    reconfigure("features", {{"descriptor_radius", 0.0}}, {{"max_keypoints", 0}});
    downsampled_sub_.shutdown();
    FaultTest::TearDown();
  }

  Isometry truthAt(int k) const { return scriptedCameraPose(start_ + k / 15.0); }
  ros::Time stampAt(int k) const { return microsecondStamp(base_ + k / 15.0); }

  // Publishes path frame k and waits for its odometry.
  nav_msgs::OdometryConstPtr track(int k)
  {
    publishFrame(truthAt(k), stampAt(k));
    return waitForOdometry(stampAt(k));
  }

  size_t downsampledSize(const ros::Time& stamp)
  {
    std::unique_lock<std::mutex> lock(mutex_);
    changed_.wait_for(lock, std::chrono::duration<double>(kWait), [&] { return downsampled_.count(stamp) > 0; });
    return downsampled_.count(stamp) ? downsampled_[stamp] : 0;
  }

  // The stamps of the last odometry and downsampled clouds received, for a failure's message.
  std::string lastStamps()
  {
    std::lock_guard<std::mutex> lock(mutex_);
    std::string text = "last odometry at";
    int n = 0;
    for (auto it = odoms_.rbegin(); it != odoms_.rend() && n < 5; ++it, ++n) text += " " + std::to_string(it->first.toSec());
    text += "; last cloud_downsampled at";
    n = 0;
    for (auto it = downsampled_.rbegin(); it != downsampled_.rend() && n < 5; ++it, ++n)
      text += " " + std::to_string(it->first.toSec());
    return text + "; warnings:" + [&] {
      std::string all;
      for (size_t i = warnings_.size() > 5 ? warnings_.size() - 5 : 0; i < warnings_.size(); ++i) all += "\n  " + warnings_[i];
      return all;
    }();
  }

  double start_ = 0.0, base_ = 0.0;
  std::map<ros::Time, size_t> downsampled_;
  ros::Subscriber downsampled_sub_;
};
}  // namespace

TEST_F(RuntimeFaultTest, InvalidParametersAtStartAreReplacedByTheDefaults)
{
  // test_faults_runtime.test starts the chain with downsample/voxel_size -0.01 and
  // odometry/max_lost_frames 0; the values used are put back on the parameter server.
  double voxel_size = 0.0;
  int max_lost_frames = 0;
  EXPECT_TRUE(nh_.getParam("downsample/voxel_size", voxel_size));
  EXPECT_DOUBLE_EQ(voxel_size, 0.01);
  EXPECT_TRUE(nh_.getParam("odometry/max_lost_frames", max_lost_frames));
  EXPECT_EQ(max_lost_frames, 3);

  // The start's error on /rosout, from a second Downsample loaded now, while this test listens.
  const size_t mark = warningMark();
  nh_.setParam("/bad_downsample/voxel_size", -1.0);
  nh_.setParam("/bad_downsample/normal_pixel_step", 0);
  nodelet::NodeletLoad load;
  load.request.name = "/bad_downsample";
  load.request.type = "kinect_mapping/Downsample";
  load.request.remap_source_args = {"/cloud", "/cloud_downsampled"};
  load.request.remap_target_args = {"/bad_downsample/cloud", "/bad_downsample/cloud_downsampled"};
  ASSERT_TRUE(ros::service::call("manager/load_nodelet", load) && load.response.success);
  EXPECT_TRUE(waitForWarning("parameter voxel_size = -1.000000 is outside", mark)) << warningsSince(mark);
  EXPECT_TRUE(waitForWarning("parameter normal_pixel_step = 0 is outside", mark)) << warningsSince(mark);
  // The nodelet's onInit (and so its dynamic_reconfigure server's first call) is over when load_nodelet answers.
  EXPECT_TRUE(nh_.getParam("/bad_downsample/voxel_size", voxel_size));
  EXPECT_DOUBLE_EQ(voxel_size, 0.01);
  nodelet::NodeletUnload unload;
  unload.request.name = "/bad_downsample";
  EXPECT_TRUE(ros::service::call("manager/unload_nodelet", unload) && unload.response.success);

  // Each end of the depth range valid, the range not: both named, both defaults used (an empty
  // cloud for every frame otherwise). The same for Features' radius.
  nh_.setParam("/bad_depth_to_cloud/min_depth", 5.0);
  nh_.setParam("/bad_depth_to_cloud/max_depth", 3.0);
  load.request.name = "/bad_depth_to_cloud";
  load.request.type = "kinect_mapping/DepthToCloud";
  load.request.remap_source_args = {"/cloud", "/depth/image", "/depth/camera_info"};
  load.request.remap_target_args = {"/bad_depth_to_cloud/cloud", "/bad_depth_to_cloud/depth/image",
                                    "/bad_depth_to_cloud/depth/camera_info"};
  ASSERT_TRUE(ros::service::call("manager/load_nodelet", load) && load.response.success);
  EXPECT_TRUE(waitForWarning("parameters min_depth = 5.000000 and max_depth = 3.000000 are not a range", mark))
      << warningsSince(mark);
  double min_depth = 0.0, max_depth = 0.0;
  EXPECT_TRUE(nh_.getParam("/bad_depth_to_cloud/min_depth", min_depth));
  EXPECT_TRUE(nh_.getParam("/bad_depth_to_cloud/max_depth", max_depth));
  EXPECT_DOUBLE_EQ(min_depth, 0.3);
  EXPECT_DOUBLE_EQ(max_depth, 8.0);
  unload.request.name = "/bad_depth_to_cloud";
  EXPECT_TRUE(ros::service::call("manager/unload_nodelet", unload) && unload.response.success);
  double descriptor_radius = 1.0;
  EXPECT_TRUE(nh_.getParam("features/descriptor_radius", descriptor_radius));
  EXPECT_DOUBLE_EQ(descriptor_radius, 0.0) << "test_faults_runtime.test starts features with descriptor_radius -1";

  // The chain works with the defaults.
  start_ = 5.0;
  base_ = 7000.0;
  for (int k = 0; k < 3; ++k)
  {
    const auto odom = track(k);
    ASSERT_TRUE(odom && tracked(*odom)) << "frame " << k;
  }
}

TEST_F(RuntimeFaultTest, DynamicReconfigureRejectsInvalidValuesAndAppliesValidOnesBetweenFrames)
{
  start_ = 10.0;
  base_ = 8000.0;
  int k = 0;
  nav_msgs::OdometryConstPtr first;
  for (; k < 2; ++k)
  {
    const auto odom = track(k);
    ASSERT_TRUE(odom && tracked(*odom)) << "frame " << k;
    if (k == 0) first = odom;
  }
  const size_t fine_points = downsampledSize(stampAt(k - 1));
  ASSERT_GT(fine_points, 1000u);

  // Invalid: rejected with a warning, the old value kept (and answered).
  size_t mark = warningMark();
  dynamic_reconfigure::Config config = reconfigure("downsample", {{"voxel_size", -0.5}, {"max_range", -1.0}});
  EXPECT_DOUBLE_EQ(valueOf(config, "voxel_size"), 0.01);
  EXPECT_DOUBLE_EQ(valueOf(config, "max_range"), 4.5);
  EXPECT_TRUE(waitForWarning("rejected: parameter voxel_size = -0.500000", mark)) << warningsSince(mark);
  EXPECT_TRUE(waitForWarning("rejected: parameter max_range = -1.000000", mark)) << warningsSince(mark);
  mark = warningMark();
  config = reconfigure("odometry", {{"min_fitness", 1.5}, {"max_translation", -0.1}}, {{"max_lost_frames", 0}});
  EXPECT_DOUBLE_EQ(valueOf(config, "min_fitness"), 0.3);
  EXPECT_DOUBLE_EQ(valueOf(config, "max_translation"), 0.3);
  EXPECT_EQ(valueOf(config, "max_lost_frames"), 3);
  EXPECT_TRUE(waitForWarning("rejected: parameter min_fitness = 1.500000", mark)) << warningsSince(mark);
  EXPECT_TRUE(waitForWarning("rejected: parameter max_lost_frames = 0", mark)) << warningsSince(mark);
  mark = warningMark();
  config = reconfigure("depth_to_cloud", {{"max_depth", std::nan("")}});
  EXPECT_DOUBLE_EQ(valueOf(config, "max_depth"), 8.0);
  EXPECT_TRUE(waitForWarning("rejected: parameter max_depth = ", mark)) << warningsSince(mark);
  // Ranges: each end valid, the two together not; rejected whole, both named.
  mark = warningMark();
  config = reconfigure("depth_to_cloud", {{"min_depth", 5.0}, {"max_depth", 3.0}});
  EXPECT_DOUBLE_EQ(valueOf(config, "min_depth"), 0.3);
  EXPECT_DOUBLE_EQ(valueOf(config, "max_depth"), 8.0);
  EXPECT_TRUE(waitForWarning("rejected: parameters min_depth = 5.000000 and max_depth = 3.000000 are not a range", mark))
      << warningsSince(mark);
  mark = warningMark();
  config = reconfigure("depth_to_cloud", {{"min_depth", 9.0}});
  EXPECT_DOUBLE_EQ(valueOf(config, "min_depth"), 0.3);
  EXPECT_TRUE(waitForWarning("rejected: parameters min_depth = 9.000000 and max_depth = 8.000000", mark))
      << warningsSince(mark);
  mark = warningMark();
  config = reconfigure("downsample", {{"min_range", 3.0}, {"max_range", 1.0}});
  EXPECT_DOUBLE_EQ(valueOf(config, "min_range"), 0.3);
  EXPECT_DOUBLE_EQ(valueOf(config, "max_range"), 4.5);
  EXPECT_TRUE(waitForWarning("rejected: parameters min_range = 3.000000 and max_range = 1.000000 are not a range", mark))
      << warningsSince(mark);
  // Both ends moved together are checked against each other, not against the old values.
  config = reconfigure("depth_to_cloud", {{"min_depth", 9.0}, {"max_depth", 10.0}});
  EXPECT_DOUBLE_EQ(valueOf(config, "min_depth"), 9.0);
  EXPECT_DOUBLE_EQ(valueOf(config, "max_depth"), 10.0);
  config = reconfigure("depth_to_cloud", {{"min_depth", 0.3}, {"max_depth", 8.0}});
  EXPECT_DOUBLE_EQ(valueOf(config, "min_depth"), 0.3);
  EXPECT_DOUBLE_EQ(valueOf(config, "max_depth"), 8.0);
  mark = warningMark();
  config = reconfigure("features", {{"descriptor_radius", -1.0}}, {{"max_keypoints", -5}});
  EXPECT_DOUBLE_EQ(valueOf(config, "descriptor_radius"), 0.0);
  EXPECT_EQ(valueOf(config, "max_keypoints"), 0);
  EXPECT_TRUE(waitForWarning("rejected: parameter descriptor_radius = -1.000000 is outside", mark)) << warningsSince(mark);
  EXPECT_TRUE(waitForWarning("rejected: parameter max_keypoints = -5 is outside", mark)) << warningsSince(mark);
  config = reconfigure("features", {{"descriptor_radius", 0.2}});
  EXPECT_DOUBLE_EQ(valueOf(config, "descriptor_radius"), 0.2);
  reconfigure("features", {{"descriptor_radius", 0.0}});
  {  // the rejected values changed nothing
    const auto odom = track(k);
    ASSERT_TRUE(odom);
    EXPECT_TRUE(tracked(*odom));
    const size_t points = downsampledSize(stampAt(k));
    EXPECT_GT(points, fine_points / 2);
    EXPECT_LT(points, fine_points * 2);
    ++k;
  }

  // Valid: a coarser voxel grid from the next frame on.
  config = reconfigure("downsample", {{"voxel_size", 0.03}});
  EXPECT_DOUBLE_EQ(valueOf(config, "voxel_size"), 0.03);
  {
    const auto odom = track(k);
    ASSERT_TRUE(odom);
    EXPECT_LT(downsampledSize(stampAt(k)), fine_points / 3) << "the new leaf size did not take effect";
    ++k;
  }
  reconfigure("downsample", {{"voxel_size", 0.01}});
  // A jump threshold below the camera's motion rejects the next frame; restored, tracking goes on.
  config = reconfigure("odometry", {{"max_translation", 0.001}});
  EXPECT_DOUBLE_EQ(valueOf(config, "max_translation"), 0.001);
  {
    const auto odom = track(k++);
    ASSERT_TRUE(odom);
    EXPECT_FALSE(tracked(*odom)) << "max_translation 0.001 m did not take effect";
    const auto status = waitForStatus(stampAt(k - 1));
    ASSERT_TRUE(status);
    EXPECT_NE(status->reason.find("jump of"), std::string::npos) << status->reason;
  }
  reconfigure("odometry", {{"max_translation", 0.3}});
  for (int end = k + 2; k < end; ++k)
  {
    const auto odom = track(k);
    ASSERT_TRUE(odom && tracked(*odom)) << "frame " << k;
    const Isometry error = (truthAt(0).inverse() * truthAt(k)).inverse() * (cameraPose(*first).inverse() * cameraPose(*odom));
    EXPECT_LT(error.translation().norm(), 0.03) << "frame " << k;
    EXPECT_LT(angleDeg(error), 1.5) << "frame " << k;
  }
}

TEST_F(RuntimeFaultTest, BurstsFasterThanProcessingDropFramesAndTrackingGoesOn)
{
  start_ = 15.0;
  base_ = 9000.0;
  // Frames at the camera's pace first: the odometry learns the period (1/15 s) the gaps of
  // the burst are measured against.
  const int paced = 4;
  nav_msgs::OdometryConstPtr first;
  for (int k = 0; k < paced; ++k)
  {
    const auto odom = track(k);
    ASSERT_TRUE(odom && tracked(*odom)) << "frame " << k;
    if (k == 0) first = odom;
  }
  // 45 frames of the 30 Hz camera, rendered beforehand and published as fast as possible. The
  // camera moves at a quarter of the path's pace: whichever frames the chain gets to (fewer on a
  // busier machine), each is within ICP's reach of the one before.
  const int burst = 45;
  const auto burstTruth = [&](int i) { return scriptedCameraPose(start_ + (paced - 1) / 15.0 + i / 120.0); };
  const auto burstStamp = [&](int i) { return microsecondStamp(base_ + (paced - 1) / 15.0 + i / 30.0); };
  std::vector<std::pair<sensor_msgs::ImagePtr, sensor_msgs::CameraInfoPtr>> frames;
  for (int i = 1; i <= burst; ++i)
  {
    const RenderedFrame frame = renderFrame(scene_, burstTruth(i), camera_, frame_index_++);
    frames.emplace_back(depthMessage(frame, burstStamp(i), kCameraFrame),
                        cameraInfo(camera_.intrinsics, burstStamp(i), kCameraFrame));
  }
  const size_t mark = warningMark();
  const ros::WallTime start = ros::WallTime::now();
  for (const auto& f : frames) publish(f.first, f.second);
  const double publish_seconds = (ros::WallTime::now() - start).toSec();

  // At the camera's pace again: every frame is processed and tracked where the ground truth says.
  // The first one's odometry also means that the burst's frames have been processed or dropped
  // (every queue on the way is first in, first out, and drops its oldest).
  for (int i = burst + 2; i <= burst + 8; i += 2)
  {
    publish(depthMessage(renderFrame(scene_, burstTruth(i), camera_, frame_index_++), burstStamp(i), kCameraFrame),
            cameraInfo(camera_.intrinsics, burstStamp(i), kCameraFrame));
    const auto odom = waitForOdometry(burstStamp(i), 2 * kWait);
    ASSERT_TRUE(odom) << "frame " << i << " after the burst: " << lastStamps();
    EXPECT_TRUE(tracked(*odom)) << "frame " << i << " after the burst";
    const Isometry error =
        (truthAt(0).inverse() * burstTruth(i)).inverse() * (cameraPose(*first).inverse() * cameraPose(*odom));
    EXPECT_LT(error.translation().norm(), 0.05) << "frame " << i;
    EXPECT_LT(angleDeg(error), 2.0) << "frame " << i;
    if (i > burst + 2) continue;

    size_t received = 0, tracked_frames = 0;
    nav_msgs::OdometryConstPtr last;
    int last_index = 0;
    for (int j = 1; j <= burst; ++j)
    {
      const auto burst_odom = waitForOdometry(burstStamp(j), 0.0);
      if (!burst_odom) continue;
      ++received;
      if (tracked(*burst_odom)) ++tracked_frames, last = burst_odom, last_index = j;
    }
    std::printf("burst of %d frames in %.2f s: %zu processed, %zu tracked\n", burst, publish_seconds, received,
                tracked_frames);
    EXPECT_LT(received, static_cast<size_t>(burst)) << "no frame was dropped: the burst was not faster than the chain";
    EXPECT_GT(tracked_frames, 0u);
    EXPECT_TRUE(waitForWarning("frames dropped", mark)) << warningsSince(mark);
    ASSERT_TRUE(last);
    const Isometry burst_error = (truthAt(0).inverse() * burstTruth(last_index)).inverse() *
                                 (cameraPose(*first).inverse() * cameraPose(*last));
    EXPECT_LT(burst_error.translation().norm(), 0.05) << "tracking through the burst went astray";
  }
}

int main(int argc, char** argv)
{
  ::testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "test_faults_runtime");
  ros::AsyncSpinner spinner(2);
  spinner.start();
  return RUN_ALL_TESTS();
}
