// Renders the simulated Kinect (the procedural room and a scripted hand-held path of
// simulated_scene.h) into a rosbag with the topics tum_to_bag writes, so map_bag, replay.launch
// and evaluate_trajectory can be exercised with exact ground truth and no dataset download.
//
// Bag written (every message of a frame carries the same stamp, a whole number of microseconds:
// PCL headers keep microseconds, so tf looked up at a cloud's stamp matches the image stamp):
//   /camera/depth/image_raw    sensor_msgs/Image 16UC1, millimetres, 0 = no reading
//     or /camera/depth/image   32FC1, metres, NaN = no reading (--depth-encoding 32FC1, as TUM)
//   /camera/rgb/image_color    sensor_msgs/Image rgb8, registered to the depth image
//   /camera/rgb/camera_info, /camera/depth/camera_info   identical
//   /tf                        tf2_msgs/TFMessage, ground truth `world` -> `camera_groundtruth`
// All images use frame_id `camera_rgb_optical_frame`. The layout is tum_to_bag's; the message
// conversions are the simulated camera nodelet's (include/kinect_mapping/ros/simulated_frame_messages.h).
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <stdexcept>
#include <string>

#include <rosbag/bag.h>
#include <tf2_eigen/tf2_eigen.h>
#include <tf2_msgs/TFMessage.h>

#include <kinect_mapping/sim/simulated_scene.h>
#include <kinect_mapping/trajectory.h>

#include <kinect_mapping/ros/simulated_frame_messages.h>

#include "command_line.h"

using namespace kinect_mapping;

namespace
{
const char* const kUsage =
    "Usage: simulate_bag --output OUT.bag [options]\n"
    "\n"
    "Renders the simulated Kinect v1 (procedural room, scripted hand-held path) into a rosbag in\n"
    "the layout tum_to_bag writes:\n"
    "  /camera/depth/image_raw (16UC1 mm)  or  /camera/depth/image (32FC1 m, --depth-encoding 32FC1)\n"
    "  /camera/rgb/image_color (rgb8), /camera/rgb/camera_info, /camera/depth/camera_info\n"
    "  /tf: ground truth as world -> camera_groundtruth\n"
    "all images in frame camera_rgb_optical_frame, stamps in whole microseconds from t = 1 s;\n"
    "chunks lz4-compressed unless --compression says otherwise. Under the kinect noise model the\n"
    "image stamp and the ground truth are the middle depth row's time (rolling shutter) and the\n"
    "color image is taken 20 ms later.\n"
    "\n"
    "Options:\n";
const char* const kEpilogue =
    "\n"
    "Exit status: 0 success, 1 failure (cannot write), 2 bad command line.\n";

// rosbag cannot store time 0; starting at 1 s keeps the stamps small and readable.
constexpr int64_t kFirstStampUs = 1000000;

struct Options
{
  std::string output;
  std::string groundtruth;
  std::string depth_encoding = "16UC1";
  std::string compression = "lz4";
  double duration = 0.0;  // 0 = one period of the path
  double rate = 30.0;
  long seed = 1;
  NoiseModel noise_model = NoiseModel::kinect;
  KinectSensorSettings kinect;
  bool shake = true;           // the kinect model's hand-held shake on the path
  std::string kinect_changes;  // the --kinect settings as given and --no-shake, for the summary line
  SimulatedPath path = SimulatedPath::loop;
  bool wall = false;  // --path wall: the calibration wall instead of the room
  long every = 1;
  // --skip: the frames of path time [skip_start, skip_start + skip_seconds) are not written.
  double skip_start = 0.0;
  double skip_seconds = 0.0;
};

// "NAME=VALUE" of --kinect: one field of KinectSensorSettings.
void parseKinectSetting(const char* value, Options* options)
{
  const std::string text = value;
  const size_t equals = text.find('=');
  const std::string name = text.substr(0, equals);
  if (equals == std::string::npos ||
      !setKinectSetting(name, numberFlag("--kinect", text.substr(equals + 1).c_str()), &options->kinect))
    throw UsageError("--kinect expects NAME=VALUE, VALUE >= 0, NAME one of " + kinectSettingNames() + "; got '" +
                     text + "'");
  options->kinect_changes += (options->kinect_changes.empty() ? "" : " ") + text;
}

// "START:SECONDS" of --skip: two numbers, START >= 0 and SECONDS > 0.
void parseSkip(const char* value, Options* options)
{
  const std::string text = value;
  const size_t colon = text.find(':');
  if (colon == std::string::npos)
    throw UsageError(std::string("--skip expects START:SECONDS, got '") + value + "'");
  options->skip_start = numberFlag("--skip", text.substr(0, colon).c_str());
  options->skip_seconds = numberFlag("--skip", text.substr(colon + 1).c_str());
  if (options->skip_start < 0.0 || !(options->skip_seconds > 0.0))
    throw UsageError(std::string("--skip expects START >= 0 and SECONDS > 0, got '") + value + "'");
}

Options parseOptions(int argc, char** argv)
{
  Options options;
  CommandLine(kUsage,
              {Flag::text("--output", "OUT.bag",
                          "bag to write (required); written as OUT.bag.tmp, renamed on success", &options.output),
               Flag::number("--duration", "S",
                            "seconds of the path to render (default: one period: loop 30 s, desk_sweep\n"
                            "and fast_rotation 24 s)",
                            &options.duration),
               Flag::custom("--path", "P",
                            "loop (default; around the room's center), desk_sweep (over a table from\n"
                            "0.8-1.5 m), fast_rotation (turning in place, up to 90 deg/s) or wall (a\n"
                            "bare wall from 0.6-3.2 m, 40 s, without the shake: calibrate_depth's input)",
                            [&options](const char* value) {
                              options.wall = std::string(value) == "wall";
                              if (!options.wall && !parseSimulatedPath(value, &options.path))
                                throw UsageError(std::string("--path must be loop, desk_sweep, fast_rotation or wall, got '") +
                                                 value + "'");
                            }),
               Flag::custom("--noise-model", "M",
                            "kinect (default; a Kinect v1's errors, rolling shutter, color 20 ms after\n"
                            "depth, hand-held shake), basic (depth noise and dropouts only) or ideal",
                            [&options](const char* value) {
                              if (!parseNoiseModel(value, &options.noise_model))
                                throw UsageError(std::string("--noise-model must be ideal, basic or kinect, got '") +
                                                 value + "'");
                            }),
               Flag::custom("--kinect", "NAME=VALUE",
                            "one effect of the kinect noise model, a field of KinectSensorSettings\n"
                            "(docs/simulation.md; repeatable): depth_bias=0 renders without the bias,\n"
                            "readout_time=0 without the rolling shutter",
                            [&options](const char* value) { parseKinectSetting(value, &options); }),
               Flag::custom("--no-shake", "", "the kinect model's path without the hand-held shake",
                            [&options](const char*) {
                              options.shake = false;
                              options.kinect_changes += std::string(options.kinect_changes.empty() ? "" : " ") +
                                                        "no shake";
                            }),
               Flag::custom("--ideal", "", "exact depth and color: --noise-model ideal",
                            [&options](const char*) { options.noise_model = NoiseModel::ideal; }),
               Flag::custom("--no-noise", "", "former name of --ideal",
                            [&options](const char*) { options.noise_model = NoiseModel::ideal; }),
               Flag::number("--rate", "HZ", "frame rate (default 30)", &options.rate),
               Flag::integer("--seed", "N", "room, noise and depth-bias seed (default 1): one seed, one camera", &options.seed, 0),
               Flag::integer("--every", "N", "keep every Nth frame: larger motion between frames (default 1)",
                             &options.every, 1),
               Flag::custom("--skip", "START:SECONDS",
                            "leave out the frames of path time [START, START+SECONDS): the camera\n"
                            "jumps ahead; the others keep their stamps (a gap), --groundtruth too",
                            [&options](const char* value) { parseSkip(value, &options); }),
               Flag::text("--depth-encoding", "E", "16UC1 (default) or 32FC1", &options.depth_encoding),
               Flag::text("--compression", "C",
                          "rosbag chunk compression: lz4 (default; 0.77 of none's size), bz2 (smaller, "
                          "slow) or none",
                          &options.compression),
               Flag::text("--groundtruth", "FILE", "also write the ground truth as a TUM trajectory",
                          &options.groundtruth)},
              kEpilogue, 25)
      .parse(argc, argv);
  if (options.output.empty()) throw UsageError("--output OUT.bag is required");
  if (options.depth_encoding != "16UC1" && options.depth_encoding != "32FC1")
    throw UsageError("--depth-encoding must be 16UC1 or 32FC1");
  if (options.compression != "none" && options.compression != "lz4" && options.compression != "bz2")
    throw UsageError("--compression must be none, lz4 or bz2");
  if (options.duration == 0.0)
    options.duration = options.wall ? calibrationWallDuration() : simulatedPathDuration(options.path);
  if (!(options.duration > 0.0)) throw UsageError("--duration must be positive");
  if (!(options.rate > 0.0 && options.rate <= 1000.0)) throw UsageError("--rate must be in (0, 1000] Hz");
  return options;
}

void renameOrThrow(const std::string& from, const std::string& to)
{
  if (std::rename(from.c_str(), to.c_str()) != 0)
    throw std::runtime_error(to + ": cannot rename " + from + ": " + std::strerror(errno));
}

struct Summary
{
  size_t frames = 0;
  size_t skipped = 0;  // frames not written for --skip
  int width = 0;
  int height = 0;
};

Summary simulate(const Options& options, const std::string& bag_path, Trajectory* groundtruth)
{
  SimulatedCameraSettings camera;
  camera.noise_model = options.noise_model;
  camera.kinect = options.kinect;
  camera.seed = static_cast<unsigned>(options.seed);
  camera.rate_hz = options.rate;
  const SimulatedScene scene = options.wall ? makeCalibrationWall(camera.seed) : makeIndoorRoom(camera.seed);
  const std::string frame_id = "camera_rgb_optical_frame";
  const bool metres = options.depth_encoding == "32FC1";
  const std::string depth_topic = metres ? "/camera/depth/image" : "/camera/depth/image_raw";

  rosbag::Bag bag;
  bag.open(bag_path, rosbag::bagmode::Write);
  if (options.compression == "lz4")
    bag.setCompression(rosbag::compression::LZ4);
  else if (options.compression == "bz2")
    bag.setCompression(rosbag::compression::BZ2);

  // Frames at t = i / rate, i < duration * rate; the small slack keeps "3 s at 30 Hz" at 90.
  const long total = static_cast<long>(std::ceil(options.duration * options.rate - 1e-6));
  Summary summary;
  RenderedFrame frame;
  auto last_report = std::chrono::steady_clock::now();
  for (long i = 0; i < total; i += options.every)
  {
    // The pose is rendered at the rounded stamp, so the ground truth is exact at that stamp.
    const int64_t stamp_us = kFirstStampUs + std::llround(i * 1e6 / options.rate);
    const double path_time = (stamp_us - kFirstStampUs) * 1e-6;
    // Checked on the path time of the rounded stamp, as the ground truth is.
    if (path_time >= options.skip_start && path_time < options.skip_start + options.skip_seconds)
    {
      ++summary.skipped;
      continue;
    }
    // Under a rolling shutter the stamp's pose is the middle row's.
    const auto pose_at = [&options, path_time](double offset) {
      // The shake is the only difference between the kinect path and the basic one.
      if (options.wall) return calibrationWallPose(path_time + offset);
      return simulatedCameraPose(options.path, path_time + offset,
                                 options.shake ? options.noise_model : NoiseModel::basic);
    };
    const Isometry T_world_camera = pose_at(0.0);
    renderFrame(scene, pose_at, camera, static_cast<unsigned>(i), &frame);

    std_msgs::Header header;
    header.stamp.fromNSec(static_cast<uint64_t>(stamp_us) * 1000);
    header.frame_id = frame_id;
    header.seq = static_cast<uint32_t>(summary.frames);

    tf2_msgs::TFMessage tf;
    tf.transforms.push_back(tf2::eigenToTransform(T_world_camera));
    tf.transforms.back().header.stamp = header.stamp;
    tf.transforms.back().header.frame_id = "world";
    tf.transforms.back().child_frame_id = "camera_groundtruth";
    bag.write("/tf", header.stamp, tf);

    CameraIntrinsics intrinsics = camera.intrinsics;
    intrinsics.width = frame.width;
    intrinsics.height = frame.height;
    const sensor_msgs::CameraInfoPtr info = toCameraInfo(intrinsics, header);
    bag.write(depth_topic, header.stamp, metres ? toMetresMessage(frame, header) : toDepthMessage(frame, header));
    bag.write("/camera/depth/camera_info", header.stamp, info);
    bag.write("/camera/rgb/image_color", header.stamp, toColorMessage(frame, header));
    bag.write("/camera/rgb/camera_info", header.stamp, info);

    groundtruth->push_back({header.stamp.toSec(), T_world_camera});
    summary.width = frame.width;
    summary.height = frame.height;
    ++summary.frames;
    const auto now = std::chrono::steady_clock::now();
    if (now - last_report > std::chrono::seconds(2))
    {
      std::fprintf(stderr, "simulate_bag: %ld / %ld frames rendered\n", i + 1, total);
      last_report = now;
    }
  }
  bag.close();
  return summary;
}
}  // namespace

int main(int argc, char** argv)
{
  Options options;
  if (!parseCommandLine("simulate_bag", argc, argv, parseOptions, &options)) return 2;
  const std::string temporary = options.output + ".tmp";
  const std::string groundtruth_temporary = options.groundtruth + ".tmp";
  try
  {
    Trajectory groundtruth;
    const Summary summary = simulate(options, temporary, &groundtruth);
    if (!options.groundtruth.empty())
    {
      writeTumTrajectory(groundtruth_temporary, groundtruth);
      renameOrThrow(groundtruth_temporary, options.groundtruth);
    }
    renameOrThrow(temporary, options.output);
    char skipped[96] = "";
    if (summary.skipped > 0)
      std::snprintf(skipped, sizeof(skipped), " (%zu frames skipped from %g s for %g s)", summary.skipped,
                    options.skip_start, options.skip_seconds);
    std::printf("%s: %zu frames %dx%d at %g Hz (every %ld), %.3f s of the %s path%s, depth %s, compression %s, "
                "noise model %s%s%s%s\n",
                options.output.c_str(), summary.frames, summary.width, summary.height, options.rate, options.every,
                options.duration, options.wall ? "wall" : simulatedPathName(options.path), skipped, options.depth_encoding.c_str(),
                options.compression.c_str(), noiseModelName(options.noise_model),
                options.kinect_changes.empty() ? "" : " with ", options.kinect_changes.c_str(),
                options.groundtruth.empty() ? "" : (", ground truth in " + options.groundtruth).c_str());
  }
  catch (const std::exception& error)
  {
    std::remove(temporary.c_str());
    if (!options.groundtruth.empty()) std::remove(groundtruth_temporary.c_str());
    std::fprintf(stderr, "simulate_bag: %s\n", error.what());
    return 1;
  }
  return 0;
}
