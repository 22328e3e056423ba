// Fault injection through the running chain (test_faults.test): the fault bag of make_fault_bag
// replayed frame by frame, bad clouds published straight into the downsampling and the
// odometry, and repeated faults. Each fault must be rejected (or survived) with a warning on
// /rosout naming it, leave the map's point count as it was, and the next good frames must be
// tracked at the ground truth's pose. docs/reliability.md lists them.
#include <filesystem>
#include <sstream>

#include <pcl_conversions/pcl_conversions.h>
#include <pcl_ros/point_cloud.h>
#include <rosbag/bag.h>
#include <rosbag/view.h>
#include <nodelet/NodeletLoad.h>
#include <nodelet/NodeletUnload.h>
#include <std_msgs/String.h>
#include <tf2_msgs/TFMessage.h>

#include <kinect_mapping/depth_to_cloud.h>
#include <kinect_mapping/downsample.h>
#include <kinect_mapping/twist.h>

#include "fault_fixture.h"

using namespace kinect_mapping;
using namespace kinect_mapping::test;
namespace fs = std::filesystem;

namespace
{
// Seconds a frame waits for its odometry before the chain counts as stopped.
constexpr double kOdometryWait = 2 * kWait;

// One frame of the fault bag, as its /fault message announced it.
struct BagFrame
{
  std::string name, expect, warning;
  sensor_msgs::ImageConstPtr image;
  sensor_msgs::CameraInfoConstPtr info;
  bool has_truth = false;
  Isometry truth = Isometry::Identity();
};

std::vector<BagFrame> readFaultBag(const std::string& path)
{
  std::vector<BagFrame> frames;
  rosbag::Bag bag(path, rosbag::bagmode::Read);
  BagFrame frame;
  for (const rosbag::MessageInstance& m : rosbag::View(bag))
  {
    if (const auto fault = m.instantiate<std_msgs::String>())
    {
      frame = BagFrame();
      std::stringstream fields(fault->data);
      std::getline(fields, frame.name, ';');
      std::getline(fields, frame.expect, ';');
      std::getline(fields, frame.warning);
    }
    else if (const auto tf = m.instantiate<tf2_msgs::TFMessage>())
    {
      frame.has_truth = true;
      frame.truth = tf2::transformToEigen(tf->transforms.at(0));
    }
    else if (const auto info = m.instantiate<sensor_msgs::CameraInfo>())
      frame.info = info;
    else if (const auto image = m.instantiate<sensor_msgs::Image>())
    {
      frame.image = image;
      frames.push_back(frame);
    }
  }
  return frames;
}

std::string toolPath(const std::string& name) { return (fs::read_symlink("/proc/self/exe").parent_path() / name).string(); }
}  // namespace

TEST_F(FaultTest, FaultBagFramesAreRejectedOrSurvivedAsAnnounced)
{
  const std::string bag_path = "/tmp/test_faults_" + std::to_string(::getpid()) + ".bag";
  ASSERT_EQ(std::system((toolPath("make_fault_bag") + " --output " + bag_path + " >/dev/null").c_str()), 0);
  const std::vector<BagFrame> frames = readFaultBag(bag_path);
  fs::remove(bag_path);
  ASSERT_GT(frames.size(), 30u);

  // The pose checks: from the odometry's (re)start, or from the previous frame after a teleport.
  bool have_origin = false, absolute = true;
  Isometry origin_estimate, origin_truth, previous_estimate, previous_truth;
  // The twist is known when the previous frame the odometry took was tracked, not long before.
  bool previous_tracked = false;
  ros::Time previous_stamp;
  Isometry previous_base_truth;
  // Rejected frames since the last good one: their stamps and odometry counts, and the map before them.
  std::vector<std::pair<const BagFrame*, size_t>> dropped;
  bool rejecting = false;
  MapSize map_before;
  int checked_twists = 0;

  for (const BagFrame& frame : frames)
  {
    SCOPED_TRACE(frame.name + " at " + std::to_string(frame.image->header.stamp.toSec()));
    const ros::Time stamp = frame.image->header.stamp;
    const bool rejected = frame.expect == "dropped" || frame.expect == "untracked";
    if (rejected && !rejecting)
    {
      bool settled = false;
      map_before = settledMap(&settled);
      EXPECT_TRUE(settled) << "the map did not report every keyframe";
      rejecting = true;
    }
    if (frame.expect == "restart")
    {
      std::lock_guard<std::mutex> lock(mutex_);
      keyframes_since_reset_ = 0;
    }
    const size_t mark = warningMark();
    const size_t before = odomCount(stamp);
    publish(frame.image, frame.info);
    if (!frame.warning.empty())
    {
      EXPECT_TRUE(waitForWarning(frame.warning, mark)) << "no warning with '" << frame.warning << "'; got:"
                                                       << warningsSince(mark);
    }
    if (frame.expect == "dropped")
    {
      dropped.emplace_back(&frame, before);
      continue;
    }

    const nav_msgs::OdometryConstPtr odom = waitForOdometry(stamp, kOdometryWait, before + 1);
    ASSERT_TRUE(odom) << "no odometry: the chain stopped";
    // The frames rejected before this one have had their turn in the chain.
    for (const auto& d : dropped)
      EXPECT_EQ(odomCount(d.first->image->header.stamp), d.second) << d.first->name << " was not dropped";
    dropped.clear();
    if (rejecting && !rejected)
    {
      bool settled = false;
      const MapSize map_after = settledMap(&settled);
      EXPECT_TRUE(settled) << "the map did not report every keyframe";
      EXPECT_EQ(map_after.points, map_before.points) << "rejected frames changed the map before " << frame.name;
      EXPECT_EQ(map_after.keyframes, map_before.keyframes);
      rejecting = false;
    }

    const Isometry estimate = cameraPose(*odom);
    const bool is_tracked = tracked(*odom);
    if (rejected)
      EXPECT_FALSE(is_tracked) << "tracked a frame that must be rejected";
    else
      EXPECT_TRUE(is_tracked) << "not tracked: " << (statusAt(stamp) ? statusAt(stamp)->reason : "no status");

    if (frame.expect == "restart")
    {
      Isometry T_odom_base;
      tf2::fromMsg(odom->pose.pose, T_odom_base);
      EXPECT_LT(T_odom_base.translation().norm(), 1e-6) << "the odometry did not restart at the identity";
      have_origin = false;
      absolute = true;
      previous_tracked = false;
    }
    if (is_tracked && frame.has_truth && !rejected)
    {
      if (!have_origin)
      {
        origin_estimate = estimate;
        origin_truth = frame.truth;
        have_origin = true;
      }
      if (frame.expect == "steps")
      {
        const Isometry error = (previous_truth.inverse() * frame.truth).inverse() * (previous_estimate.inverse() * estimate);
        EXPECT_LT(error.translation().norm(), 0.02);
        EXPECT_LT(angleDeg(error), 1.0);
        absolute = false;
      }
      else if (absolute)
      {
        const Isometry error = (origin_truth.inverse() * frame.truth).inverse() * (origin_estimate.inverse() * estimate);
        EXPECT_LT(error.translation().norm(), 0.03) << "pose off the ground truth after recovery";
        EXPECT_LT(angleDeg(error), 1.5);
      }
    }

    // The twist of the base, in the base's frame, from this and the previous tracked frame.
    const Isometry base_truth = frame.truth * T_base_camera_.inverse();
    const double gap = (stamp - previous_stamp).toSec();
    const bool twist_known = is_tracked && previous_tracked && gap > 0.0 && gap <= 1.0;
    if (twist_known && frame.has_truth && frame.expect != "steps")
    {
      BodyTwist truth_twist;
      ASSERT_TRUE(bodyTwist(previous_base_truth, base_truth, gap, &truth_twist));
      Eigen::Vector3d linear, angular;
      tf2::fromMsg(odom->twist.twist.linear, linear);
      tf2::fromMsg(odom->twist.twist.angular, angular);
      EXPECT_LT(odom->twist.covariance[0], 1.0);
      EXPECT_LT((linear - truth_twist.linear).norm(), 0.15) << "twist " << linear.transpose() << " truth "
                                                             << truth_twist.linear.transpose();
      EXPECT_LT((angular - truth_twist.angular).norm(), 0.1);
      ++checked_twists;
    }
    else if (!twist_known)
    {
      EXPECT_GT(odom->twist.covariance[0], 1e5) << "a twist without a tracked frame before it must say it is unknown";
    }

    previous_tracked = is_tracked;
    previous_stamp = stamp;
    previous_base_truth = base_truth;
    previous_estimate = estimate;
    previous_truth = frame.truth;
  }
  EXPECT_GT(checked_twists, 10);
  // After the loop the map restarted: it holds the new pass's keyframes only.
  const MapSize map = settledMap();
  EXPECT_GT(map.points, 0);
  EXPECT_LE(map.keyframes, 2);
}

TEST_F(FaultTest, BadCloudsAreRejectedAndTheMapIsUnchanged)
{
  // Good frames along the path from 20 s in, at stamps after the bag's.
  const auto truthAt = [](int k) { return scriptedCameraPose(20.0 + k / 15.0); };
  const auto stampAt = [](int k) { return microsecondStamp(5000.0 + k / 15.0); };
  int k = 0;
  Isometry origin_estimate;
  for (; k < 3; ++k)
  {
    publishFrame(truthAt(k), stampAt(k));
    const auto odom = waitForOdometry(stampAt(k));
    ASSERT_TRUE(odom && tracked(*odom)) << "frame " << k;
    if (k == 0) origin_estimate = cameraPose(*odom);
  }
  const MapSize map_before = settledMap();
  ASSERT_GT(map_before.points, 0);

  // The clouds the chain would make of the next path frame, to spoil.
  const RenderedFrame rendered = renderFrame(scene_, truthAt(k), camera_, 999);
  DepthImageView view{reinterpret_cast<const uint8_t*>(rendered.depth_mm.data()), rendered.width, rendered.height,
                      2 * rendered.width};
  std::string error;
  const Cloud::Ptr organized = depthToCloud(view, camera_.intrinsics, DepthToCloudSettings(), nullptr, &error);
  ASSERT_TRUE(organized) << error;
  organized->header.frame_id = kCameraFrame;
  const CloudNormal::Ptr downsampled = downsampleWithNormals(*organized, OrganizedNormalSettings(), DownsampleSettings());
  downsampled->header.frame_id = kCameraFrame;

  ros::Publisher cloud_pub = nh_.advertise<Cloud>("cloud", 5);
  ros::Publisher downsampled_pub = nh_.advertise<CloudNormal>("cloud_downsampled", 5);
  ASSERT_TRUE(waitUntil([&] { return cloud_pub.getNumSubscribers() > 0 && downsampled_pub.getNumSubscribers() > 0; }))
      << "downsample or odometry did not subscribe to this test's clouds";
  double t = 5000.0 + (k - 1) / 15.0;
  const auto send = [&](auto cloud, ros::Publisher& pub, const std::string& warning, bool expect_odometry) {
    SCOPED_TRACE(warning);
    const ros::Time stamp = microsecondStamp(t += 0.002);
    pcl_conversions::toPCL(stamp, cloud->header.stamp);
    const size_t mark = warningMark();
    pub.publish(cloud);
    EXPECT_TRUE(waitForWarning(warning, mark)) << "got:" << warningsSince(mark);
    if (expect_odometry)
    {
      const auto odom = waitForOdometry(stamp);
      ASSERT_TRUE(odom);
      EXPECT_FALSE(tracked(*odom));
    }
    else
      EXPECT_EQ(odomCount(stamp), 0u);
  };
  send(boost::make_shared<Cloud>(), cloud_pub, "Skipping an unorganized cloud", false);
  {
    auto infinite = boost::make_shared<Cloud>(*organized);
    for (Point& p : infinite->points) p.x = p.y = p.z = std::numeric_limits<float>::infinity();
    send(infinite, cloud_pub, "0 finite with a normal", false);
  }
  send(boost::make_shared<CloudNormal>(), downsampled_pub, "Skipping a cloud of 0 points", false);
  {
    auto infinite = boost::make_shared<CloudNormal>(*downsampled);
    for (size_t i = 0; i < infinite->size(); i += 7) infinite->points[i].z = std::numeric_limits<float>::infinity();
    send(infinite, downsampled_pub, "with a non-finite position", true);
  }
  {
    auto nan_normals = boost::make_shared<CloudNormal>(*downsampled);
    for (size_t i = 0; i < nan_normals->size(); i += 7) nan_normals->points[i].normal_x = std::nanf("");
    send(nan_normals, downsampled_pub, "with a non-finite normal", true);
  }
  {
    auto huge = boost::make_shared<CloudNormal>(*downsampled);
    for (size_t i = 0; i < huge->size(); i += 7) huge->points[i].x = 1e7f;
    send(huge, downsampled_pub, "farther than 1000 m", true);
  }
  bool settled = false;
  const MapSize map_after = settledMap(&settled);
  EXPECT_TRUE(settled);
  EXPECT_EQ(map_after.points, map_before.points);
  EXPECT_EQ(map_after.keyframes, map_before.keyframes);

  // An organized cloud with huge points among good ones: they are filtered, the frame is tracked.
  {
    auto huge = boost::make_shared<Cloud>(*organized);
    for (size_t i = 0; i < huge->size(); i += 3) huge->points[i].x = huge->points[i].y = huge->points[i].z = 1e30f;
    const ros::Time stamp = stampAt(k);
    pcl_conversions::toPCL(stamp, huge->header.stamp);
    cloud_pub.publish(huge);
    const auto odom = waitForOdometry(stamp);
    ASSERT_TRUE(odom);
    EXPECT_TRUE(tracked(*odom)) << (statusAt(stamp) ? statusAt(stamp)->reason : "");
    ++k;
  }
  // And the next good frames are tracked where the ground truth says.
  for (int end = k + 2; k < end; ++k)
  {
    publishFrame(truthAt(k), stampAt(k));
    const auto odom = waitForOdometry(stampAt(k));
    ASSERT_TRUE(odom && tracked(*odom)) << "frame " << k;
    const Isometry error =
        (truthAt(0).inverse() * truthAt(k)).inverse() * (origin_estimate.inverse() * cameraPose(*odom));
    EXPECT_LT(error.translation().norm(), 0.03) << "frame " << k;
    EXPECT_LT(angleDeg(error), 1.5) << "frame " << k;
  }
}

TEST_F(FaultTest, AFaultRepeatingAtTheCameraRateIsWarnedAboutOnce)
{
  const RenderedFrame frame = renderFrame(scene_, scriptedCameraPose(25.0), camera_, 0);
  const size_t mark = warningMark();
  const ros::WallTime start = ros::WallTime::now();
  for (int i = 0; i < 10; ++i)
  {
    // Each image with a camera_info of its own stamp: a mono8 image, then a good one whose
    // camera_info says 160x120.
    const ros::Time stamp = microsecondStamp(6000.0 + i / 15.0);
    auto image = depthMessage(frame, stamp, kCameraFrame);
    image->encoding = "mono8";
    publish(image, cameraInfo(camera_.intrinsics, stamp, kCameraFrame));
    const ros::Time small_stamp = microsecondStamp(6000.0 + i / 15.0 + 1.0 / 30.0);
    auto info = cameraInfo(camera_.intrinsics, small_stamp, kCameraFrame);
    info->width = 160;
    info->height = 120;
    publish(depthMessage(frame, small_stamp, kCameraFrame), info);
    // At the camera's rate, slower than depth_to_cloud: none is lost in its queue.
    ros::WallDuration(1.0 / 30.0).sleep();
  }
  // Every image has been through depth_to_cloud, and its warnings are here.
  ASSERT_TRUE(flushWarnings());
  const double seconds = (ros::WallTime::now() - start).toSec();
  // A good frame after them is tracked: nothing of the faults stayed behind.
  const ros::Time stamp = microsecondStamp(6001.0);
  publishFrame(scriptedCameraPose(25.0), stamp);
  const auto odom = waitForOdometry(stamp);
  ASSERT_TRUE(odom);
  EXPECT_TRUE(tracked(*odom));
  for (int i = 0; i < 10; ++i)
    EXPECT_EQ(odomCount(microsecondStamp(6000.0 + i / 15.0 + 1.0 / 30.0)), 0u) << "a 160x120 frame was not dropped";
  std::lock_guard<std::mutex> lock(mutex_);
  // One report per problem per 5 s: twice only if the ten faults took longer than that to go through.
  const size_t most = seconds < 5.0 ? 1 : 2;
  for (const std::string problem : {"Unsupported depth encoding 'mono8'", "but camera_info says 160x120"})
  {
    EXPECT_GE(countWarnings(problem, mark), 1u) << problem;
    EXPECT_LE(countWarnings(problem, mark), most) << problem << " in " << seconds << " s";
  }
}

TEST_F(FaultTest, ADepthImageIsPairedWithTheCameraInfoOfItsStamp)
{
  const auto truthAt = [](int k) { return scriptedCameraPose(22.0 + k / 15.0); };
  // After the stamps of the tests before (time going back would restart the map).
  const auto stampAt = [](int k) { return microsecondStamp(6100.0 + k / 15.0); };
  int k = 0;
  for (; k < 2; ++k)
  {
    publishFrame(truthAt(k), stampAt(k));
    const auto odom = waitForOdometry(stampAt(k));
    ASSERT_TRUE(odom && tracked(*odom)) << "frame " << k;
  }

  // A camera_info of another size at the image's stamp, and a good one of the next frame before
  // the image comes: the image goes with its own (and is dropped), never with the latest.
  {
    const RenderedFrame rendered = renderFrame(scene_, truthAt(k), camera_, frame_index_++);
    auto small = cameraInfo(camera_.intrinsics, stampAt(k), kCameraFrame);
    small->width = 400;
    small->height = 300;
    const size_t mark = warningMark();
    info_pub_.publish(small);
    info_pub_.publish(cameraInfo(camera_.intrinsics, stampAt(k + 1), kCameraFrame));
    depth_pub_.publish(depthMessage(rendered, stampAt(k), kCameraFrame));
    EXPECT_TRUE(waitForWarning("depth image is 640x480 but camera_info says 400x300", mark)) << warningsSince(mark);
    const int dropped = k++;
    // The next image finds its camera_info, which came before it.
    depth_pub_.publish(depthMessage(renderFrame(scene_, truthAt(k), camera_, frame_index_++), stampAt(k), kCameraFrame));
    const auto odom = waitForOdometry(stampAt(k));
    ASSERT_TRUE(odom);
    EXPECT_TRUE(tracked(*odom));
    EXPECT_EQ(odomCount(stampAt(dropped)), 0u) << "the image went with the latest camera_info, not with its own";
    ++k;
  }

  // An image whose camera_info never comes: dropped with a warning once the camera_info of a
  // frame after it has come (it is never paired with one of theirs); those frames are tracked.
  {
    const int orphan = k++;
    const size_t mark = warningMark();
    depth_pub_.publish(depthMessage(renderFrame(scene_, truthAt(orphan), camera_, frame_index_++), stampAt(orphan),
                                    kCameraFrame));
    for (int end = k + 3; k < end; ++k)
    {
      publishFrame(truthAt(k), stampAt(k));
      const auto odom = waitForOdometry(stampAt(k));
      ASSERT_TRUE(odom) << "frame " << k;
      EXPECT_TRUE(tracked(*odom)) << "frame " << k;
    }
    EXPECT_TRUE(waitForWarning("with the depth image's stamp " + std::to_string(stampAt(orphan).toSec()), mark))
        << warningsSince(mark);
    EXPECT_EQ(odomCount(stampAt(orphan)), 0u);
  }
}

TEST_F(FaultTest, DepthImagesWithoutAnyCameraInfoAreDroppedWithAWarning)
{
  // A DepthToCloud of its own, on topics nothing else publishes camera_info on.
  nodelet::NodeletLoad load;
  load.request.name = "/lonely_depth_to_cloud";
  load.request.type = "kinect_mapping/DepthToCloud";
  load.request.remap_source_args = {"/cloud", "/depth/image", "/depth/camera_info"};
  load.request.remap_target_args = {"/lonely/cloud", "/lonely/depth/image", "/lonely/depth/camera_info"};
  ASSERT_TRUE(ros::service::call("manager/load_nodelet", load) && load.response.success);
  int clouds = 0;
  ros::Subscriber cloud_sub = nh_.subscribe<sensor_msgs::PointCloud2>("/lonely/cloud", 5, [&](const sensor_msgs::PointCloud2ConstPtr&) {
    std::lock_guard<std::mutex> lock(mutex_);
    ++clouds;
  });
  ros::Publisher depth_pub = nh_.advertise<sensor_msgs::Image>("/lonely/depth/image", 10);
  ASSERT_TRUE(waitUntil([&] { return depth_pub.getNumSubscribers() > 0; })) << "it never subscribed";
  const RenderedFrame frame = renderFrame(scene_, scriptedCameraPose(5.0), camera_, 0);
  const size_t mark = warningMark();
  // Images wait for their camera_info up to the depth queue's length (5), then go; at the
  // camera's rate, none is lost in the queue before that.
  for (int i = 0; i < 20; ++i)
  {
    depth_pub.publish(depthMessage(frame, microsecondStamp(6500.0 + i / 30.0), kCameraFrame));
    ros::WallDuration(1.0 / 30.0).sleep();
  }
  EXPECT_TRUE(waitForWarning("No camera_info received yet on /lonely/depth/camera_info", mark)) << warningsSince(mark);
  {
    std::lock_guard<std::mutex> lock(mutex_);
    EXPECT_EQ(clouds, 0);
  }
  cloud_sub.shutdown();
  nodelet::NodeletUnload unload;
  unload.request.name = load.request.name;
  EXPECT_TRUE(ros::service::call("manager/unload_nodelet", unload) && unload.response.success);
}

int main(int argc, char** argv)
{
  ::testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "test_faults");
  ros::AsyncSpinner spinner(2);
  spinner.start();
  return RUN_ALL_TESTS();
}
