// The whole chain in one manager: rendered depth images of the simulated room with a known camera
// motion go in; odometry (of base_link, REP-105), the map cloud and tf must come out, and bad
// input must not stop them.
#include <condition_variable>
#include <map>
#include <mutex>

#include <gtest/gtest.h>
#include <kinect_mapping/RegistrationStatus.h>
#include <nav_msgs/Odometry.h>
#include <nav_msgs/Path.h>
#include <pcl_conversions/pcl_conversions.h>
#include <pcl_ros/point_cloud.h>
#include <ros/ros.h>
#include <sensor_msgs/PointCloud2.h>
#include <tf2_eigen/tf2_eigen.h>
#include <tf2_ros/buffer.h>
#include <tf2_ros/transform_listener.h>

#include <kinect_mapping/sim/simulated_scene.h>

#include "sim_messages.h"

using namespace kinect_mapping;

namespace
{
const std::string kCameraFrame = "camera_depth_optical_frame";

class ChainTest : public ::testing::Test
{
protected:
  void SetUp() override
  {
    depth_pub_ = nh_.advertise<sensor_msgs::Image>("camera/depth/image_raw", 5);
    info_pub_ = nh_.advertise<sensor_msgs::CameraInfo>("camera/depth/camera_info", 5);
    odom_sub_ = nh_.subscribe("odom", 50, &ChainTest::odomCallback, this);
    map_sub_ = nh_.subscribe("map_cloud", 2, &ChainTest::mapCallback, this);
    // The chain subscribes lazily, from the odometry nodelet back to depth_to_cloud. Every
    // connection is up before the first frame: a message sent before its subscriber is connected
    // is lost (the first camera_info, and with it the first frame; the first odometry).
    const auto connected = [this] {
      return depth_pub_.getNumSubscribers() > 0 && info_pub_.getNumSubscribers() > 0 &&
             odom_sub_.getNumPublishers() > 0 && map_sub_.getNumPublishers() > 0;
    };
    const ros::WallTime deadline = ros::WallTime::now() + ros::WallDuration(30);
    while (!connected() && ros::WallTime::now() < deadline) ros::WallDuration(0.05).sleep();
    ASSERT_TRUE(connected()) << "the chain is not connected: depth " << depth_pub_.getNumSubscribers()
                             << ", camera_info " << info_pub_.getNumSubscribers() << ", odom "
                             << odom_sub_.getNumPublishers() << ", map_cloud " << map_sub_.getNumPublishers();
    // The camera's mount, from pipeline.launch.xml's static frames.
    std::string error;
    ASSERT_TRUE(tf_buffer_.canTransform("base_link", kCameraFrame, ros::Time(0), ros::Duration(10.0), &error)) << error;
    T_base_camera_ = tf2::transformToEigen(tf_buffer_.lookupTransform("base_link", kCameraFrame, ros::Time(0)));
  }

  void odomCallback(const nav_msgs::OdometryConstPtr& odom)
  {
    std::lock_guard<std::mutex> lock(mutex_);
    odoms_[odom->header.stamp] = odom;
    changed_.notify_all();
  }

  void mapCallback(const sensor_msgs::PointCloud2ConstPtr& map)
  {
    std::lock_guard<std::mutex> lock(mutex_);
    map_points_ = map->width * map->height;
    ++map_messages_;
    changed_.notify_all();
  }

  void publish(const sensor_msgs::ImagePtr& depth, const sensor_msgs::CameraInfoPtr& info)
  {
    info_pub_.publish(info);
    ros::WallDuration(0.01).sleep();
    depth_pub_.publish(depth);
  }

  // Publishes a rendered frame and waits for its odometry.
  nav_msgs::OdometryConstPtr track(const Isometry& T_world_camera, const ros::Time& stamp, unsigned index)
  {
    const RenderedFrame frame = renderFrame(scene_, T_world_camera, camera_, index);
    publish(test::depthMessage(frame, stamp, kCameraFrame), test::cameraInfo(camera_.intrinsics, stamp, kCameraFrame));
    return waitForOdometry(stamp, 10.0);
  }

  // Clouds carry PCL headers, whose stamps have microsecond resolution: the odometry of a frame
  // is stamped within a microsecond of the image.
  nav_msgs::OdometryConstPtr findOdometry(const ros::Time& stamp)
  {
    auto it = odoms_.lower_bound(stamp - ros::Duration(1e-6));
    return it != odoms_.end() && it->first <= stamp + ros::Duration(1e-6) ? it->second : nullptr;
  }

  nav_msgs::OdometryConstPtr waitForOdometry(const ros::Time& stamp, double seconds)
  {
    std::unique_lock<std::mutex> lock(mutex_);
    changed_.wait_for(lock, std::chrono::duration<double>(seconds), [&] { return findOdometry(stamp) != nullptr; });
    return findOdometry(stamp);
  }

  // The camera's pose in the odom frame, from the odometry of the base.
  Isometry cameraPose(const nav_msgs::Odometry& odom) const
  {
    EXPECT_EQ(odom.child_frame_id, "base_link");
    Isometry T_odom_base;
    tf2::fromMsg(odom.pose.pose, T_odom_base);
    return T_odom_base * T_base_camera_;
  }

  ros::NodeHandle nh_;
  tf2_ros::Buffer tf_buffer_;
  tf2_ros::TransformListener tf_listener_{tf_buffer_};
  Isometry T_base_camera_ = Isometry::Identity();
  ros::Publisher depth_pub_, info_pub_;
  std::mutex mutex_;
  std::condition_variable changed_;
  std::map<ros::Time, nav_msgs::OdometryConstPtr> odoms_;
  size_t map_points_ = 0;
  int map_messages_ = 0;
  // After what their callbacks use, so destroyed before it: no callback runs on members already gone.
  ros::Subscriber odom_sub_, map_sub_;

  SimulatedScene scene_ = makeIndoorRoom(1);
  SimulatedCameraSettings camera_;
};

double angleDeg(const Isometry& T) { return Eigen::AngleAxisd(T.linear()).angle() * 180.0 / M_PI; }
}  // namespace

TEST_F(ChainTest, OdometryRecoversTheKnownMotionAndTheMapAndTfComeOut)
{
  const int frames = 30;
  const double frame_period = 1.0 / 15.0;  // every second frame of the 30 Hz path
  Isometry previous_truth, previous_estimate;
  ros::Time last_stamp;
  for (int k = 0; k < frames; ++k)
  {
    const Isometry truth = scriptedCameraPose(k * frame_period);
    // Microsecond stamps, as the capture and simulated camera nodelets make them: PCL headers
    // keep no finer resolution, and tf lookups at the image stamp then match exactly.
    last_stamp = microsecondStamp(1000.0 + k * frame_period);
    const nav_msgs::OdometryConstPtr odom = track(truth, last_stamp, k);
    ASSERT_TRUE(odom) << "no odometry for frame " << k;
    EXPECT_LT(odom->pose.covariance[0], 1.0) << "frame " << k << " was not tracked";
    const Isometry estimate = cameraPose(*odom);
    if (k > 0)
    {
      const Isometry true_step = previous_truth.inverse() * truth;
      const Isometry estimated_step = previous_estimate.inverse() * estimate;
      const Isometry error = true_step.inverse() * estimated_step;
      EXPECT_LT(error.translation().norm(), 0.01) << "frame " << k;
      EXPECT_LT(angleDeg(error), 1.0) << "frame " << k;
    }
    previous_truth = truth;
    previous_estimate = estimate;
  }

  std::unique_lock<std::mutex> lock(mutex_);
  changed_.wait_for(lock, std::chrono::seconds(10), [&] { return map_points_ > 0; });
  EXPECT_GT(map_points_, 10000u) << "the map cloud was not published";
  lock.unlock();

  std::string error;
  EXPECT_TRUE(tf_buffer_.canTransform("map", kCameraFrame, last_stamp, ros::Duration(5.0), &error)) << error;
  EXPECT_TRUE(tf_buffer_.canTransform("odom", "base_link", last_stamp, ros::Duration(1.0), &error)) << error;
}

TEST_F(ChainTest, BadInputIsSkippedAndTheNextGoodFrameIsTracked)
{
  const Isometry start = scriptedCameraPose(0.0);
  const RenderedFrame good = renderFrame(scene_, start, camera_, 0);
  // Earlier than the first test's frames: time going back restarts the odometry, as a looping bag does.
  double t = 500.0;
  auto next_stamp = [&t] { return ros::Time(t += 0.1); };
  const auto info = [&](const ros::Time& stamp) { return test::cameraInfo(camera_.intrinsics, stamp, kCameraFrame); };

  // The first good frame starts (or continues) the odometry.
  ros::Time stamp = next_stamp();
  publish(test::depthMessage(good, stamp, kCameraFrame), info(stamp));
  ASSERT_TRUE(waitForOdometry(stamp, 10.0));

  std::vector<std::pair<std::string, ros::Time>> rejected;
  {  // all NaN: every reading is 0 (no depth)
    RenderedFrame blank = good;
    std::fill(blank.depth_mm.begin(), blank.depth_mm.end(), 0);
    stamp = next_stamp();
    publish(test::depthMessage(blank, stamp, kCameraFrame), info(stamp));
    rejected.emplace_back("all-NaN depth", stamp);
  }
  {  // unsupported encoding
    stamp = next_stamp();
    auto image = test::depthMessage(good, stamp, kCameraFrame);
    image->encoding = "rgb8";
    publish(image, info(stamp));
    rejected.emplace_back("rgb8 depth", stamp);
  }
  {  // camera_info of zeros
    stamp = next_stamp();
    auto zeros = info(stamp);
    zeros->K.fill(0.0);
    publish(test::depthMessage(good, stamp, kCameraFrame), zeros);
    rejected.emplace_back("zero camera_info", stamp);
  }
  {  // size disagreeing with camera_info
    stamp = next_stamp();
    auto small = info(stamp);
    small->width = 320;
    publish(test::depthMessage(good, stamp, kCameraFrame), small);
    rejected.emplace_back("size mismatch", stamp);
  }
  for (const std::string topic : {"cloud", "cloud_downsampled"})
  {  // empty clouds straight into downsample and odometry
    stamp = next_stamp();
    auto empty = boost::make_shared<CloudNormal>();
    empty->header.frame_id = kCameraFrame;
    pcl_conversions::toPCL(stamp, empty->header.stamp);
    ros::Publisher pub = nh_.advertise<CloudNormal>(topic, 1);
    const ros::WallTime deadline = ros::WallTime::now() + ros::WallDuration(5);
    while (pub.getNumSubscribers() == 0 && ros::WallTime::now() < deadline) ros::WallDuration(0.01).sleep();
    pub.publish(empty);
    ros::WallDuration(0.1).sleep();
    rejected.emplace_back("empty cloud on " + topic, stamp);
  }
  {  // an empty image
    stamp = next_stamp();
    auto image = test::depthMessage(good, stamp, kCameraFrame);
    image->data.clear();
    publish(image, info(stamp));
    rejected.emplace_back("empty image", stamp);
  }

  // A good frame after all of that is tracked, at the pose of the first one.
  stamp = next_stamp();
  publish(test::depthMessage(good, stamp, kCameraFrame), info(stamp));
  const nav_msgs::OdometryConstPtr recovered = waitForOdometry(stamp, 10.0);
  ASSERT_TRUE(recovered) << "the chain stopped after bad input";
  EXPECT_LT(recovered->pose.covariance[0], 1.0);
  for (const auto& r : rejected) EXPECT_FALSE(waitForOdometry(r.second, 0.0)) << r.first << " was not rejected";
}

int main(int argc, char** argv)
{
  ::testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "test_chain");
  ros::AsyncSpinner spinner(2);
  spinner.start();
  return RUN_ALL_TESTS();
}
