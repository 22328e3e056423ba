// A bag as record.launch compressed:=true writes it (image_transport's compressedDepth PNG and
// JPEG color, beside the raw camera_info and tf), made while test_compressed_bag.test is read
// (this binary's --prepare-bag: simulate_bag's raw bag, its images encoded with the codec the
// recorder's kinect_mapping/CompressImages uses). map_bag maps it as well as the raw bag, and
// replay.launch plays it into the chain through kinect_mapping/DecompressImages.
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <map>
#include <mutex>
#include <regex>
#include <string>

#include <gtest/gtest.h>
#include <nav_msgs/Odometry.h>
#include <ros/ros.h>
#include <rosbag/bag.h>
#include <rosbag/view.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <std_srvs/SetBool.h>
#include <tf2_msgs/TFMessage.h>

#include <kinect_mapping/ros/compressed_images.h>
#include "ros_test_support.h"
#include "tum_datasets.h"

namespace fs = std::filesystem;
using namespace kinect_mapping;
using namespace kinect_mapping::test;

namespace
{
// 2 s of the simulated loop at 30 frames/s: 60 frames, enough for an ATE, quick to replay.
const char* const kSimulateArguments = " --duration 2 --rate 30";

std::string rawBagOf(const std::string& bag) { return bag + ".raw.bag"; }
std::string groundTruthOf(const std::string& bag) { return bag + ".groundtruth.txt"; }

// The raw bag's messages into `bag`, the images compressed under record.launch's topic names.
void compressBag(const std::string& raw_path, const std::string& bag_path)
{
  rosbag::Bag raw(raw_path, rosbag::bagmode::Read);
  rosbag::Bag out(bag_path, rosbag::bagmode::Write);
  for (const rosbag::MessageInstance& message : rosbag::View(raw))
  {
    const std::string& topic = message.getTopic();
    if (const sensor_msgs::ImageConstPtr image = message.instantiate<sensor_msgs::Image>())
    {
      if (topic == "/camera/depth/image_raw")
        out.write("/camera/depth/image_raw/compressedDepth", message.getTime(), encodeCompressedDepth(*image));
      else
        out.write("/camera/rgb/image_raw/compressed", message.getTime(), encodeCompressedColor(*image, "jpeg", 90));
    }
    else if (const sensor_msgs::CameraInfoConstPtr info = message.instantiate<sensor_msgs::CameraInfo>())
      out.write(topic, message.getTime(), info);
    else if (const tf2_msgs::TFMessageConstPtr tf = message.instantiate<tf2_msgs::TFMessage>())
      out.write(topic, message.getTime(), tf);
  }
}

int prepareBag(const std::string& bag)
{
  const fs::path log = bag + ".simulate_bag.log";
  const int status = runCommand(toolPath("simulate_bag") + " --output " + rawBagOf(bag) + kSimulateArguments +
                                    " --groundtruth " + groundTruthOf(bag),
                                log);
  if (status != 0)
  {
    std::fprintf(stderr, "test_compressed_bag: simulate_bag failed (exit status %d):\n%s", status,
                 readText(log).c_str());
    return 1;
  }
  try
  {
    compressBag(rawBagOf(bag), bag);
  }
  catch (const std::exception& error)
  {
    std::fprintf(stderr, "test_compressed_bag: %s\n", error.what());
    return 1;
  }
  std::printf("%s", bag.c_str());
  return 0;
}

double jsonNumber(const std::string& json, const std::string& key)
{
  std::smatch match;
  if (!std::regex_search(json, match, std::regex("\"" + key + "\": (-?[0-9.eE+-]+)"))) return std::nan("");
  return std::stod(match[1]);
}

std::string bagPath()
{
  std::string bag;
  ros::param::get("/test_compressed_bag_bag", bag);
  return bag;
}
}  // namespace

TEST(CompressedBag, TheBagHoldsOnlyCompressedImages)
{
  const std::string bag_path = bagPath();
  ASSERT_FALSE(bag_path.empty()) << "the .test file's --prepare-bag failed";
  rosbag::Bag bag(bag_path, rosbag::bagmode::Read);
  std::map<std::string, std::string> types;
  for (const rosbag::ConnectionInfo* connection : rosbag::View(bag).getConnections())
    types[connection->topic] = connection->datatype;
  EXPECT_EQ(types["/camera/depth/image_raw/compressedDepth"], "sensor_msgs/CompressedImage");
  EXPECT_EQ(types["/camera/rgb/image_raw/compressed"], "sensor_msgs/CompressedImage");
  EXPECT_EQ(types.count("/camera/depth/image_raw"), 0u);
  // Lossless depth and JPEG color: far smaller than the raw images.
  EXPECT_LT(fs::file_size(bag_path), fs::file_size(rawBagOf(bag_path)) / 2);
}

TEST(CompressedBag, MapBagMapsItLikeTheRawBag)
{
  const std::string bag = bagPath();
  ASSERT_FALSE(bag.empty());
  const fs::path raw_out = bag + ".raw_map", compressed_out = bag + ".compressed_map";
  for (const auto& [input, output] : {std::make_pair(rawBagOf(bag), raw_out), std::make_pair(bag, compressed_out)})
  {
    const fs::path log = output.string() + ".log";
    const int status = runCommand(toolPath("map_bag") + " --bag " + input + " --output " + output.string() +
                                      " --use-color --groundtruth " + groundTruthOf(bag),
                                  log);
    ASSERT_EQ(status, 0) << readText(log);
    std::printf("%s", readText(log).c_str());
  }
  const std::string raw = readText(raw_out / "summary.json"), compressed = readText(compressed_out / "summary.json");
  EXPECT_NE(compressed.find("\"depth_topic\": \"/camera/depth/image_raw/compressedDepth\""), std::string::npos)
      << compressed;
  EXPECT_NE(compressed.find("\"use_color\": true"), std::string::npos) << compressed;
  const double frames = jsonNumber(compressed, "frames");
  EXPECT_EQ(frames, 60) << compressed;
  EXPECT_GE(jsonNumber(compressed, "tracked"), 0.9 * frames) << compressed;
  EXPECT_EQ(jsonNumber(compressed, "skipped"), 0) << compressed;
  const double raw_ate = jsonNumber(raw, "ate_rmse"), compressed_ate = jsonNumber(compressed, "ate_rmse");
  std::printf("ATE rmse: raw %.5f m, compressed %.5f m\n", raw_ate, compressed_ate);
  ASSERT_FALSE(std::isnan(compressed_ate)) << compressed;
  // compressedDepth of 16UC1 is lossless: the same depth, the same trajectory.
  EXPECT_NEAR(compressed_ate, raw_ate, 1e-3);
  EXPECT_LE(compressed_ate, 0.02);
  fs::remove_all(raw_out);
  fs::remove_all(compressed_out);
}

// simulate_bag compresses its chunks with lz4 unless told otherwise.
TEST(CompressedBag, SimulateBagWritesLz4ByDefault)
{
  const std::string bag = bagPath();
  ASSERT_FALSE(bag.empty());
  std::map<std::string, uintmax_t> sizes;
  std::map<std::string, size_t> messages;
  for (const std::string compression : {"", "none", "lz4", "bz2"})
  {
    const std::string path = bag + ".sim_" + (compression.empty() ? "default" : compression) + ".bag";
    const int status = runCommand(toolPath("simulate_bag") + " --output " + path + " --duration 0.5" +
                                      (compression.empty() ? "" : " --compression " + compression),
                                  path + ".log");
    ASSERT_EQ(status, 0) << readText(path + ".log");
    rosbag::Bag written(path, rosbag::bagmode::Read);
    messages[compression] = rosbag::View(written).size();
    sizes[compression] = fs::file_size(path);
    std::remove(path.c_str());
    std::remove((path + ".log").c_str());
  }
  std::printf("simulate_bag 0.5 s: default %ju, none %ju, lz4 %ju, bz2 %ju bytes\n", sizes[""], sizes["none"],
              sizes["lz4"], sizes["bz2"]);
  EXPECT_EQ(sizes[""], sizes["lz4"]);
  EXPECT_GT(messages["none"], 15u * 4);  // 15 frames of two images and two camera_info
  EXPECT_EQ(messages["lz4"], messages["none"]);
  EXPECT_EQ(messages["bz2"], messages["none"]);
  EXPECT_LT(sizes["lz4"], sizes["none"] * 0.9);  // 0.77 for the 30 s loop: the noise does not compress
  EXPECT_LT(sizes["bz2"], sizes["lz4"]);
  EXPECT_EQ(runCommand(toolPath("simulate_bag") + " --output " + bag + ".x.bag --compression zip", bag + ".x.log"), 2);
  std::remove((bag + ".x.log").c_str());
}

TEST(CompressedBag, ReplayLaunchMapsIt)
{
  ros::NodeHandle nh;
  std::mutex mutex;
  size_t odoms = 0;
  ros::Subscriber odom_sub = nh.subscribe<nav_msgs::Odometry>("/mapping/odom", 100, [&](const nav_msgs::OdometryConstPtr&) {
    std::lock_guard<std::mutex> lock(mutex);
    ++odoms;
  });
  // The decoder subscribes to the compressed topic once the chain subscribes to its raw images.
  ASSERT_TRUE(waitFor([] { return hasSubscriber("/camera/depth/image_raw/compressedDepth"); }, 60))
      << "kinect_mapping/DecompressImages did not subscribe to the played compressedDepth topic";
  ASSERT_TRUE(ros::service::waitForService("/player/pause_playback", 10000));
  std_srvs::SetBool resume;
  resume.request.data = false;
  ASSERT_TRUE(ros::service::call("/player/pause_playback", resume));
  const bool enough = waitFor([&] { std::lock_guard<std::mutex> lock(mutex); return odoms >= 40; }, 120);
  std::lock_guard<std::mutex> lock(mutex);
  EXPECT_TRUE(enough) << odoms << " odometry messages from 60 compressed frames";
}

int main(int argc, char** argv)
{
  if (argc == 3 && std::string(argv[1]) == "--prepare-bag") return prepareBag(argv[2]);
  ::testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "test_compressed_bag");
  ros::AsyncSpinner spinner(2);
  spinner.start();
  const int status = RUN_ALL_TESTS();
  const std::string bag = bagPath();
  if (!bag.empty())
    for (const std::string& path : {bag, rawBagOf(bag), groundTruthOf(bag), bag + ".simulate_bag.log"})
      std::remove(path.c_str());
  return status;
}
