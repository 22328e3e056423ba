// tum_to_bag and map_bag end to end on real frames (slambook2's ch5 sequence, one TUM RGB-D
// frame) through their command lines: the bag must hold what the TUM bags and openni2_launch
// publish, map_bag must map it, and bad datasets must fail with the file and line named and no
// bag left behind. The ch5 frames are also rewritten with OpenCV into the other formats (JPEG
// color, TIFF depth) and layouts (7-Scenes frames, stamps from 0) tum_to_bag reads.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <regex>
#include <set>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <pcl/io/pcd_io.h>
#include <ros/package.h>
#include <rosbag/bag.h>
#include <rosbag/view.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <tf2_msgs/TFMessage.h>

#include <kinect_mapping/image_io.h>
#include <kinect_mapping/trajectory.h>
#include <kinect_mapping/types.h>

#include "tum_datasets.h"

namespace fs = std::filesystem;
using namespace kinect_mapping;
using namespace kinect_mapping::test;

namespace
{
// What a converted bag holds, by topic.
struct BagContents
{
  std::map<std::string, std::vector<sensor_msgs::Image::ConstPtr>> images;
  std::map<std::string, std::vector<sensor_msgs::CameraInfo::ConstPtr>> infos;
  std::vector<geometry_msgs::TransformStamped> transforms;
  std::set<std::string> topics;
};

BagContents readBag(const fs::path& path)
{
  BagContents contents;
  rosbag::Bag bag(path.string(), rosbag::bagmode::Read);
  for (const rosbag::MessageInstance& message : rosbag::View(bag))
  {
    contents.topics.insert(message.getTopic());
    if (auto image = message.instantiate<sensor_msgs::Image>())
      contents.images[message.getTopic()].push_back(image);
    else if (auto info = message.instantiate<sensor_msgs::CameraInfo>())
      contents.infos[message.getTopic()].push_back(info);
    else if (auto tf = message.instantiate<tf2_msgs::TFMessage>())
      contents.transforms.insert(contents.transforms.end(), tf->transforms.begin(), tf->transforms.end());
  }
  return contents;
}

float depthAt(const sensor_msgs::Image& image, size_t pixel)
{
  return reinterpret_cast<const float*>(image.data.data())[pixel];
}

uint16_t rawAt(const sensor_msgs::Image& image, size_t pixel)
{
  return reinterpret_cast<const uint16_t*>(image.data.data())[pixel];
}

Isometry toIsometry(const geometry_msgs::Transform& transform)
{
  Isometry pose = Isometry::Identity();
  pose.translation() = Eigen::Vector3d(transform.translation.x, transform.translation.y, transform.translation.z);
  pose.linear() = Eigen::Quaterniond(transform.rotation.w, transform.rotation.x, transform.rotation.y,
                                     transform.rotation.z)
                      .toRotationMatrix();
  return pose;
}

// A number of map_bag's summary.json (one key per line); NaN when it is missing.
double jsonNumber(const std::string& json, const std::string& key)
{
  std::smatch match;
  if (!std::regex_search(json, match, std::regex("\"" + key + "\": (-?[0-9.eE+-]+)"))) return std::nan("");
  return std::stod(match[1]);
}

class TumToBagTest : public ::testing::Test
{
protected:
  void SetUp() override
  {
    char pattern[] = "/tmp/test_tum_to_bag.XXXXXX";
    ASSERT_NE(::mkdtemp(pattern), nullptr);
    dir_ = pattern;
    for (const char* tool : {"tum_to_bag", "map_bag"})
      ASSERT_TRUE(fs::exists(toolPath(tool))) << toolPath(tool) << " is missing: build the tools first "
                                              << "(make tum_to_bag map_bag)";
  }

  void TearDown() override
  {
    // A failed test keeps its datasets, bags and outputs for a look.
    if (HasFailure())
      std::printf("outputs kept in %s\n", dir_.c_str());
    else
      fs::remove_all(dir_);
  }

  // Runs a tool; returns its exit status. Its output is printed and kept in output_.
  int run(const std::string& tool, const std::string& arguments)
  {
    const fs::path log = dir_ / (tool + ".log");
    const std::string command = toolPath(tool) + " " + arguments;
    const int code = runCommand(command, log);
    output_ = readText(log);
    std::printf("$ %s\n%s(exit status %d)\n", command.c_str(), output_.c_str(), code);
    return code;
  }

  // A tiny synthetic dataset of `frames` 4x2 frames (a comment line heads every list, so list
  // line k + 2 holds frame k) with ground truth, to be broken by the bad-input cases.
  fs::path writeSmallDataset(const std::string& name, int frames = 3)
  {
    const fs::path dataset = dir_ / name;
    fs::create_directories(dataset / "rgb");
    fs::create_directories(dataset / "depth");
    std::string rgb = "# timestamp filename\n", depth = "# timestamp filename\n",
                truth = "# timestamp tx ty tz qx qy qz qw\n";
    for (int k = 0; k < frames; ++k)
    {
      const std::string n = std::to_string(k + 1);
      writeImage((dataset / "rgb" / (n + ".png")).string(), Image8(4, 2, 3, 100));
      writeImage((dataset / "depth" / (n + ".png")).string(), Image16(4, 2, 1, 5000));
      rgb += std::to_string(10 + k) + ".000 rgb/" + n + ".png\n";
      depth += std::to_string(10 + k) + ".001 depth/" + n + ".png\n";
      truth += std::to_string(10 + k) + ".001 0 0 " + std::to_string(0.01 * k) + " 0 0 0 1\n";
    }
    writeText(dataset / "rgb.txt", rgb);
    writeText(dataset / "depth.txt", depth);
    writeText(dataset / "groundtruth.txt", truth);
    return dataset;
  }

  // The conversion must fail with status 1, naming each of `expected` in its message, and leave
  // neither the bag nor its temporary file.
  void expectFailure(const fs::path& dataset, const std::vector<std::string>& expected,
                     const std::string& extra_arguments = "")
  {
    SCOPED_TRACE(dataset.filename().string());
    const fs::path bag = dir_ / (dataset.filename().string() + ".bag");
    EXPECT_EQ(run("tum_to_bag", "--dataset " + dataset.string() + " --output " + bag.string() + extra_arguments), 1);
    for (const std::string& text : expected)
      EXPECT_NE(output_.find(text), std::string::npos) << "the message should name '" << text << "'";
    EXPECT_FALSE(fs::exists(bag)) << "a failed conversion left " << bag;
    EXPECT_FALSE(fs::exists(bag.string() + ".tmp")) << "a failed conversion left its temporary file";
  }

  // Maps `bag` as the ch5 test does (config/handheld.yaml, fbr_icp); returns summary.json.
  std::string mapCh5Bag(const fs::path& bag, const fs::path& out)
  {
    const std::string config = ros::package::getPath("kinect_mapping") + "/config/handheld.yaml";
    EXPECT_EQ(run("map_bag", "--bag " + bag.string() + " --output " + out.string() + " --config " + config +
                                 " --method fbr_icp"),
              0);
    return readText(out / "summary.json");
  }

  fs::path dir_;
  std::string output_;
};

fs::path ch5Source() { return dataPath("slambook2/ch5_rgbd"); }

cv::Mat readCv(const fs::path& path, int flags)
{
  const cv::Mat image = cv::imread(path.string(), flags);
  if (image.empty()) throw std::runtime_error(path.string() + ": cannot read");
  return image;
}

void writeCv(const fs::path& path, const cv::Mat& image)
{
  if (!cv::imwrite(path.string(), image)) throw std::runtime_error(path.string() + ": cannot write");
}

// Replaces every `from` in a text file by `to`.
void replaceInFile(const fs::path& path, const std::string& from, const std::string& to)
{
  std::string text = readText(path);
  for (size_t at = text.find(from); at != std::string::npos; at = text.find(from, at + to.size()))
    text.replace(at, from.size(), to);
  writeText(path, text);
}

// The five ch5 ground-truth poses must be on /tf, at `stamps`.
void expectCh5GroundTruth(const BagContents& contents, const std::vector<double>& stamps)
{
  const Trajectory truth = ch5Poses();
  ASSERT_EQ(contents.transforms.size(), 5u);
  for (int k = 0; k < kCh5Frames; ++k)
  {
    const geometry_msgs::TransformStamped& transform = contents.transforms[k];
    EXPECT_EQ(transform.header.frame_id, "world");
    EXPECT_EQ(transform.child_frame_id, "camera_groundtruth");
    EXPECT_NEAR(transform.header.stamp.toSec(), stamps[k], 1e-6) << "pose " << k;
    EXPECT_TRUE(toIsometry(transform.transform).isApprox(truth[k].pose, 1e-5)) << "pose " << k;
  }
}

TEST_F(TumToBagTest, ConvertsOneTumFrameAndMapsIt)
{
  const fs::path dataset = dir_ / "tum_single", bag = dir_ / "tum_single.bag", out = dir_ / "out";
  writeTumSingleDataset(dataset);
  ASSERT_EQ(run("tum_to_bag", "--dataset " + dataset.string() + " --output " + bag.string()), 0);
  ASSERT_TRUE(fs::exists(bag));
  EXPECT_FALSE(fs::exists(bag.string() + ".tmp"));

  const BagContents contents = readBag(bag);
  // No groundtruth.txt: no /tf.
  EXPECT_EQ(contents.topics, (std::set<std::string>{"/camera/depth/image", "/camera/depth/camera_info",
                                                    "/camera/rgb/image_color", "/camera/rgb/camera_info"}));
  ASSERT_EQ(contents.images.at("/camera/depth/image").size(), 1u);
  ASSERT_EQ(contents.images.at("/camera/rgb/image_color").size(), 1u);
  const sensor_msgs::Image& depth = *contents.images.at("/camera/depth/image")[0];
  const sensor_msgs::Image& color = *contents.images.at("/camera/rgb/image_color")[0];
  EXPECT_EQ(depth.encoding, "32FC1");
  EXPECT_EQ(color.encoding, "rgb8");
  EXPECT_EQ(depth.width, 640u);
  EXPECT_EQ(depth.height, 480u);
  EXPECT_EQ(depth.header.frame_id, "camera_rgb_optical_frame");
  // The pair carries the depth image's stamp (the color image is 15 ms later in rgb.txt).
  EXPECT_NEAR(depth.header.stamp.toSec(), 1305031102.160407, 1e-6);
  EXPECT_EQ(color.header.stamp, depth.header.stamp);
  for (const char* topic : {"/camera/depth/camera_info", "/camera/rgb/camera_info"})
  {
    ASSERT_EQ(contents.infos.at(topic).size(), 1u) << topic;
    const sensor_msgs::CameraInfo& info = *contents.infos.at(topic)[0];
    // TUM freiburg1 intrinsics by default.
    EXPECT_EQ(info.K[0], 517.3);
    EXPECT_EQ(info.K[4], 516.5);
    EXPECT_EQ(info.K[2], 318.6);
    EXPECT_EQ(info.K[5], 255.3);
    EXPECT_EQ(info.width, 640u);
    EXPECT_EQ(info.header.stamp, depth.header.stamp);
  }

  // Depth factor 5000; 0 is no reading.
  const Image16 raw = readDepthImage(kinect_mapping::test::dataPath("tum_single/TUM_depth.png"));
  size_t valid = 0, mismatched = 0;
  for (size_t i = 0; i < raw.data.size(); ++i)
  {
    const float metres = depthAt(depth, i);
    if (raw.data[i] == 0)
      mismatched += !std::isnan(metres);
    else
    {
      ++valid;
      mismatched += std::abs(metres - raw.data[i] / 5000.0f) > 1e-6f;
    }
  }
  EXPECT_EQ(mismatched, 0u);
  EXPECT_GT(valid, 100000u);

  ASSERT_EQ(run("map_bag", "--bag " + bag.string() + " --output " + out.string()), 0);
  const std::string summary = readText(out / "summary.json");
  EXPECT_EQ(jsonNumber(summary, "frames"), 1) << summary;
  EXPECT_EQ(jsonNumber(summary, "tracked"), 1) << summary;
  const Trajectory trajectory = readTumTrajectory((out / "trajectory.txt").string());
  ASSERT_EQ(trajectory.size(), 1u);
  EXPECT_NEAR(trajectory[0].timestamp, 1305031102.160407, 1e-5);
  // The map frame is the base's first pose; the bag has no /tf_static, so the mount is the
  // default one: camera_link = base_link, camera_rgb_optical_frame 4.5 cm to its right, rotated
  // z forward, x right, y down.
  Isometry mount = Isometry::Identity();
  mount.linear() << 0, 0, 1, -1, 0, 0, 0, -1, 0;
  mount.translation() = Eigen::Vector3d(0, -0.045, 0);
  EXPECT_TRUE(trajectory[0].pose.isApprox(mount, 1e-6)) << trajectory[0].pose.matrix();
  pcl::PointCloud<Point> map;
  ASSERT_EQ(pcl::io::loadPCDFile((out / "map.pcd").string(), map), 0);
  EXPECT_GT(map.size(), 10000u);
  // Without --use-color every point is white.
  size_t colored = 0;
  for (const Point& point : map.points) colored += point.r != 255 || point.g != 255 || point.b != 255;
  EXPECT_EQ(colored, 0u);

  // The same frame in millimetres on openni2_launch's raw topic, which map_bag prefers.
  const fs::path raw_bag = dir_ / "tum_single_mm.bag", raw_out = dir_ / "out_mm";
  ASSERT_EQ(run("tum_to_bag", "--dataset " + dataset.string() + " --output " + raw_bag.string() +
                                  " --depth-encoding 16UC1"),
            0);
  const BagContents raw_contents = readBag(raw_bag);
  ASSERT_EQ(raw_contents.images.count("/camera/depth/image_raw"), 1u);
  const sensor_msgs::Image& millimetres = *raw_contents.images.at("/camera/depth/image_raw")[0];
  EXPECT_EQ(millimetres.encoding, "16UC1");
  mismatched = 0;
  for (size_t i = 0; i < raw.data.size(); ++i)
    mismatched += rawAt(millimetres, i) != (raw.data[i] == 0 ? 0 : std::lround(raw.data[i] / 5.0));
  EXPECT_EQ(mismatched, 0u);
  ASSERT_EQ(run("map_bag", "--bag " + raw_bag.string() + " --output " + raw_out.string()), 0);
  const std::string raw_summary = readText(raw_out / "summary.json");
  EXPECT_NE(raw_summary.find("\"depth_topic\": \"/camera/depth/image_raw\""), std::string::npos) << raw_summary;
  // Whole millimetres move a few points across voxel borders.
  EXPECT_NEAR(jsonNumber(raw_summary, "map_points"), jsonNumber(summary, "map_points"),
              0.005 * jsonNumber(summary, "map_points"));
}

TEST_F(TumToBagTest, InvalidReadingsPgmDepthAndCameraFile)
{
  // 0 and 65535 are no reading; a PGM depth list; intrinsics from a file, one flag overriding it.
  const fs::path dataset = dir_ / "synthetic";
  fs::create_directories(dataset);
  Image16 depth(4, 1, 1, 0);
  depth.data = {0, 65535, 5000, 1234};
  writeImage((dataset / "d.pgm").string(), depth);
  writeImage((dataset / "c.png").string(), Image8(4, 1, 3, 7));
  writeText(dataset / "rgb.txt", "5.0 c.png\n");
  writeText(dataset / "depth.txt", "5.0 d.pgm\n");
  writeText(dataset / "camera.yaml", "# test camera\nfx: 400\nfy: 401\ncx: 2.0\ncy: 0.5\ndepth_scale: 1000\n"
                                      "width: 4\nheight: 1\n");
  const std::string common = "--dataset " + dataset.string() + " --camera-file " + (dataset / "camera.yaml").string();

  const fs::path metres_bag = dir_ / "metres.bag";
  ASSERT_EQ(run("tum_to_bag", common + " --output " + metres_bag.string() + " --fy 402"), 0);
  const BagContents metres = readBag(metres_bag);
  const sensor_msgs::Image& image = *metres.images.at("/camera/depth/image").at(0);
  EXPECT_TRUE(std::isnan(depthAt(image, 0)));
  EXPECT_TRUE(std::isnan(depthAt(image, 1)));
  EXPECT_FLOAT_EQ(depthAt(image, 2), 5.0f);
  EXPECT_FLOAT_EQ(depthAt(image, 3), 1.234f);
  const sensor_msgs::CameraInfo& info = *metres.infos.at("/camera/depth/camera_info").at(0);
  EXPECT_EQ(info.K[0], 400.0);
  EXPECT_EQ(info.K[4], 402.0);
  EXPECT_EQ(info.K[2], 2.0);
  EXPECT_EQ(info.K[5], 0.5);

  const fs::path millimetres_bag = dir_ / "millimetres.bag";
  ASSERT_EQ(run("tum_to_bag", common + " --output " + millimetres_bag.string() + " --depth-encoding 16UC1"), 0);
  const BagContents millimetres = readBag(millimetres_bag);
  const sensor_msgs::Image& raw = *millimetres.images.at("/camera/depth/image_raw").at(0);
  EXPECT_EQ(rawAt(raw, 0), 0);
  EXPECT_EQ(rawAt(raw, 1), 0);
  EXPECT_EQ(rawAt(raw, 2), 5000);
  EXPECT_EQ(rawAt(raw, 3), 1234);
}

// slambook2's ch5 sequence (five frames 0.2-0.7 m and up to 25 deg apart, approximate poses),
// mapped by map_bag with config/handheld.yaml (see there for why it differs from the
// default configuration).
TEST_F(TumToBagTest, ConvertsAndMapsSlambookSequence)
{
  const fs::path dataset = dir_ / "ch5", bag = dir_ / "ch5.bag", out = dir_ / "out";
  writeCh5Dataset(dataset);
  ASSERT_EQ(run("tum_to_bag", "--dataset " + dataset.string() + " --output " + bag.string() + " " +
                                  kCh5ConvertArguments),
            0);
  const BagContents contents = readBag(bag);
  EXPECT_EQ(contents.topics,
            (std::set<std::string>{"/camera/depth/image", "/camera/depth/camera_info", "/camera/rgb/image_color",
                                   "/camera/rgb/camera_info", "/tf"}));
  const Trajectory truth = ch5Poses();
  ASSERT_EQ(contents.images.at("/camera/depth/image").size(), 5u);
  ASSERT_EQ(contents.images.at("/camera/rgb/image_color").size(), 5u);
  ASSERT_EQ(contents.infos.at("/camera/depth/camera_info").size(), 5u);
  ASSERT_EQ(contents.infos.at("/camera/rgb/camera_info").size(), 5u);
  ASSERT_EQ(contents.transforms.size(), 5u);
  for (int k = 0; k < kCh5Frames; ++k)
  {
    SCOPED_TRACE("frame " + std::to_string(k + 1));
    const sensor_msgs::Image& depth = *contents.images.at("/camera/depth/image")[k];
    EXPECT_NEAR(depth.header.stamp.toSec(), truth[k].timestamp, 1e-6);
    EXPECT_EQ(contents.images.at("/camera/rgb/image_color")[k]->header.stamp, depth.header.stamp);
    const sensor_msgs::CameraInfo& info = *contents.infos.at("/camera/rgb/camera_info")[k];
    EXPECT_EQ(info.K[0], 518.0);
    EXPECT_EQ(info.K[4], 519.0);
    EXPECT_EQ(info.K[2], 325.5);
    EXPECT_EQ(info.K[5], 253.5);
    const geometry_msgs::TransformStamped& transform = contents.transforms[k];
    EXPECT_EQ(transform.header.frame_id, "world");
    EXPECT_EQ(transform.child_frame_id, "camera_groundtruth");
    EXPECT_NEAR(transform.header.stamp.toSec(), truth[k].timestamp, 1e-6);
    EXPECT_TRUE(toIsometry(transform.transform).isApprox(truth[k].pose, 1e-6));
  }
  // Depth scale 1000: millimetres.
  const Image16 raw = readDepthImage(kinect_mapping::test::dataPath("slambook2/ch5_rgbd/depth/3.pgm"));
  const sensor_msgs::Image& depth = *contents.images.at("/camera/depth/image")[2];
  size_t mismatched = 0;
  for (size_t i = 0; i < raw.data.size(); ++i)
  {
    const float metres = depthAt(depth, i);
    const bool invalid = raw.data[i] == 0 || raw.data[i] == 65535;
    mismatched += invalid ? !std::isnan(metres) : std::abs(metres - raw.data[i] / 1000.0f) > 1e-6f;
  }
  EXPECT_EQ(mismatched, 0u);

  // The defaults lose track on steps this large; map_bag says so and what helps.
  const fs::path defaults_out = dir_ / "out_defaults";
  EXPECT_EQ(run("map_bag", "--bag " + bag.string() + " --output " + defaults_out.string()), 3);
  EXPECT_NE(output_.find("of 5 frames tracked"), std::string::npos);
  EXPECT_NE(output_.find("--method fbr_icp"), std::string::npos);
  EXPECT_NE(output_.find("--config $(rospack find kinect_mapping)/config/handheld.yaml"), std::string::npos);
  EXPECT_TRUE(fs::exists(defaults_out / "map.pcd"));

  const std::string config = ros::package::getPath("kinect_mapping") + "/config/handheld.yaml";
  ASSERT_EQ(run("map_bag", "--bag " + bag.string() + " --output " + out.string() + " --config " + config +
                               " --use-color"),
            0);
  for (const char* name : {"map.pcd", "trajectory.txt", "stats.csv", "summary.json"})
    EXPECT_TRUE(fs::exists(out / name)) << name;
  const std::string summary = readText(out / "summary.json");
  EXPECT_EQ(jsonNumber(summary, "frames"), 5) << summary;
  EXPECT_EQ(jsonNumber(summary, "tracked"), 5) << summary;
  EXPECT_NE(summary.find("\"use_color\": true"), std::string::npos) << summary;
  pcl::PointCloud<Point> map;
  ASSERT_EQ(pcl::io::loadPCDFile((out / "map.pcd").string(), map), 0);
  EXPECT_GT(map.size(), 50000u);
  // --use-color: the points carry the room's colors, neither white nor black.
  std::set<uint32_t> colors;
  size_t white_or_black = 0;
  for (const Point& point : map.points)
  {
    colors.insert(point.rgba & 0xffffffu);
    white_or_black += (point.r == 255 && point.g == 255 && point.b == 255) || (point.r == 0 && point.g == 0 && point.b == 0);
  }
  EXPECT_GT(colors.size(), 100u);
  EXPECT_LT(white_or_black, map.size() / 10);

  // Both trajectories relative to the first frame: the map frame is the first camera frame.
  const Trajectory estimate = readTumTrajectory((out / "trajectory.txt").string());
  ASSERT_EQ(estimate.size(), 5u);
  const Isometry truth_first = truth[0].pose.inverse();
  for (int k = 1; k < kCh5Frames; ++k)
  {
    EXPECT_NEAR(estimate[k].timestamp, truth[k].timestamp, 1e-5);
    const Isometry expected = truth_first * truth[k].pose;
    const Isometry estimated = estimate[0].pose.inverse() * estimate[k].pose;
    const double translation = translationError(expected, estimated);
    const double rotation = rotationErrorDeg(expected, estimated);
    std::printf("ch5 frame %d: %.3f m, %.1f deg from frame 1; estimate off by %.3f m, %.2f deg\n", k + 1,
                expected.translation().norm(), rotationErrorDeg(Isometry::Identity(), expected), translation,
                rotation);
    EXPECT_LE(translation, 0.15) << "frame " << k + 1;
    EXPECT_LE(rotation, 5.0) << "frame " << k + 1;
  }
}

// The ch5 set with JPEG color, as many TUM-layout sets are distributed.
TEST_F(TumToBagTest, TumLayoutWithJpegColor)
{
  const fs::path dataset = dir_ / "ch5_jpeg", bag = dir_ / "ch5_jpeg.bag";
  writeCh5Dataset(dataset);
  for (int k = 1; k <= kCh5Frames; ++k)
  {
    const fs::path png = dataset / "rgb" / (std::to_string(k) + ".png");
    writeCv(fs::path(png).replace_extension(".jpg"), readCv(png, cv::IMREAD_COLOR));
    fs::remove(png);
  }
  replaceInFile(dataset / "rgb.txt", ".png", ".jpg");
  ASSERT_EQ(run("tum_to_bag", "--dataset " + dataset.string() + " --output " + bag.string() + " " +
                                  kCh5ConvertArguments),
            0);
  const BagContents contents = readBag(bag);
  ASSERT_EQ(contents.images.at("/camera/rgb/image_color").size(), 5u);
  // The JPEG's pixels in RGB order: close to the PNG they were made from, whose BGR OpenCV reads.
  const sensor_msgs::Image& color = *contents.images.at("/camera/rgb/image_color")[0];
  const cv::Mat png = readCv(ch5Source() / "color" / "1.png", cv::IMREAD_COLOR);
  ASSERT_EQ(color.width, static_cast<uint32_t>(png.cols));
  ASSERT_EQ(color.height, static_cast<uint32_t>(png.rows));
  double error = 0.0;
  for (int y = 0; y < png.rows; ++y)
    for (int x = 0; x < png.cols; ++x)
      for (int c = 0; c < 3; ++c)
        error += std::abs(color.data[(static_cast<size_t>(y) * png.cols + x) * 3 + c] - png.at<cv::Vec3b>(y, x)[2 - c]);
  EXPECT_LT(error / (png.total() * 3), 4.0);
  std::vector<double> stamps;
  for (int k = 0; k < kCh5Frames; ++k) stamps.push_back(ch5Stamp(k) + kCh5DepthDelay);
  expectCh5GroundTruth(contents, stamps);

  const std::string summary = mapCh5Bag(bag, dir_ / "out_jpeg");
  EXPECT_EQ(jsonNumber(summary, "frames"), 5) << summary;
  EXPECT_EQ(jsonNumber(summary, "tracked"), 5) << summary;
}

// The ch5 depth as 16-bit TIFF: the bag's depth is the PGM's, value for value.
TEST_F(TumToBagTest, TumLayoutWithTiffDepth)
{
  const fs::path dataset = dir_ / "ch5_tiff", bag = dir_ / "ch5_tiff.bag";
  writeCh5Dataset(dataset);
  for (int k = 1; k <= kCh5Frames; ++k)
  {
    const fs::path pgm = dataset / "depth" / (std::to_string(k) + ".pgm");
    writeCv(fs::path(pgm).replace_extension(".tif"), readCv(pgm, cv::IMREAD_ANYDEPTH));
    fs::remove(pgm);
  }
  replaceInFile(dataset / "depth.txt", ".pgm", ".tif");
  ASSERT_EQ(run("tum_to_bag", "--dataset " + dataset.string() + " --output " + bag.string() + " " +
                                  kCh5ConvertArguments + " --depth-encoding 16UC1"),
            0);
  const BagContents contents = readBag(bag);
  ASSERT_EQ(contents.images.at("/camera/depth/image_raw").size(), 5u);
  const cv::Mat pgm = readCv(ch5Source() / "depth" / "3.pgm", cv::IMREAD_ANYDEPTH);
  ASSERT_EQ(pgm.type(), CV_16UC1);
  const sensor_msgs::Image& depth = *contents.images.at("/camera/depth/image_raw")[2];
  size_t mismatched = 0, valid = 0;
  for (int i = 0; i < static_cast<int>(pgm.total()); ++i)
  {
    const uint16_t raw = pgm.at<uint16_t>(i / pgm.cols, i % pgm.cols);
    mismatched += rawAt(depth, i) != (raw == 65535 ? 0 : raw);
    valid += raw != 0 && raw != 65535;
  }
  EXPECT_EQ(mismatched, 0u);
  EXPECT_GT(valid, pgm.total() / 2);
  EXPECT_EQ(contents.transforms.size(), 5u);

  const std::string summary = mapCh5Bag(bag, dir_ / "out_tiff");
  EXPECT_EQ(jsonNumber(summary, "tracked"), 5) << summary;
}

// 7-Scenes / 3DMatch: frame-NNNNNN.{color.png,depth.png,pose.txt} in a sequence folder and
// camera-intrinsics.txt beside it (3DMatch's place), no stamps. Found without --layout; depth in
// millimetres with 65535 as no reading, the default depth scale of the layout; frames at 30 Hz.
TEST_F(TumToBagTest, SevenScenesFramesLayout)
{
  const fs::path scene = dir_ / "7-scenes-ch5", sequence = scene / "seq-01", bag = dir_ / "frames.bag";
  fs::create_directories(sequence);
  writeText(scene / "camera-intrinsics.txt", "518 0 325.5\n0 519 253.5\n0 0 1\n");
  const Trajectory truth = ch5Poses();
  size_t holes = 0;
  for (int k = 0; k < kCh5Frames; ++k)
  {
    char name[32];
    std::snprintf(name, sizeof(name), "frame-%06d", k);
    const std::string n = std::to_string(k + 1);
    fs::copy_file(ch5Source() / "color" / (n + ".png"), sequence / (std::string(name) + ".color.png"));
    cv::Mat depth = readCv(ch5Source() / "depth" / (n + ".pgm"), cv::IMREAD_ANYDEPTH);
    holes += cv::countNonZero(depth == 0);
    depth.setTo(65535, depth == 0);
    writeCv(sequence / (std::string(name) + ".depth.png"), depth);
    std::string pose;
    char number[32];
    for (int row = 0; row < 4; ++row)
    {
      for (int column = 0; column < 4; ++column)
      {
        std::snprintf(number, sizeof(number), "%.9e\t", truth[k].pose.matrix()(row, column));
        pose += number;
      }
      pose += "\n";
    }
    writeText(sequence / (std::string(name) + ".pose.txt"), pose);
  }
  ASSERT_GT(holes, 0u);
  ASSERT_EQ(run("tum_to_bag", "--dataset " + sequence.string() + " --output " + bag.string()), 0);
  const BagContents contents = readBag(bag);
  ASSERT_EQ(contents.images.at("/camera/depth/image").size(), 5u);
  ASSERT_EQ(contents.images.at("/camera/rgb/image_color").size(), 5u);
  std::vector<double> stamps;
  for (int k = 0; k < kCh5Frames; ++k)
  {
    stamps.push_back(1.0 + k / 30.0);
    const sensor_msgs::Image& depth = *contents.images.at("/camera/depth/image")[k];
    EXPECT_NEAR(depth.header.stamp.toSec(), stamps[k], 1e-6);
    EXPECT_EQ(contents.images.at("/camera/rgb/image_color")[k]->header.stamp, depth.header.stamp);
    const sensor_msgs::CameraInfo& info = *contents.infos.at("/camera/rgb/camera_info")[k];
    EXPECT_EQ(info.K[0], 518.0);
    EXPECT_EQ(info.K[4], 519.0);
    EXPECT_EQ(info.K[2], 325.5);
    EXPECT_EQ(info.K[5], 253.5);
  }
  // Millimetres, and 65535 is no reading.
  const cv::Mat pgm = readCv(ch5Source() / "depth" / "1.pgm", cv::IMREAD_ANYDEPTH);
  const sensor_msgs::Image& depth = *contents.images.at("/camera/depth/image")[0];
  size_t mismatched = 0;
  for (int i = 0; i < static_cast<int>(pgm.total()); ++i)
  {
    const uint16_t raw = pgm.at<uint16_t>(i / pgm.cols, i % pgm.cols);
    const float metres = depthAt(depth, i);
    mismatched += raw == 0 ? !std::isnan(metres) : std::abs(metres - raw / 1000.0f) > 1e-6f;
  }
  EXPECT_EQ(mismatched, 0u);
  expectCh5GroundTruth(contents, stamps);

  const std::string summary = mapCh5Bag(bag, dir_ / "out_frames");
  EXPECT_EQ(jsonNumber(summary, "frames"), 5) << summary;
  EXPECT_EQ(jsonNumber(summary, "tracked"), 5) << summary;
}

// The frames layout without camera-intrinsics.txt nor pose files, at another rate, and its bad
// inputs.
TEST_F(TumToBagTest, FramesLayoutDefaultsAndBadInput)
{
  const fs::path dataset = dir_ / "frames";
  fs::create_directories(dataset);
  for (const char* number : {"000000", "000001", "000003"})
  {
    writeImage((dataset / ("frame-" + std::string(number) + ".color.jpg")).string(), Image8(4, 2, 3, 100));
    writeImage((dataset / ("frame-" + std::string(number) + ".depth.png")).string(), Image16(4, 2, 1, 2000));
  }
  // Not frames.bag: expectFailure checks that name is never written.
  const fs::path bag = dir_ / "frames_ok.bag";
  ASSERT_EQ(run("tum_to_bag", "--dataset " + dataset.string() + " --output " + bag.string() +
                                  " --layout frames --rate 10 --fx 600"),
            0);
  EXPECT_NE(output_.find("no camera-intrinsics.txt in " + dataset.string()), std::string::npos);
  EXPECT_NE(output_.find("7-Scenes' intrinsics"), std::string::npos);
  const BagContents contents = readBag(bag);
  EXPECT_EQ(contents.topics.count("/tf"), 0u);
  const auto& images = contents.images.at("/camera/depth/image");
  ASSERT_EQ(images.size(), 3u);
  // Frame numbers set the stamps: frame 3 is 0.3 s after frame 0 at 10 Hz.
  EXPECT_NEAR(images[0]->header.stamp.toSec(), 1.0, 1e-9);
  EXPECT_NEAR(images[1]->header.stamp.toSec(), 1.1, 1e-9);
  EXPECT_NEAR(images[2]->header.stamp.toSec(), 1.3, 1e-9);
  EXPECT_FLOAT_EQ(depthAt(*images[0], 0), 2.0f);
  const sensor_msgs::CameraInfo& info = *contents.infos.at("/camera/depth/camera_info").at(0);
  EXPECT_EQ(info.K[0], 600.0);
  EXPECT_EQ(info.K[4], 585.0);
  EXPECT_EQ(info.K[2], 320.0);
  EXPECT_EQ(info.K[5], 240.0);

  writeText(dataset / "frame-000001.pose.txt", "1 0 0 0\n0 1 0 0\n0 0 1\n");
  expectFailure(dataset, {(dataset / "frame-000001.pose.txt").string(), "4x4", "found 11"});
  writeText(dataset / "frame-000001.pose.txt", "2 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 1\n");
  expectFailure(dataset, {(dataset / "frame-000001.pose.txt").string(), "not a rigid transform"});
  fs::remove(dataset / "frame-000001.pose.txt");
  writeText(dataset / "camera-intrinsics.txt", "585 0 320\n0 585 240\n");
  expectFailure(dataset, {(dataset / "camera-intrinsics.txt").string(), "3x3"});
  fs::remove(dataset / "camera-intrinsics.txt");
  fs::remove(dataset / "frame-000003.color.jpg");
  expectFailure(dataset, {(dataset / "frame-000003.depth.png").string(), "frame-000003.color.png"});
  writeText(dataset / "frame-000003.color.jpg", "not a JPEG");
  expectFailure(dataset, {(dataset / "frame-000003.color.jpg").string(), "not an image file"});

  // Neither layout, a directory that does not exist, flags of the other layout.
  const fs::path empty = dir_ / "empty";
  fs::create_directories(empty);
  expectFailure(empty, {empty.string(), "neither a TUM layout", "--layout"});
  expectFailure(dir_ / "missing", {(dir_ / "missing").string(), "No such file"});
  const fs::path tum = writeSmallDataset("tum_rate");
  EXPECT_EQ(run("tum_to_bag", "--dataset " + tum.string() + " --output " + (dir_ / "x.bag").string() + " --rate 10"), 2);
  EXPECT_NE(output_.find("--rate applies to the frames layout"), std::string::npos);
  EXPECT_EQ(run("tum_to_bag", "--dataset " + dataset.string() + " --output " + (dir_ / "x.bag").string() +
                                  " --groundtruth " + (tum / "groundtruth.txt").string()),
            2);
  EXPECT_EQ(run("tum_to_bag", "--dataset " + dataset.string() + " --output x.bag --layout 7scenes"), 2);
  EXPECT_FALSE(fs::exists(dir_ / "x.bag"));
}

// Stamps from 0 (as simulators and some converters write them): shifted by a whole second, images
// and ground truth alike, and said once.
TEST_F(TumToBagTest, StampsFromZeroAreShifted)
{
  const fs::path dataset = dir_ / "ch5_zero", bag = dir_ / "ch5_zero.bag";
  writeCh5Dataset(dataset);
  // ch5's stamps are 100K.xxxxxx: dropping the "100" that starts a line makes them K.xxxxxx.
  for (const char* list : {"rgb.txt", "depth.txt", "groundtruth.txt"})
    replaceInFile(dataset / list, "\n100", "\n");
  ASSERT_NE(readText(dataset / "rgb.txt").find("\n0.000000 rgb/1.png\n"), std::string::npos);
  ASSERT_EQ(run("tum_to_bag", "--dataset " + dataset.string() + " --output " + bag.string() + " " +
                                  kCh5ConvertArguments),
            0);
  EXPECT_NE(output_.find("the stamps start at 0.000000 s"), std::string::npos);
  EXPECT_NE(output_.find("shifted by +1 s"), std::string::npos);
  const BagContents contents = readBag(bag);
  ASSERT_EQ(contents.images.at("/camera/depth/image").size(), 5u);
  std::vector<double> stamps;
  for (int k = 0; k < kCh5Frames; ++k)
  {
    stamps.push_back(1.0 + k + kCh5DepthDelay);
    EXPECT_NEAR(contents.images.at("/camera/depth/image")[k]->header.stamp.toSec(), stamps[k], 1e-6);
  }
  expectCh5GroundTruth(contents, stamps);

  const std::string summary = mapCh5Bag(bag, dir_ / "out_zero");
  EXPECT_EQ(jsonNumber(summary, "tracked"), 5) << summary;
  const Trajectory estimate = readTumTrajectory((dir_ / "out_zero" / "trajectory.txt").string());
  ASSERT_EQ(estimate.size(), 5u);
  EXPECT_NEAR(estimate[0].timestamp, 1.005, 1e-6);
}

// ch5's depth is in millimetres (median 2.9 m). Read as TUM's unit (the default 5000) it is a scene a
// fifth of its size, which the odometry tracks with a trajectory as far off; read as metres it is
// beyond any depth camera. Both are refused with the scale that fits named; --force converts, and
// map_bag then loses track and says so with its own exit status.
TEST_F(TumToBagTest, RefusesADepthScaleThatDoesNotFitTheImages)
{
  const fs::path dataset = dir_ / "ch5";
  writeCh5Dataset(dataset);
  const std::string intrinsics = " --fx 518 --fy 519 --cx 325.5 --cy 253.5";
  expectFailure(dataset, {"median depth 0.", "the default --depth-scale 5000", "--depth-scale 1000 (millimetres)",
                          "median 2.", "--force"},
                intrinsics);
  expectFailure(dataset, {"median depth 2", "with --depth-scale 1:", "outside a depth camera's 0.3-10 m",
                          "this looks like --depth-scale 1000 (millimetres)", "--force"},
                intrinsics + " --depth-scale 1");
  // A scale given explicitly is taken when the median is one a depth camera can measure.
  const fs::path explicit_bag = dir_ / "explicit.bag";
  EXPECT_EQ(run("tum_to_bag", "--dataset " + dataset.string() + " --output " + explicit_bag.string() + intrinsics +
                                  " --depth-scale 5000"),
            0);

  const fs::path bag = dir_ / "metres.bag", out = dir_ / "out";
  ASSERT_EQ(run("tum_to_bag", "--dataset " + dataset.string() + " --output " + bag.string() + intrinsics +
                                  " --depth-scale 1 --force"),
            0);
  ASSERT_TRUE(fs::exists(bag));
  const std::string config = ros::package::getPath("kinect_mapping") + "/config/handheld.yaml";
  EXPECT_EQ(run("map_bag", "--bag " + bag.string() + " --output " + out.string() + " --config " + config), 3);
  EXPECT_NE(output_.find("only 0 of 5 frames tracked"), std::string::npos);
  EXPECT_NE(output_.find("depth scale"), std::string::npos);
  // The outputs are written all the same.
  for (const char* name : {"map.pcd", "trajectory.txt", "stats.csv", "summary.json"})
    EXPECT_TRUE(fs::exists(out / name)) << name;
  EXPECT_EQ(jsonNumber(readText(out / "summary.json"), "tracked"), 0);
}

TEST_F(TumToBagTest, BadDatasetsFailNamingFileAndLine)
{
  {
    const fs::path dataset = writeSmallDataset("missing_list");
    fs::remove(dataset / "rgb.txt");
    expectFailure(dataset, {(dataset / "rgb.txt").string(), "cannot open"});
  }
  {
    const fs::path dataset = writeSmallDataset("missing_image");
    fs::remove(dataset / "depth" / "2.png");
    expectFailure(dataset, {(dataset / "depth.txt").string() + ":3", "depth/2.png"});
  }
  {
    const fs::path dataset = writeSmallDataset("unreadable_png");
    writeText(dataset / "rgb" / "2.png", "this is not a PNG\n");
    expectFailure(dataset, {(dataset / "rgb.txt").string() + ":3", "rgb/2.png", "not an image file"});
  }
  {
    const fs::path dataset = writeSmallDataset("truncated_png");
    const std::string png = readText(dataset / "depth" / "3.png");
    writeText(dataset / "depth" / "3.png", png.substr(0, png.size() / 2));
    expectFailure(dataset, {(dataset / "depth.txt").string() + ":4", "depth/3.png"});
  }
  {
    const fs::path dataset = writeSmallDataset("color_depth_size");
    writeImage((dataset / "depth" / "2.png").string(), Image16(8, 4, 1, 5000));
    expectFailure(dataset, {(dataset / "depth.txt").string() + ":3", "8x4", "4x2"});
  }
  {
    const fs::path dataset = writeSmallDataset("frame_size_changes");
    writeImage((dataset / "depth" / "3.png").string(), Image16(8, 4, 1, 5000));
    writeImage((dataset / "rgb" / "3.png").string(), Image8(8, 4, 3, 100));
    expectFailure(dataset, {(dataset / "depth.txt").string() + ":4", "8x4", "earlier frames are 4x2"});
  }
  {
    const fs::path dataset = writeSmallDataset("camera_file_size");
    writeText(dataset / "camera.yaml", "fx: 500\nwidth: 640\nheight: 480\n");
    expectFailure(dataset, {(dataset / "camera.yaml").string(), "640x480", "4x2"},
                  " --camera-file " + (dataset / "camera.yaml").string());
  }
  {
    const fs::path dataset = writeSmallDataset("depth_out_of_order");
    writeText(dataset / "depth.txt", "# timestamp filename\n10.001 depth/1.png\n12.001 depth/3.png\n"
                                     "11.001 depth/2.png\n");
    expectFailure(dataset, {(dataset / "depth.txt").string() + ":4", "out of order"});
  }
  {
    const fs::path dataset = writeSmallDataset("rgb_bad_line");
    writeText(dataset / "rgb.txt", "# timestamp filename\n10.000 rgb/1.png\n11.000\n12.000 rgb/3.png\n");
    expectFailure(dataset, {(dataset / "rgb.txt").string() + ":3", "expected 'timestamp filename'"});
  }
  {
    const fs::path dataset = writeSmallDataset("rgb_bad_stamp");
    writeText(dataset / "rgb.txt", "# timestamp filename\n10.000 rgb/1.png\n\n1x.000 rgb/2.png\n");
    expectFailure(dataset, {(dataset / "rgb.txt").string() + ":4", "'1x.000'"});
  }
  {
    const fs::path dataset = writeSmallDataset("groundtruth_out_of_order");
    writeText(dataset / "groundtruth.txt", "# timestamp tx ty tz qx qy qz qw\n10.0 0 0 0 0 0 0 1\n\n"
                                           "# a comment\n11.0 0 0 0 0 0 0 1\n10.5 0 0 0 0 0 0 1\n");
    expectFailure(dataset, {(dataset / "groundtruth.txt").string() + ":6", "out of order", "line 5"});
  }
  {
    const fs::path dataset = writeSmallDataset("groundtruth_bad_line");
    writeText(dataset / "groundtruth.txt", "10.0 0 0 0 0 0 0 1\n11.0 0 0 0 0 0 1\n");
    expectFailure(dataset, {(dataset / "groundtruth.txt").string() + ":2", "expected 8 values"});
  }
  {
    // Color and depth 0.5 s apart: nothing to pair.
    const fs::path dataset = writeSmallDataset("no_pairs", 1);
    writeText(dataset / "rgb.txt", "10.5 rgb/1.png\n");
    expectFailure(dataset, {dataset.string(), "no depth image has a color image"});
  }
  {
    const fs::path dataset = writeSmallDataset("depth_8_bit");
    writeImage((dataset / "depth" / "1.png").string(), Image8(4, 2, 1, 50));
    expectFailure(dataset, {(dataset / "depth.txt").string() + ":2", "depth/1.png"});
  }

  // An output directory that does not exist.
  const fs::path dataset = writeSmallDataset("good");
  EXPECT_EQ(run("tum_to_bag", "--dataset " + dataset.string() + " --output " + (dir_ / "no/such/dir.bag").string()),
            1);
  EXPECT_NE(output_.find((dir_ / "no/such/dir.bag").string()), std::string::npos);
  EXPECT_FALSE(fs::exists(dir_ / "no"));

  // A failed conversion leaves an earlier, complete bag of the same name as it was.
  const fs::path bag = dir_ / "good.bag";
  ASSERT_EQ(run("tum_to_bag", "--dataset " + dataset.string() + " --output " + bag.string()), 0);
  const std::string before = readText(bag);
  fs::remove(dataset / "depth" / "2.png");
  EXPECT_EQ(run("tum_to_bag", "--dataset " + dataset.string() + " --output " + bag.string()), 1);
  EXPECT_EQ(readText(bag), before);
  EXPECT_FALSE(fs::exists(bag.string() + ".tmp"));

  // Bad command lines: status 2.
  EXPECT_EQ(run("tum_to_bag", "--output " + bag.string()), 2);
  EXPECT_EQ(run("tum_to_bag", "--dataset " + dataset.string()), 2);
  EXPECT_EQ(run("tum_to_bag", "--dataset " + dataset.string() + " --output x.bag --depth-scale -1"), 2);
  EXPECT_EQ(run("tum_to_bag", "--dataset " + dataset.string() + " --output x.bag --fx"), 2);
  EXPECT_FALSE(fs::exists("x.bag"));
}
}  // namespace

int main(int argc, char** argv)
{
  testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}
