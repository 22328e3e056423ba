// Writes a test bag of bad input for the mapping chain: the simulated Kinect's frames along the
// scripted path with faults in between, each frame announced by a /fault message that says what
// it is and what the chain must do with it, so that a test (test/rostest/test_faults.cpp) or a
// person replaying it (replay.launch) can check the outcome frame by frame.
//
// Bag written (stamps of the path in whole microseconds from t = 1000 s):
//   /fault                      std_msgs/String "name;expect;warning", before the frame it describes:
//                               expect = tracked (odometry tracked, pose as the ground truth's from the
//                               run's first frame), steps (tracked, only the motion from the previous
//                               frame as the truth's), untracked (odometry with a huge covariance),
//                               dropped (no odometry at its stamp), restart (time went back: the
//                               odometry restarts at the identity); warning = text a warning on
//                               /rosout must contain (empty: none required)
//   /camera/depth/camera_info   sensor_msgs/CameraInfo
//   /camera/depth/image_raw     sensor_msgs/Image, 16UC1 mm (some faults: other encodings)
//   /tf                         ground truth world -> camera_groundtruth at each path frame
// Message times in the bag are increasing even where the header stamps are 0, repeated or go back.
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <string>

#include <rosbag/bag.h>
#include <std_msgs/String.h>
#include <tf2_eigen/tf2_eigen.h>
#include <tf2_msgs/TFMessage.h>

#include <kinect_mapping/sim/simulated_scene.h>

#include <kinect_mapping/ros/simulated_frame_messages.h>

#include "command_line.h"

using namespace kinect_mapping;

namespace
{
const char* const kUsage =
    "Usage: make_fault_bag --output OUT.bag [options]\n"
    "\n"
    "Writes the simulated Kinect's frames along the scripted path with bad input in between\n"
    "(all-NaN, half-NaN and Inf / huge depth, wrong sizes, encodings and intrinsics, stamps 0,\n"
    "repeated, out of order, a 10-minute jump forward and a loop back to the start, a frame of pure\n"
    "wall, a 1 m teleport), each announced on /fault with what the chain must do with it.\n"
    "\n"
    "Options:\n";

struct Options
{
  std::string output;
  std::string frame_id = "camera_depth_optical_frame";
  long seed = 1;
  bool noise = true;
};

Options parseOptions(int argc, char** argv)
{
  Options options;
  const CommandLine command_line(
      kUsage,
      {Flag::text("--output", "OUT.bag", "bag to write (required)", &options.output),
       Flag::integer("--seed", "N", "room and noise seed (default 1)", &options.seed, 0),
       Flag::toggle("--no-noise", "exact depth (no Kinect noise model)", &options.noise, false),
       Flag::text("--frame-id", "ID", "frame of the images (default camera_depth_optical_frame)", &options.frame_id)},
      "\nExit status: 0 success, 1 failure (cannot write), 2 bad command line.\n", 22);
  command_line.parse(argc, argv);
  if (options.output.empty()) throw UsageError("--output OUT.bag is required");
  return options;
}

class FaultBagWriter
{
public:
  FaultBagWriter(const Options& options, const std::string& path) : options_(options), scene_(makeIndoorRoom(options.seed))
  {
    camera_.noise = options.noise;
    camera_.seed = static_cast<unsigned>(options.seed);
    bag_.open(path, rosbag::bagmode::Write);
  }

  void close() { bag_.close(); }

  // The path is sampled at 15 Hz (every second frame of the 30 Hz camera) from path time `t`.
  double pathTime(int k) const { return k / 15.0; }
  ros::Time stampOf(double path_time) const { return microsecondStamp(1000.0 + path_time + offset_); }

  RenderedFrame render(const Isometry& T_world_camera)
  {
    return renderFrame(scene_, T_world_camera, camera_, frame_index_++);
  }

  /// The header of a frame at `stamp`.
  std_msgs::Header header(const ros::Time& stamp) const
  {
    std_msgs::Header h;
    h.stamp = stamp;
    h.frame_id = options_.frame_id;
    return h;
  }

  /// Writes one frame: its /fault announcement, camera_info, the image and (for a path frame) its ground truth.
  void write(const std::string& name, const std::string& expect, const std::string& warning,
             const sensor_msgs::ImagePtr& image, const sensor_msgs::CameraInfoPtr& info, const Isometry* truth)
  {
    std_msgs::String fault;
    fault.data = name + ";" + expect + ";" + warning;
    bag_.write("/fault", next(), fault);
    if (truth)
    {
      tf2_msgs::TFMessage tf;
      tf.transforms.push_back(tf2::eigenToTransform(*truth));
      tf.transforms.back().header.stamp = image->header.stamp;
      tf.transforms.back().header.frame_id = "world";
      tf.transforms.back().child_frame_id = "camera_groundtruth";
      bag_.write("/tf", next(), tf);
    }
    bag_.write("/camera/depth/camera_info", next(), info);
    bag_.write("/camera/depth/image_raw", next(), image);
    ++frames_;
  }

  /// A path frame at path time `t` (s), rendered from `T_world_camera` (the path's pose by default).
  void writePath(const std::string& name, const std::string& expect, const std::string& warning, double t,
                 const Isometry* pose = nullptr)
  {
    const Isometry truth = pose ? *pose : scriptedCameraPose(t);
    const RenderedFrame frame = render(truth);
    const std_msgs::Header h = header(stampOf(t));
    write(name, expect, warning, toDepthMessage(frame, h), info(h), &truth);
  }

  sensor_msgs::CameraInfoPtr info(const std_msgs::Header& h) const { return toCameraInfo(camera_.intrinsics, h); }

  void jumpForward(double seconds) { offset_ += seconds; }
  size_t frames() const { return frames_; }

private:
  // Message times only ever increase, a millisecond apart.
  ros::Time next()
  {
    bag_time_ += 0.001;
    return ros::Time(bag_time_);
  }

  Options options_;
  SimulatedScene scene_;
  SimulatedCameraSettings camera_;
  rosbag::Bag bag_;
  double bag_time_ = 1.0;
  double offset_ = 0.0;
  unsigned frame_index_ = 0;
  size_t frames_ = 0;
};

void writeFaults(FaultBagWriter* bag)
{
  int k = 0;
  // A good start: the odometry's origin and a first keyframe.
  bag->writePath("good", "tracked", "", bag->pathTime(k));
  for (k = 1; k < 4; ++k) bag->writePath("good", "tracked", "", bag->pathTime(k));

  // Bad images between path frames, at stamps of their own (a little after the last path frame).
  const RenderedFrame good = bag->render(scriptedCameraPose(bag->pathTime(k - 1)));
  const auto between = [&](int i) { return bag->header(bag->stampOf(bag->pathTime(k - 1) + 0.001 * (i + 1))); };
  int slot = 0;
  {
    RenderedFrame blank = good;
    std::fill(blank.depth_mm.begin(), blank.depth_mm.end(), 0);
    const std_msgs::Header h = between(slot++);
    bag->write("all-NaN depth", "dropped", "0 finite with a normal", toDepthMessage(blank, h), bag->info(h), nullptr);
  }
  {
    const std_msgs::Header h = between(slot++);
    auto nan = toMetresMessage(good, h, [](size_t, float) { return std::numeric_limits<float>::quiet_NaN(); });
    // The same problem as the frame before: its warning is throttled.
    bag->write("all-NaN 32FC1 depth", "dropped", "", nan, bag->info(h), nullptr);
  }
  {
    const std_msgs::Header h = between(slot++);
    auto info = bag->info(h);
    info->width = 320;
    info->height = 240;
    bag->write("depth size differs from camera_info", "dropped", "but camera_info says 320x240",
               toDepthMessage(good, h), info, nullptr);
  }
  for (const char* encoding : {"rgb8", "8UC1", "64FC1"})
  {
    const std_msgs::Header h = between(slot++);
    auto image = toDepthMessage(good, h);
    image->encoding = encoding;
    bag->write(std::string("unsupported encoding ") + encoding, "dropped",
               std::string("Unsupported depth encoding '") + encoding + "'", image, bag->info(h), nullptr);
  }
  {  // 16-bit data labelled 32FC1: each row is half as long as the label needs
    const std_msgs::Header h = between(slot++);
    auto image = toDepthMessage(good, h);
    image->encoding = "32FC1";
    bag->write("16-bit data labelled 32FC1", "dropped", "step < width", image, bag->info(h), nullptr);
  }
  {
    const std_msgs::Header h = between(slot++);
    auto image = toDepthMessage(good, h);
    image->data.resize(image->data.size() / 2);
    bag->write("truncated image data", "dropped", "height * step != size", image, bag->info(h), nullptr);
  }
  {
    const std_msgs::Header h = between(slot++);
    auto info = bag->info(h);
    info->K.fill(0.0);
    bag->write("zero intrinsics", "dropped", "invalid intrinsics fx 0.000000", toDepthMessage(good, h), info, nullptr);
  }
  {
    const std_msgs::Header h = between(slot++);
    auto info = bag->info(h);
    info->K[0] = -info->K[0];
    bag->write("negative focal length", "dropped", "invalid intrinsics fx -", toDepthMessage(good, h), info, nullptr);
  }
  {
    const std_msgs::Header h = between(slot++);
    auto info = bag->info(h);
    info->K[2] = std::numeric_limits<double>::infinity();
    bag->write("infinite principal point", "dropped", "cx inf", toDepthMessage(good, h), info, nullptr);
  }

  // Path frames that are partly bad: tracked from the rest.
  {
    const double t = bag->pathTime(k++);
    const Isometry truth = scriptedCameraPose(t);
    RenderedFrame frame = bag->render(truth);
    for (int v = 0; v < frame.height; ++v)
      std::fill(frame.depth_mm.begin() + v * frame.width, frame.depth_mm.begin() + v * frame.width + frame.width / 2, 0);
    const std_msgs::Header h = bag->header(bag->stampOf(t));
    bag->write("half-NaN depth", "tracked", "", toDepthMessage(frame, h), bag->info(h), &truth);
  }
  {
    const double t = bag->pathTime(k++);
    const Isometry truth = scriptedCameraPose(t);
    const RenderedFrame frame = bag->render(truth);
    const std_msgs::Header h = bag->header(bag->stampOf(t));
    // Every third pixel +Inf, -Inf, 1e30 m or negative in turn: none is a reading.
    auto image = toMetresMessage(frame, h, [](size_t i, float metres) {
      switch (i % 12)
      {
        case 0: return std::numeric_limits<float>::infinity();
        case 3: return -std::numeric_limits<float>::infinity();
        case 6: return 1e30f;
        case 9: return -metres;
        default: return metres;
      }
    });
    bag->write("Inf, huge and negative depth in a third of the pixels", "tracked", "", image, bag->info(h), &truth);
  }
  {  // as a big-endian machine's driver writes it: read with its bytes swapped back
    const double t = bag->pathTime(k++);
    const Isometry truth = scriptedCameraPose(t);
    const std_msgs::Header h = bag->header(bag->stampOf(t));
    auto image = toDepthMessage(bag->render(truth), h);
    image->is_bigendian = 1;
    for (size_t i = 0; i + 1 < image->data.size(); i += 2) std::swap(image->data[i], image->data[i + 1]);
    bag->write("big-endian depth", "tracked", "", image, bag->info(h), &truth);
  }

  // Stamps.
  {
    const RenderedFrame frame = bag->render(scriptedCameraPose(bag->pathTime(k - 1)));
    const std_msgs::Header zero = bag->header(ros::Time(0));
    bag->write("stamp 0", "dropped", "stamped 0", toDepthMessage(frame, zero), bag->info(zero), nullptr);
    const std_msgs::Header same = bag->header(bag->stampOf(bag->pathTime(k - 1)));
    bag->write("duplicate stamp", "dropped", "previous frame's stamp", toDepthMessage(frame, same), bag->info(same),
               nullptr);
    const std_msgs::Header late = bag->header(bag->stampOf(bag->pathTime(k - 3)));
    bag->write("stamp going back (a late frame)", "dropped", "out of order", toDepthMessage(frame, late),
               bag->info(late), nullptr);
  }
  bag->writePath("good", "tracked", "", bag->pathTime(k++));

  // A frame of pure wall at 1.5 m: nothing constrains the motion along it.
  {
    RenderedFrame wall = good;
    std::fill(wall.depth_mm.begin(), wall.depth_mm.end(), 1500);
    const std_msgs::Header h = bag->header(bag->stampOf(bag->pathTime(k - 1) + 0.03));
    bag->write("pure wall", "untracked", "not tracked", toDepthMessage(wall, h), bag->info(h), nullptr);
  }
  bag->writePath("good", "tracked", "", bag->pathTime(k++));
  bag->writePath("good", "tracked", "", bag->pathTime(k++));

  // One frame 1 m off the path (a glitch): rejected, the path frames after it tracked as before.
  {
    const double t = bag->pathTime(k - 1) + 0.03;
    Isometry teleported = scriptedCameraPose(t);
    teleported.translation() += Eigen::Vector3d(1.0, 0.0, 0.0);
    const RenderedFrame frame = bag->render(teleported);
    const std_msgs::Header h = bag->header(bag->stampOf(t));
    // Rejected as a jump, or as a registration without inliers when ICP finds nothing near its guess.
    bag->write("1 m teleport for one frame", "untracked", "not tracked", toDepthMessage(frame, h), bag->info(h),
               nullptr);
  }
  bag->writePath("good", "tracked", "", bag->pathTime(k++));
  bag->writePath("good", "tracked", "", bag->pathTime(k++));

  // Ten minutes without a frame, the camera still.
  bag->jumpForward(600.0);
  bag->writePath("10-minute jump forward", "tracked", "no frame for 600", bag->pathTime(k - 1));
  bag->writePath("good", "tracked", "", bag->pathTime(k++));
  bag->writePath("good", "tracked", "", bag->pathTime(k++));

  // The camera moved 1 m for good: lost for max_lost_frames (3), then the odometry goes on from
  // the last good pose; only the motion after that can be checked.
  const Eigen::Vector3d shift(1.0, 0.0, 0.0);
  for (int i = 0; i < 5; ++i)
  {
    const double t = bag->pathTime(k++);
    Isometry teleported = scriptedCameraPose(t);
    teleported.translation() += shift;
    // The glitch's warning a few seconds ago stands for this one too: it is throttled.
    bag->writePath(i == 0 ? "1 m teleport for good" : "after the teleport", i < 3 ? "untracked" : "steps", "", t,
                   &teleported);
  }

  // The bag loops: back to its first frames and their stamps.
  bag->jumpForward(-600.0);
  bag->writePath("bag loop: time goes back", "restart", "Time went backwards", bag->pathTime(0));
  for (int i = 1; i < 4; ++i) bag->writePath("good", "tracked", "", bag->pathTime(i));
}
}  // namespace

int main(int argc, char** argv)
{
  Options options;
  if (!parseCommandLine("make_fault_bag", argc, argv, parseOptions, &options)) return 2;
  const std::string temporary = options.output + ".tmp";
  try
  {
    FaultBagWriter bag(options, temporary);
    writeFaults(&bag);
    bag.close();
    if (std::rename(temporary.c_str(), options.output.c_str()) != 0)
      throw std::runtime_error("cannot rename " + temporary + ": " + std::strerror(errno));
    std::printf("%s: %zu frames (good ones and faults), announced on /fault\n", options.output.c_str(), bag.frames());
  }
  catch (const std::exception& error)
  {
    std::remove(temporary.c_str());
    std::fprintf(stderr, "make_fault_bag: %s\n", error.what());
    return 1;
  }
  return 0;
}
