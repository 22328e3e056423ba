#include "conversion.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <csignal>
#include <cstring>

#include <signal.h>  // NOLINT(modernize-deprecated-headers): sigaction is POSIX, <csignal> has none

#include <rosbag/bag.h>
#include <tf2_msgs/TFMessage.h>

#include "camera.h"
#include "dataset.h"
#include "depth_scale.h"
#include "messages.h"

namespace kinect_mapping
{
namespace tum_to_bag
{
namespace
{
volatile std::sig_atomic_t g_interrupted = 0;
}  // namespace

void installInterruptHandler()
{
  struct sigaction action;
  std::memset(&action, 0, sizeof(action));
  action.sa_handler = [](int) { g_interrupted = 1; };
  action.sa_flags = SA_RESETHAND;
  sigemptyset(&action.sa_mask);
  sigaction(SIGINT, &action, nullptr);
  sigaction(SIGTERM, &action, nullptr);
}

Summary convert(const Options& options, const std::string& layout, const std::string& bag_path)
{
  const Camera camera = cameraFor(options, layout);
  Dataset dataset = layout == "frames" ? readFramesDataset(options, std::isnan(options.rate) ? 30.0 : options.rate)
                                       : readTumDataset(options);
  shiftEarlyStamps(&dataset);

  if (!options.force)
    checkDepthScale(dataset, camera);

  const Trajectory& groundtruth = dataset.groundtruth;
  // Ground truth only around the frames: replaying the bag should not start seconds early.
  const double first_stamp = std::max(dataset.frames.front().depth.timestamp - 1.0, 1e-3);
  const double last_stamp = dataset.frames.back().depth.timestamp + 1.0;

  rosbag::Bag bag;
  try
  {
    bag.open(bag_path, rosbag::bagmode::Write);
  }
  catch (const rosbag::BagException&)
  {
    throw std::runtime_error(bag_path + ": cannot open for writing: " + std::strerror(errno));
  }
  if (options.compression == "lz4")
    bag.setCompression(rosbag::compression::LZ4);
  else if (options.compression == "bz2")
    bag.setCompression(rosbag::compression::BZ2);

  Summary summary;
  summary.depth_entries = dataset.depth_entries;
  summary.rgb_entries = dataset.color_entries;
  const std::string frame_id = "camera_rgb_optical_frame";
  size_t next_pose = 0;
  auto writeGroundTruthUntil = [&](double stamp) {
    for (; next_pose < groundtruth.size() && groundtruth[next_pose].timestamp <= stamp; ++next_pose)
    {
      const StampedPose& pose = groundtruth[next_pose];
      if (pose.timestamp < first_stamp || pose.timestamp > last_stamp)
        continue;
      tf2_msgs::TFMessage message;
      message.transforms.push_back(makeTransform(pose, "world", "camera_groundtruth"));
      bag.write("/tf", ros::Time(pose.timestamp), message);
      ++summary.groundtruth_poses;
    }
  };

  for (const Frame& frame : dataset.frames)
  {
    if (g_interrupted)
      throw Interrupted();
    const ListEntry& depth_entry = frame.depth;
    const ListEntry& rgb_entry = frame.color;
    const Image16 depth = readDepthEntry(depth_entry);
    const Image8 rgb = readColorEntry(rgb_entry);
    if (depth.width != rgb.width || depth.height != rgb.height)
      throw std::runtime_error(depth_entry.prefix() + "depth " + depth_entry.path + " is " +
                               std::to_string(depth.width) + "x" + std::to_string(depth.height) + " but color " +
                               rgb_entry.path + (rgb_entry.list_file.empty() ? "" : " (" + rgb_entry.where() + ")") +
                               " is " + std::to_string(rgb.width) + "x" + std::to_string(rgb.height));
    if (summary.frames == 0)
    {
      summary.width = depth.width;
      summary.height = depth.height;
      if ((camera.width > 0 && camera.width != depth.width) || (camera.height > 0 && camera.height != depth.height))
        throw std::runtime_error(options.camera_file + ": camera is " + std::to_string(camera.width) + "x" +
                                 std::to_string(camera.height) + " but " + depth_entry.path + " is " +
                                 std::to_string(depth.width) + "x" + std::to_string(depth.height));
    }
    else if (depth.width != summary.width || depth.height != summary.height)
      throw std::runtime_error(depth_entry.prefix() + depth_entry.path + " is " + std::to_string(depth.width) +
                               "x" + std::to_string(depth.height) + ", earlier frames are " +
                               std::to_string(summary.width) + "x" + std::to_string(summary.height));

    const ros::Time stamp(depth_entry.timestamp);
    writeGroundTruthUntil(depth_entry.timestamp);
    std_msgs::Header header;
    header.stamp = stamp;
    header.frame_id = frame_id;
    header.seq = static_cast<uint32_t>(summary.frames);
    const sensor_msgs::CameraInfo info = makeCameraInfo(camera, depth.width, depth.height, header);
    // A depth image that arrives before any camera_info cannot be used (DepthToCloud drops it), so
    // each camera_info is recorded 1 us before its image (same header stamp) and played first.
    const ros::Time info_time = stamp.toNSec() > 1000 ? stamp - ros::Duration(0, 1000) : stamp;
    bag.write("/camera/depth/camera_info", info_time, info);
    bag.write("/camera/rgb/camera_info", info_time, info);
    bag.write(options.depth_topic, stamp, *makeDepthImage(depth, camera, options.depth_encoding, header));
    bag.write("/camera/rgb/image_color", stamp, *makeColorImage(rgb, header));
    ++summary.frames;
  }
  writeGroundTruthUntil(last_stamp);
  bag.close();
  return summary;
}
}  // namespace tum_to_bag
}  // namespace kinect_mapping
