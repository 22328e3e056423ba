// /diagnostics on simulation.launch: every nodelet of the chain and the simulated camera report
// OK with the rate of what they receive (send), the registration that it tracks, a lazily
// subscribed nodelet that nobody listens to is idle; a depth_to_cloud waiting on a topic that
// nobody publishes goes WARN naming the topic, and logs the image topics that do exist; one whose
// every depth image is unusable goes ERROR saying why.
#include <map>
#include <mutex>
#include <string>
#include <vector>

#include <diagnostic_msgs/DiagnosticArray.h>
#include <gtest/gtest.h>
#include <kinect_mapping/Features.h>
#include <ros/ros.h>
#include <rosgraph_msgs/Log.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/PointCloud2.h>

#include "ros_test_support.h"

using kinect_mapping::test::waitFor;

namespace
{
const std::string kCamera = "/camera/simulated_camera: camera";
const std::string kDepthToCloud = "/mapping/depth_to_cloud: depth images";
const std::string kDownsample = "/mapping/downsample: clouds";
const std::string kFeatures = "/mapping/features: clouds";
const std::string kRegistration = "/mapping/registration: odometry";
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

  ros::Subscriber diagnostics_sub_, rosout_sub_;
  std::mutex mutex_;
  std::map<std::string, diagnostic_msgs::DiagnosticStatus> statuses_;
  std::vector<std::string> warnings_;
};
}  // namespace

TEST_F(DiagnosticsTest, EveryNodeletIsOkWithItsRateAndTheRegistrationTracks)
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
      {kFeatures, "input_rate"}, {kRegistration, "input_rate"}, {kMap, "input_rate"}};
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
          else if (name == kRegistration && value(status, "tracking") != "tracked")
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

int main(int argc, char** argv)
{
  ::testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "test_diagnostics");
  ros::AsyncSpinner spinner(2);
  spinner.start();
  return RUN_ALL_TESTS();
}
