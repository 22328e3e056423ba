// /diagnostics on simulation.launch: every nodelet of the chain and the simulated camera report
// OK with the rate of what they receive (send), the odometry that it tracks, a lazily
// subscribed nodelet that nobody listens to is idle; a depth_to_cloud waiting on a topic that
// nobody publishes goes WARN naming the topic, and logs the image topics that do exist; one whose
// every depth image is unusable goes ERROR saying why; an odometry that loses track says lost,
// then relocalizing; a capture without a device is an ERROR.
#include <map>
#include <mutex>
#include <string>
#include <vector>

#include <diagnostic_msgs/DiagnosticArray.h>
#include <gtest/gtest.h>
#include <kinect_mapping/Features.h>
#include <pcl_conversions/pcl_conversions.h>
#include <pcl_ros/point_cloud.h>
#include <ros/ros.h>
#include <rosgraph_msgs/Log.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/PointCloud2.h>

#include <kinect_mapping/types.h>

#include "ros_test_support.h"

using kinect_mapping::test::waitFor;

namespace
{
const std::string kCamera = "/camera/simulated_camera: camera";
const std::string kDepthToCloud = "/mapping/depth_to_cloud: depth images";
const std::string kDownsample = "/mapping/downsample: clouds";
const std::string kFeatures = "/mapping/features: clouds";
const std::string kOdometry = "/mapping/odometry: tracking";
const std::string kMap = "/mapping/map_accumulator: map";
// test_diagnostics.test loads it beside the chain, on a depth topic nobody publishes.
const std::string kLonely = "/lonely/depth_to_cloud: depth images";

std::string value(const diagnostic_msgs::DiagnosticStatus& status, const std::string& key)
{
  for (const auto& pair : status.values)
    if (pair.key == key) return pair.value;
  return "";
}

std::string describe(const diagnostic_msgs::DiagnosticStatus& status)
{
  std::string text = status.name + " level " + std::to_string(status.level) + " '" + status.message + "'";
  for (const auto& pair : status.values) text += " " + pair.key + "=" + pair.value;
  return text;
}

class DiagnosticsTest : public ::testing::Test
{
protected:
  void SetUp() override
  {
    diagnostics_sub_ = nh_.subscribe("/diagnostics", 100, &DiagnosticsTest::diagnosticsCallback, this);
    rosout_sub_ = nh_.subscribe("/rosout", 1000, &DiagnosticsTest::rosoutCallback, this);
  }

  /// The latest status of that name, if one came.
  bool latest(const std::string& name, diagnostic_msgs::DiagnosticStatus* status)
  {
    std::lock_guard<std::mutex> lock(mutex_);
    const auto it = statuses_.find(name);
    if (it == statuses_.end()) return false;
    *status = it->second;
    return true;
  }

  std::string describeAll()
  {
    std::lock_guard<std::mutex> lock(mutex_);
    std::string text;
    for (const auto& [name, status] : statuses_) text += "\n  " + describe(status);
    return text;
  }

  bool warned(const std::string& part)
  {
    std::lock_guard<std::mutex> lock(mutex_);
    for (const std::string& warning : warnings_)
      if (warning.find(part) != std::string::npos) return true;
    return false;
  }

  std::string warnings()
  {
    std::lock_guard<std::mutex> lock(mutex_);
    std::string text;
    for (const std::string& warning : warnings_) text += "\n  " + warning;
    return text;
  }

  ros::NodeHandle nh_;

private:
  void diagnosticsCallback(const diagnostic_msgs::DiagnosticArrayConstPtr& array)
  {
    std::lock_guard<std::mutex> lock(mutex_);
    for (const auto& status : array->status) statuses_[status.name] = status;
  }

  void rosoutCallback(const rosgraph_msgs::LogConstPtr& log)
  {
    if (log->level < rosgraph_msgs::Log::WARN) return;
    std::lock_guard<std::mutex> lock(mutex_);
    warnings_.push_back(log->msg);
  }

  std::mutex mutex_;
  std::map<std::string, diagnostic_msgs::DiagnosticStatus> statuses_;
  std::vector<std::string> warnings_;
  // After what their callbacks use, so destroyed before it: no callback runs on members already gone.
  ros::Subscriber diagnostics_sub_, rosout_sub_;
};
}  // namespace

TEST_F(DiagnosticsTest, EveryNodeletIsOkWithItsRateAndTheOdometryTracks)
{
  // ICP odometry does not subscribe to features: the features nodelet is idle, and that is OK.
  diagnostic_msgs::DiagnosticStatus features;
  ASSERT_TRUE(waitFor([&] { return latest(kFeatures, &features); }, 20)) << "no status " << kFeatures << describeAll();
  EXPECT_EQ(features.level, diagnostic_msgs::DiagnosticStatus::OK) << describe(features);
  EXPECT_EQ(features.message, "idle: no subscribers") << describe(features);

  // Listening to the features wakes it up.
  ros::Subscriber features_sub =
      nh_.subscribe<kinect_mapping::Features>("/mapping/features", 1, [this](const kinect_mapping::FeaturesConstPtr&) {});

  const std::map<std::string, std::string> rate_keys = {
      {kCamera, "output_rate"}, {kDepthToCloud, "input_rate"}, {kDownsample, "input_rate"},
      {kFeatures, "input_rate"}, {kOdometry, "input_rate"}, {kMap, "input_rate"}};
  std::string problems;
  const bool all_ok = waitFor(
      [&] {
        problems.clear();
        for (const auto& [name, key] : rate_keys)
        {
          diagnostic_msgs::DiagnosticStatus status;
          if (!latest(name, &status))
            problems += "\n  no status " + name;
          else if (status.level != diagnostic_msgs::DiagnosticStatus::OK || value(status, key).empty() ||
                   std::stod(value(status, key)) <= 0.0 || status.hardware_id.empty())
            problems += "\n  " + describe(status);
          else if (name == kOdometry && value(status, "tracking") != "tracked")
            problems += "\n  " + describe(status);
        }
        return problems.empty();
      },
      40);
  EXPECT_TRUE(all_ok) << "not every nodelet reported OK with a rate:" << problems;

  diagnostic_msgs::DiagnosticStatus map;
  ASSERT_TRUE(latest(kMap, &map));
  for (const char* key : {"graph_nodes", "graph_edges", "points", "paused", "relocalizing", "input_topic"})
    EXPECT_FALSE(value(map, key).empty()) << key << " missing: " << describe(map);
  EXPECT_EQ(value(map, "input_topic"), "/mapping/odom");
  diagnostic_msgs::DiagnosticStatus depth;
  ASSERT_TRUE(latest(kDepthToCloud, &depth));
  EXPECT_EQ(value(depth, "input_topic"), "/camera/depth/image_raw") << describe(depth);
}

TEST_F(DiagnosticsTest, ADepthTopicNobodyPublishesIsNamed)
{
  diagnostic_msgs::DiagnosticStatus lonely;
  ASSERT_TRUE(waitFor([&] { return latest(kLonely, &lonely); }, 20)) << "no status " << kLonely << describeAll();
  EXPECT_EQ(lonely.level, diagnostic_msgs::DiagnosticStatus::OK) << describe(lonely);
  EXPECT_EQ(lonely.message, "idle: no subscribers") << describe(lonely);

  // Someone wants its clouds: it subscribes to its depth topic, and nothing comes.
  ros::Subscriber cloud_sub =
      nh_.subscribe<sensor_msgs::PointCloud2>("/lonely/cloud", 1, [this](const sensor_msgs::PointCloud2ConstPtr&) {});
  const ros::WallTime subscribed = ros::WallTime::now();
  EXPECT_TRUE(waitFor(
      [&] { return latest(kLonely, &lonely) && lonely.level == diagnostic_msgs::DiagnosticStatus::WARN; }, 9))
      << describe(lonely);
  ROS_INFO("WARN %.1f s after subscribing: %s", (ros::WallTime::now() - subscribed).toSec(), lonely.message.c_str());
  EXPECT_NE(lonely.message.find("/nobody/depth/image"), std::string::npos) << describe(lonely);

  // The log says what to remap it to: the image topics that exist.
  EXPECT_TRUE(waitFor([&] { return warned("No depth image on /nobody/depth/image"); }, 5)) << warnings();
  EXPECT_TRUE(warned("/camera/depth/image_raw")) << warnings();
}

TEST_F(DiagnosticsTest, DepthImagesThatCannotBeConvertedAreAnError)
{
  ros::Subscriber cloud_sub =
      nh_.subscribe<sensor_msgs::PointCloud2>("/lonely/cloud", 1, [this](const sensor_msgs::PointCloud2ConstPtr&) {});
  ros::Publisher depth_pub = nh_.advertise<sensor_msgs::Image>("/nobody/depth/image", 10);
  ros::Publisher info_pub = nh_.advertise<sensor_msgs::CameraInfo>("/nobody/depth/camera_info", 10);
  ASSERT_TRUE(waitFor([&] { return depth_pub.getNumSubscribers() > 0 && info_pub.getNumSubscribers() > 0; }, 10));

  // 8-bit grey images, paired with their camera_info: every one of them is unusable.
  diagnostic_msgs::DiagnosticStatus lonely;
  const auto error = [&] { return latest(kLonely, &lonely) && lonely.level == diagnostic_msgs::DiagnosticStatus::ERROR; };
  const ros::WallTime deadline = ros::WallTime::now() + ros::WallDuration(8);
  while (!error() && ros::WallTime::now() < deadline)
  {
    auto info = boost::make_shared<sensor_msgs::CameraInfo>();
    info->header.stamp = ros::Time::now();
    info->header.frame_id = "camera_depth_optical_frame";
    info->width = 16;
    info->height = 12;
    info->K = {20, 0, 8, 0, 20, 6, 0, 0, 1};
    auto image = boost::make_shared<sensor_msgs::Image>();
    image->header = info->header;
    image->width = info->width;
    image->height = info->height;
    image->encoding = "mono8";
    image->step = image->width;
    image->data.assign(image->step * image->height, 100);
    info_pub.publish(info);
    depth_pub.publish(image);
    ros::WallDuration(0.1).sleep();
  }
  ASSERT_TRUE(error()) << describe(lonely);
  EXPECT_NE(lonely.message.find("Unsupported depth encoding 'mono8'"), std::string::npos) << describe(lonely);
  EXPECT_GT(std::stod(value(lonely, "input_rate")), 0.0) << describe(lonely);
}

namespace
{
// Three faces of a box's corner, `offset` along x: enough geometry for ICP to lock on.
boost::shared_ptr<kinect_mapping::CloudNormal> corner(double offset, const ros::Time& stamp)
{
  auto cloud = boost::make_shared<kinect_mapping::CloudNormal>();
  for (int i = 0; i < 30; ++i)
    for (int j = 0; j < 30; ++j)
    {
      const float u = 0.02f * i, v = 0.02f * j;
      for (int face = 0; face < 3; ++face)
      {
        kinect_mapping::PointNormal p;
        const float xyz[3][3] = {{u, v, 0.0f}, {u, 0.0f, v}, {0.0f, u, v}};
        p.x = xyz[face][0] + static_cast<float>(offset);
        p.y = xyz[face][1];
        p.z = xyz[face][2] + 1.5f;
        p.normal_x = face == 2;
        p.normal_y = face == 1;
        p.normal_z = face == 0;
        cloud->push_back(p);
      }
    }
  cloud->header.frame_id = "lost_camera";
  pcl_conversions::toPCL(stamp, cloud->header.stamp);
  return cloud;
}
}  // namespace

// The odometry /lost/odometry is fed a corner, then the corner 1.5 m away: it loses
// track; a third frame there restarts the odometry (max_lost_frames 3), and one more is tracked
// from the restart: relocalizing.
TEST_F(DiagnosticsTest, ALostOdometrySaysSoAndThenRelocalizes)
{
  const std::string name = "/lost/odometry: tracking";
  ros::Publisher cloud_pub = nh_.advertise<kinect_mapping::CloudNormal>("/lost/cloud_downsampled", 10);
  ASSERT_TRUE(waitFor([&] { return cloud_pub.getNumSubscribers() > 0; }, 10));
  const auto publish = [&](double offset) {
    cloud_pub.publish(corner(offset, ros::Time::now()));
    ros::WallDuration(0.2).sleep();
  };
  diagnostic_msgs::DiagnosticStatus status;
  const auto tracking = [&](const std::string& state) {
    return latest(name, &status) && value(status, "tracking") == state;
  };

  publish(0.0);
  publish(0.0);
  EXPECT_TRUE(waitFor([&] { return tracking("tracked"); }, 4)) << describe(status);
  EXPECT_EQ(status.level, diagnostic_msgs::DiagnosticStatus::OK) << describe(status);

  publish(1.5);
  publish(1.5);
  EXPECT_TRUE(waitFor([&] { return tracking("lost"); }, 4)) << describe(status);
  EXPECT_EQ(status.level, diagnostic_msgs::DiagnosticStatus::WARN) << describe(status);
  EXPECT_NE(status.message.find("lost: 2 frames not tracked"), std::string::npos) << describe(status);
  EXPECT_EQ(value(status, "frames_lost"), "2") << describe(status);

  publish(1.5);
  publish(1.5);
  EXPECT_TRUE(waitFor([&] { return tracking("relocalizing"); }, 4)) << describe(status);
  EXPECT_EQ(status.level, diagnostic_msgs::DiagnosticStatus::WARN) << describe(status);
  EXPECT_EQ(value(status, "loss_restarts"), "1") << describe(status);

  // A frame stamped like the one before is dropped, and counted.
  const ros::Time stamp = ros::Time::now();
  cloud_pub.publish(corner(1.5, stamp));
  cloud_pub.publish(corner(1.5, stamp));
  EXPECT_TRUE(waitFor([&] { return latest(name, &status) && value(status, "frames_dropped") == "1"; }, 4))
      << describe(status);
}

// kinect_mapping/Registration loads the odometry nodelet, which reads the parameters of the
// section's former name beside it (its odom frame is its hardware id).
TEST_F(DiagnosticsTest, TheOdometryStillLoadsUnderItsFormerNames)
{
  diagnostic_msgs::DiagnosticStatus former;
  ASSERT_TRUE(waitFor([&] { return latest("/former/odometry: tracking", &former); }, 10)) << describeAll();
  EXPECT_EQ(former.hardware_id, "former_odom") << describe(former);
  EXPECT_TRUE(kinect_mapping::test::hasService("/former/odometry/reset"));
}

TEST_F(DiagnosticsTest, ACaptureWithoutADeviceIsAnError)
{
  diagnostic_msgs::DiagnosticStatus capture;
  EXPECT_TRUE(waitFor([&] { return latest("/nodevice/capture: device", &capture); }, 10)) << describeAll();
  EXPECT_EQ(capture.level, diagnostic_msgs::DiagnosticStatus::ERROR) << describe(capture);
  EXPECT_NE(capture.message.find("no device: unknown backend 'no_such_backend'"), std::string::npos)
      << describe(capture);
  EXPECT_EQ(value(capture, "device"), "none") << describe(capture);
}

int main(int argc, char** argv)
{
  ::testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "test_diagnostics");
  ros::AsyncSpinner spinner(2);
  spinner.start();
  return RUN_ALL_TESTS();
}
