// Maps a recorded bag offline with the nodelets' core (MappingPipeline), as fast as the machine
// allows rather than at playback speed, and writes the map, the trajectory and per-frame timing.
//
// Input: depth images (16UC1 mm or 32FC1 m), camera_info from the depth or the rgb camera (the
// latest one seen is used; the camera drivers publish them side by side), and optionally color
// (--use-color, or depth_to_cloud/use_color in --config). Defaults fit both the TUM RGB-D bags and
// the output of tum_to_bag and simulate_bag.
//
// Output, each written as NAME.tmp and renamed, so a reader never sees half a file:
//   DIR/map.pcd         the voxel map, binary PCD, PointXYZRGB in the map frame
//   DIR/trajectory.txt  TUM format: depth image stamp and camera pose, one line per tracked frame,
//                       corrected by loop closure (each frame by the keyframe it was tracked against)
//   DIR/stats.csv       stamp,time_ms,inliers,fitness,converged,map_points for every frame
//   DIR/summary.json    counts, timing statistics, per-stage medians, loops closed, and the ATE
//                       when the bag carries ground truth (simulate_bag, tum_to_bag) or --groundtruth
// Frames, as the live chain's map accumulator writes them (map_cloud, ~save_map, ~save_trajectory):
// the map frame is REP-105 `map` (x forward, y left, z up), the base_link's pose at the first frame;
// the trajectory holds the poses of the depth images' optical frame (z forward, x right, y down) in
// it, so its first pose is the mount base_link -> optical frame, not the identity. The mount is the
// bag's /tf_static chain from base_link to the depth images' frame when it has one, else
// --base-to-camera "x y z yaw pitch roll" (camera_link in base_link, default 0 0 0 0 0 0: the
// camera is the base) composed with camera_link -> optical frame as camera_frames.launch.xml
// publishes it (the optical rotation; 0 -0.045 0 m for camera_rgb_optical_frame, 0 -0.02 0 m for
// camera_depth_optical_frame). The pipeline maps in the first camera frame; its map and poses are
// moved by the mount on writing, a rigid motion that leaves the ATE as it is.
#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <deque>
#include <fstream>
#include <functional>
#include <limits>
#include <map>
#include <memory>
#include <numeric>
#include <set>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <sys/ioctl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <pcl/common/transforms.h>
#include <pcl/io/pcd_io.h>
#include <rosbag/bag.h>
#include <rosbag/view.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/CompressedImage.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/image_encodings.h>
#include <tf2_eigen/tf2_eigen.h>
#include <tf2_msgs/TFMessage.h>

#include <kinect_mapping/pipeline.h>
#include <kinect_mapping/resident_memory.h>
#include <kinect_mapping/trajectory.h>
#include <kinect_mapping/xyz_ypr.h>

#include "yaml_parameters.h"

#include "command_line.h"
#include <kinect_mapping/ros/compressed_images.h>
#include <kinect_mapping/ros/image_conversions.h>
#include "json_text.h"

using namespace kinect_mapping;

namespace
{
const char* const kUsage =
    "Usage: map_bag --bag IN.bag --output DIR [options]\n"
    "\n"
    "Runs the mapping pipeline of the nodelets over a bag as fast as possible and writes\n"
    "  DIR/map.pcd         voxel map (binary PCD, PointXYZRGB in the map frame; white without color)\n"
    "  DIR/trajectory.txt  TUM trajectory: depth stamp and camera (optical frame) pose in the map\n"
    "                      frame of every tracked frame, corrected by loop closure\n"
    "  DIR/stats.csv       stamp,time_ms,inliers,fitness,converged,map_points per frame\n"
    "  DIR/summary.json    frames, tracked, failures, fps, ms/frame and per-stage medians, map size,\n"
    "                      loops closed, ATE against the ground truth when there is one\n"
    "Frames as the live chain's ~save_map and ~save_trajectory write them: the map frame is REP-105\n"
    "`map` (z up), the base's pose at the first frame; poses are of the depth images' optical frame\n"
    "(z forward, x right, y down), so the first pose is the camera mount base_link -> optical frame:\n"
    "the bag's /tf_static when it has that chain, else --base-to-camera with camera_link -> optical\n"
    "frame as camera_frames.launch.xml publishes it.\n"
    "\n"
    "Options:\n";

const char* const kEpilogue =
    "\n"
    "Ctrl-C stops after the current frame and still writes the results so far (exit status 130).\n"
    "Exit status: 0 success, 1 bad input (bag, topics, config), 2 bad command line, 3 fewer than half\n"
    "of the frames tracked (the outputs are written all the same; stderr says what may help),\n"
    "130 interrupted.\n";

// Names of config/mapping.yaml that only the nodelets use; reading a file that sets them is fine.
const std::set<std::string> kNodeletOnlyNames = {
    "depth_to_cloud/queue_size", "registration/odom_frame", "registration/base_frame", "registration/publish_tf",
    "map_accumulator/map_frame", "map_accumulator/publish_rate"};

struct Options
{
  std::string bag;
  std::string output;
  std::string method;
  std::string config;
  double start = 0.0;
  double duration = -1.0;  // < 0: to the end
  std::string depth_topic;  // empty: auto-detected
  std::string depth_info_topic = "/camera/depth/camera_info";
  std::string rgb_topic = "/camera/rgb/image_color";
  bool rgb_topic_given = false;
  std::string rgb_info_topic = "/camera/rgb/camera_info";
  bool no_loop_closure = false;
  bool use_color = false;
  std::string groundtruth;  // empty: from the bag's /tf, if any
  bool base_to_camera_given = false;
  std::vector<double> base_to_camera = {0, 0, 0, 0, 0, 0};  // x y z yaw pitch roll
};


Options parseOptions(int argc, char** argv)
{
  Options options;
  const CommandLine command_line(
      kUsage,
      {Flag::text("--bag", "IN.bag", "bag to read (required)", &options.bag),
       Flag::text("--output", "DIR", "output directory, created if missing (required)", &options.output),
       Flag::text("--method", "M", "icp | fbr | fbr_icp (default: registration/method of the config)",
                  &options.method),
       Flag::text("--config", "FILE.yaml", "parameters, the sections of config/mapping.yaml (default: its values)",
                  &options.config),
       Flag::number("--start", "S", "skip the first S seconds of the bag (default 0)", &options.start),
       Flag::number("--duration", "D", "map only D seconds from the start (default: to the end)", &options.duration),
       Flag::text("--depth-topic", "T",
                  "depth image, sensor_msgs/Image or image_transport's compressedDepth\n"
                  "(default: the first the bag has of /camera/depth/image_raw,\n"
                  "/camera/depth/image, and the two with /compressedDepth)",
                  &options.depth_topic),
       Flag::text("--depth-info-topic", "T", "default /camera/depth/camera_info", &options.depth_info_topic),
       Flag::toggle("--use-color",
                    "color the map from the color images (default: white points, or\n"
                    "depth_to_cloud/use_color of the config)",
                    &options.use_color),
       Flag::custom("--rgb-topic", "T",
                    "color image, used with --use-color (default /camera/rgb/image_color;\n"
                    "T/compressed when the bag has only that, JPEG or PNG; by default\n"
                    "/camera/rgb/image_raw/compressed too)",
                    [&](const char* value) {
                      options.rgb_topic = value;
                      options.rgb_topic_given = true;
                    }),
       Flag::text("--rgb-info-topic", "T", "default /camera/rgb/camera_info", &options.rgb_info_topic),
       Flag::toggle("--no-loop-closure", "map with the odometry alone (loop_closure/enabled: false)",
                    &options.no_loop_closure),
       Flag::custom("--base-to-camera", "\"X Y Z YAW PITCH ROLL\"",
                    "camera_link in base_link (m, rad; as mapping.launch's base_to_camera),\n"
                    "used when the bag's /tf_static has no base_link -> optical frame\n"
                    "(default \"0 0 0 0 0 0\": the camera is the base); given, it wins",
                    [&](const char* value) {
                      const std::string text = value;
                      std::istringstream in(text);
                      std::vector<double> numbers;
                      double number;
                      while (in >> number) numbers.push_back(number);
                      if (!in.eof() || numbers.size() != 6 ||
                          !std::all_of(numbers.begin(), numbers.end(), [](double v) { return std::isfinite(v); }))
                        throw UsageError("--base-to-camera expects \"x y z yaw pitch roll\" (6 numbers), got '" +
                                         text + "'");
                      options.base_to_camera = numbers;
                      options.base_to_camera_given = true;
                    }),
       Flag::text("--groundtruth", "FILE",
                  "TUM trajectory to compute the ATE against (default: the bag's /tf\n"
                  "world -> camera_groundtruth, as simulate_bag and tum_to_bag write it)",
                  &options.groundtruth)},
      kEpilogue);
  command_line.parse(argc, argv);
  if (options.bag.empty()) throw UsageError("--bag IN.bag is required");
  if (options.output.empty()) throw UsageError("--output DIR is required");
  RegistrationMethod method;
  if (!options.method.empty() && !parseRegistrationMethod(options.method, &method))
    throw UsageError("--method must be icp, fbr or fbr_icp, got '" + options.method + "'");
  if (options.start < 0.0) throw UsageError("--start must not be negative");
  if (options.duration != -1.0 && !(options.duration > 0.0)) throw UsageError("--duration must be positive");
  return options;
}

// ---- Settings -------------------------------------------------------------------------------

struct Settings
{
  PipelineSettings pipeline;
  // Read by the depth_to_cloud nodelet itself, not by the core's readers.
  bool use_color = false;
  double max_color_delay = 0.02;
};

Settings loadSettings(const Options& options)
{
  Settings settings;
  if (!options.config.empty())
  {
    const YamlParameters yaml(options.config);
    std::vector<std::string> problems = readPipelineSettings(yaml, &settings.pipeline);
    yaml.get("depth_to_cloud/use_color", &settings.use_color);
    yaml.get("depth_to_cloud/max_color_delay", &settings.max_color_delay);
    problems.insert(problems.end(), yaml.problems().begin(), yaml.problems().end());
    // The nodelets would log these and fall back to defaults; a batch run should not silently
    // map with parameters other than the ones asked for.
    if (!problems.empty())
    {
      std::string message = options.config + ": invalid parameters:";
      for (const std::string& problem : problems) message += "\n  " + problem;
      throw std::runtime_error(message);
    }
    for (const std::string& name : yaml.unusedNames())
      if (kNodeletOnlyNames.count(name) == 0)
        std::fprintf(stderr, "map_bag: warning: %s: unknown parameter %s is ignored\n", options.config.c_str(),
                     name.c_str());
  }
  if (!options.method.empty()) parseRegistrationMethod(options.method, &settings.pipeline.odometry.method);
  if (options.no_loop_closure) settings.pipeline.loop_closure.enabled = false;
  if (options.use_color) settings.use_color = true;
  return settings;
}

// ---- Progress -------------------------------------------------------------------------------

std::string formatDuration(double seconds)
{
  if (!std::isfinite(seconds)) return "--:--";
  const long s = std::lround(seconds);
  char text[32];
  if (s >= 3600)
    std::snprintf(text, sizeof(text), "%ld:%02ld:%02ld", s / 3600, s / 60 % 60, s % 60);
  else
    std::snprintf(text, sizeof(text), "%ld:%02ld", s / 60, s % 60);
  return text;
}

// A redrawn bar on a terminal; on a pipe or a log file, a plain line every two seconds.
class Progress
{
public:
  explicit Progress(size_t total) : total_(total), terminal_(::isatty(STDERR_FILENO) == 1) {}

  void update(size_t done, size_t lost, bool force = false)
  {
    const auto now = Clock::now();
    const double since_draw = std::chrono::duration<double>(now - last_draw_).count();
    if (!force && since_draw < (terminal_ ? 0.1 : 2.0)) return;
    last_draw_ = now;
    const double elapsed = std::chrono::duration<double>(now - start_).count();
    const double fps = elapsed > 0.0 ? done / elapsed : 0.0;
    const double eta = fps > 0.0 ? (total_ - std::min(done, total_)) / fps : std::numeric_limits<double>::infinity();
    char stats[160];
    std::snprintf(stats, sizeof(stats), "%zu/%zu frames  %.1f fps  ETA %s%s", done, total_, fps,
                  formatDuration(eta).c_str(), lost > 0 ? ("  lost " + std::to_string(lost)).c_str() : "");
    if (terminal_)
    {
      constexpr int kWidth = 30;
      const int filled = total_ > 0 ? static_cast<int>(kWidth * std::min(done, total_) / total_) : kWidth;
      line_ = "[" + std::string(filled, '#') + std::string(kWidth - filled, '.') + "] " + stats;
      std::fprintf(stderr, "\r%s\033[K", line_.c_str());
    }
    else
      std::fprintf(stderr, "map_bag: %s\n", stats);
    std::fflush(stderr);
  }

  /// A message that must not be overwritten by the bar.
  void message(const std::string& text)
  {
    if (terminal_ && !line_.empty())
      std::fprintf(stderr, "\r\033[K%s\n%s", text.c_str(), line_.c_str());
    else
      std::fprintf(stderr, "%s\n", text.c_str());
    std::fflush(stderr);
  }

  void finish()
  {
    if (terminal_ && !line_.empty()) std::fputc('\n', stderr);
    line_.clear();
  }

private:
  using Clock = std::chrono::steady_clock;
  size_t total_;
  bool terminal_;
  Clock::time_point start_ = Clock::now();
  Clock::time_point last_draw_ = Clock::time_point();
  std::string line_;
};

// ---- Interruption ---------------------------------------------------------------------------

volatile std::sig_atomic_t g_interrupted = 0;

void onInterrupt(int)
{
  g_interrupted = 1;
}

// The first Ctrl-C asks for a clean stop; SA_RESETHAND makes a second one kill at once.
void installInterruptHandler()
{
  struct sigaction action;
  std::memset(&action, 0, sizeof(action));
  action.sa_handler = onInterrupt;
  action.sa_flags = SA_RESETHAND;
  sigemptyset(&action.sa_mask);
  sigaction(SIGINT, &action, nullptr);
  sigaction(SIGTERM, &action, nullptr);
}

// ---- The run --------------------------------------------------------------------------------

struct FrameStats
{
  double stamp = 0.0;
  bool skipped = false;
  bool tracked = false;
  int inliers = 0;
  double fitness = 0.0;
  bool converged = false;
  size_t map_points = 0;
  StageTimes times;
};

// What loop closure did over the run.
struct LoopStats
{
  size_t loops_closed = 0;
  std::vector<double> check_ms;     // per verified candidate: features (first use), FBR, ICP
  std::vector<double> keyframe_ms;  // per keyframe with candidates: all its checks
  std::vector<double> optimize_ms;  // per optimization
  std::vector<double> rebuild_ms;   // per rebuild of the map
};

// The memory the map and loop closure hold at one moment of the run (the progress's memory lines).
struct MemorySample
{
  double seconds = 0.0;  // bag time since the first frame
  size_t frames = 0;
  size_t map_points = 0, map_bytes = 0, map_keyframes = 0;
  size_t graph_keyframes = 0, kept_keyframes = 0, loop_closure_bytes = 0;
  size_t graph_nodes = 0, graph_edges = 0;  // what an optimization works on (revisits are culled)
  size_t resident_bytes = 0;
};

struct RunResult
{
  std::string depth_topic;
  std::string camera_frame;  // the depth images' frame_id
  // The map frame's pose of the first camera frame, in which the pipeline maps: the mount.
  Isometry T_map_first_camera = Isometry::Identity();
  std::string mount_source;
  // Every 15 s of bag time and at the end.
  std::vector<MemorySample> memory;
  size_t total = 0;  // depth images in the selected time range
  std::vector<FrameStats> frames;
  Trajectory trajectory;           // loop-closure corrected
  Trajectory odometry_trajectory;  // the odometry's poses of the same frames
  Trajectory groundtruth;
  std::string groundtruth_source;
  LoopStats loops;
  double wall_seconds = 0.0;
  bool interrupted = false;
};

Isometry fromXyzYpr(const std::vector<double>& v)
{
  return kinect_mapping::fromXyzYpr(v[0], v[1], v[2], v[3], v[4], v[5]);
}

std::string withoutLeadingSlash(const std::string& frame)
{
  return !frame.empty() && frame[0] == '/' ? frame.substr(1) : frame;
}

// camera_link -> the optical frame as camera_frames.launch.xml publishes it by default: openni2's
// optical rotation, offset by the Kinect's lens positions. Another frame gets the rotation alone.
Isometry cameraLinkToOptical(const std::string& optical_frame, bool* known)
{
  std::vector<double> xyz_ypr = {0.0, 0.0, 0.0, -M_PI / 2, 0.0, -M_PI / 2};
  *known = true;
  if (optical_frame == "camera_rgb_optical_frame")
    xyz_ypr[1] = -0.045;
  else if (optical_frame == "camera_depth_optical_frame")
    xyz_ypr[1] = -0.02;
  else
    *known = false;
  return fromXyzYpr(xyz_ypr);
}

bool fileExists(const std::string& path)
{
  struct stat info;
  return ::stat(path.c_str(), &info) == 0;
}

class BagMapper
{
public:
  BagMapper(const Options& options, const Settings& settings)
    : options_(options), settings_(settings), pipeline_(settings.pipeline)
  {
  }

  /// Checks the bag, its topics and the time range; throws with what is wrong.
  void open()
  {
    if (!fileExists(options_.bag)) throw std::runtime_error(options_.bag + ": no such file");
    bag_.open(options_.bag, rosbag::bagmode::Read);
    rosbag::Bag& bag = bag_;

    std::map<std::string, std::string> types;  // topic -> message type
    rosbag::View everything(bag);
    for (const rosbag::ConnectionInfo* connection : everything.getConnections())
      types[connection->topic] = connection->datatype;
    if (everything.size() == 0) throw std::runtime_error(options_.bag + ": the bag holds no messages");

    result_.depth_topic = chooseDepthTopic(types);
    chooseMount(types);
    const bool has_depth_info = types.count(options_.depth_info_topic) > 0;
    const bool has_rgb_info = types.count(options_.rgb_info_topic) > 0;
    if (!has_depth_info && !has_rgb_info)
      throw std::runtime_error(options_.bag + ": no camera_info on " + options_.depth_info_topic + " or " +
                               options_.rgb_info_topic + " (see --depth-info-topic)");
    rgb_topic_ = chooseColorTopic(types);
    use_color_ = settings_.use_color && !rgb_topic_.empty();
    if (settings_.use_color && !use_color_)
      std::fprintf(stderr, "map_bag: warning: color asked for (--use-color or depth_to_cloud/use_color) but the bag "
                           "has no %s (nor %s/compressed): no color\n",
                   options_.rgb_topic.c_str(), options_.rgb_topic.c_str());

    begin_ = everything.getBeginTime() + ros::Duration(options_.start);
    end_ = options_.duration > 0.0 ? begin_ + ros::Duration(options_.duration) : ros::TIME_MAX;
    if (begin_ > everything.getEndTime())
      throw std::runtime_error(options_.bag + ": --start " + std::to_string(options_.start) + " s is past the end (" +
                               std::to_string((everything.getEndTime() - everything.getBeginTime()).toSec()) +
                               " s)");
    result_.total = rosbag::View(bag, rosbag::TopicQuery(result_.depth_topic), begin_, end_).size();
    if (result_.total == 0)
      throw std::runtime_error(options_.bag + ": no depth image on " + result_.depth_topic +
                               " in the selected time range");

    readGroundTruth(types);

    topics_ = {result_.depth_topic};
    for (const std::string& topic : {options_.depth_info_topic, options_.rgb_info_topic})
      if (types.count(topic)) topics_.push_back(topic);
    if (use_color_) topics_.push_back(rgb_topic_);
  }

  /// Maps the bag opened by open(), until its end or an interruption.
  RunResult run()
  {
    std::fprintf(stderr, "map_bag: %s: %zu depth images on %s, method %s%s\n", options_.bag.c_str(), result_.total,
                 result_.depth_topic.c_str(), toString(settings_.pipeline.odometry.method).c_str(),
                 use_color_ ? ", with color" : "");
    progress_ = std::make_unique<Progress>(result_.total);
    const auto start = std::chrono::steady_clock::now();

    // A depth image waits for the next one before it is processed: the camera_info and the color
    // image of the same instant are often written just after it (tum_to_bag does).
    sensor_msgs::ImageConstPtr pending;
    ros::Time pending_time;
    std::string pending_problem;  // why `pending` could not be decoded
    for (const rosbag::MessageInstance& message : rosbag::View(bag_, rosbag::TopicQuery(topics_), begin_, end_))
    {
      if (g_interrupted) break;
      const std::string& topic = message.getTopic();
      if (topic == result_.depth_topic)
      {
        std::string problem;
        sensor_msgs::ImageConstPtr depth = imageOf(message, &problem);
        if (!depth)
          throw std::runtime_error(options_.bag + ": " + topic + " does not hold sensor_msgs/Image or CompressedImage");
        if (pending) processFrame(*pending, pending_time, pending_problem);
        pending = depth;
        pending_time = message.getTime();
        pending_problem = problem;
      }
      else if (topic == options_.depth_info_topic || topic == options_.rgb_info_topic)
      {
        if (sensor_msgs::CameraInfoConstPtr info = message.instantiate<sensor_msgs::CameraInfo>()) info_ = info;
      }
      else
      {
        std::string problem;
        sensor_msgs::ImageConstPtr color = imageOf(message, &problem);
        if (!problem.empty())
          warn("color image " + std::to_string(message.getTime().toSec()) + " dropped: " + problem);
        else if (color)
        {
          colors_.push_back(color);
          while (colors_.size() > 10) colors_.pop_front();
        }
      }
    }
    if (pending && !g_interrupted) processFrame(*pending, pending_time, pending_problem);
    result_.interrupted = g_interrupted != 0;
    result_.trajectory = inMapFrame(pipeline_.trajectory());
    result_.odometry_trajectory = inMapFrame(pipeline_.odometryTrajectory());
    result_.loops.loops_closed = pipeline_.loopsClosed();
    result_.wall_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    if (!result_.frames.empty()) recordMemory(result_.frames.back().stamp);
    progress_->update(result_.frames.size(), lost_, true);
    progress_->finish();
    if (result_.interrupted)
      std::fprintf(stderr, "map_bag: interrupted after %zu of %zu frames: writing what is done\n",
                   result_.frames.size(), result_.total);
    return result_;
  }

  const MappingPipeline& pipeline() const { return pipeline_; }

  /// Poses of the pipeline (in the first camera frame) in the map frame.
  Trajectory inMapFrame(Trajectory poses) const
  {
    for (StampedPose& pose : poses) pose.pose = result_.T_map_first_camera * pose.pose;
    return poses;
  }

private:
  // The map frame's pose of the first camera frame (see the file's comment): the bag's /tf_static
  // base_link -> depth frame, else --base-to-camera with camera_link -> optical frame.
  void chooseMount(const std::map<std::string, std::string>& types)
  {
    for (const rosbag::MessageInstance& message : rosbag::View(bag_, rosbag::TopicQuery(result_.depth_topic)))
    {
      if (const sensor_msgs::ImageConstPtr depth = message.instantiate<sensor_msgs::Image>())
        result_.camera_frame = withoutLeadingSlash(depth->header.frame_id);
      else if (const sensor_msgs::CompressedImageConstPtr depth = message.instantiate<sensor_msgs::CompressedImage>())
        result_.camera_frame = withoutLeadingSlash(depth->header.frame_id);
      else
        continue;
      break;
    }
    const std::string base = "base_link";
    Isometry T_base_camera;
    if (!options_.base_to_camera_given && bagStaticTransform(types, base, result_.camera_frame, &T_base_camera))
    {
      result_.T_map_first_camera = T_base_camera;
      result_.mount_source = "bag /tf_static";
    }
    else
    {
      bool known = false;
      result_.T_map_first_camera = fromXyzYpr(options_.base_to_camera) * cameraLinkToOptical(result_.camera_frame, &known);
      result_.mount_source = options_.base_to_camera_given ? "--base-to-camera" : "default --base-to-camera";
      if (!known)
        std::fprintf(stderr, "map_bag: warning: depth frame '%s' is neither camera_rgb_optical_frame nor "
                             "camera_depth_optical_frame: placed at camera_link with the optical rotation\n",
                     result_.camera_frame.c_str());
    }
    const Eigen::Vector3d t = result_.T_map_first_camera.translation();
    std::fprintf(stderr, "map_bag: map frame: base_link at the first frame (z up); mount base_link -> %s from %s: "
                         "%.3f %.3f %.3f m\n",
                 result_.camera_frame.c_str(), result_.mount_source.c_str(), t.x(), t.y(), t.z());
  }

  // parent -> child composed from the bag's /tf_static, walking up from the child.
  bool bagStaticTransform(const std::map<std::string, std::string>& types, const std::string& parent,
                          const std::string& child, Isometry* T_parent_child)
  {
    const auto tf_static = types.find("/tf_static");
    if (tf_static == types.end() || tf_static->second != "tf2_msgs/TFMessage") return false;
    std::map<std::string, geometry_msgs::TransformStamped> up;  // child -> its transform from its parent
    for (const rosbag::MessageInstance& message : rosbag::View(bag_, rosbag::TopicQuery("/tf_static")))
      if (const tf2_msgs::TFMessageConstPtr transforms = message.instantiate<tf2_msgs::TFMessage>())
        for (const geometry_msgs::TransformStamped& transform : transforms->transforms)
          up[withoutLeadingSlash(transform.child_frame_id)] = transform;
    Isometry T = Isometry::Identity();
    std::string frame = child;
    for (size_t depth = 0; frame != parent; ++depth)
    {
      const auto link = up.find(frame);
      if (link == up.end() || depth > up.size()) return false;
      T = tf2::transformToEigen(link->second) * T;
      frame = withoutLeadingSlash(link->second.header.frame_id);
    }
    *T_parent_child = T;
    return true;
  }

  // The ground truth for the ATE: --groundtruth, else the bag's world -> camera_groundtruth.
  void readGroundTruth(const std::map<std::string, std::string>& types)
  {
    if (!options_.groundtruth.empty())
    {
      result_.groundtruth = readTumTrajectory(options_.groundtruth);
      result_.groundtruth_source = options_.groundtruth;
      return;
    }
    const auto tf = types.find("/tf");
    if (tf == types.end() || tf->second != "tf2_msgs/TFMessage") return;
    for (const rosbag::MessageInstance& message : rosbag::View(bag_, rosbag::TopicQuery("/tf")))
    {
      const tf2_msgs::TFMessageConstPtr transforms = message.instantiate<tf2_msgs::TFMessage>();
      if (!transforms) continue;
      for (const geometry_msgs::TransformStamped& transform : transforms->transforms)
        if (transform.child_frame_id == "camera_groundtruth")
          result_.groundtruth.push_back({transform.header.stamp.toSec(), tf2::transformToEigen(transform)});
    }
    if (!result_.groundtruth.empty()) result_.groundtruth_source = options_.bag + " /tf camera_groundtruth";
  }

  static constexpr double kMemoryInterval = 15.0;  // s of bag time between memory lines

  void recordMemory(double stamp)
  {
    if (result_.memory.empty()) first_stamp_ = stamp;
    MemorySample sample;
    sample.seconds = stamp - first_stamp_;
    sample.frames = result_.frames.size();
    const VoxelMap& map = pipeline_.map();
    const KeyframeMapper& mapper = pipeline_.mapper();
    sample.map_points = map.size();
    sample.map_bytes = map.bytes();
    sample.map_keyframes = map.keyframes().size();
    sample.graph_keyframes = mapper.size();
    sample.kept_keyframes = mapper.loopClosure().keptSize();
    sample.graph_nodes = mapper.loopClosure().graph().activeSize();
    sample.graph_edges = mapper.loopClosure().graph().edges().size();
    sample.loop_closure_bytes = mapper.bytes();
    sample.resident_bytes = residentBytes();
    result_.memory.push_back(sample);
    char text[320];
    std::snprintf(text, sizeof(text),
                  "map_bag: memory at %.0f s (%zu frames): map %zu points, %.1f MB, %zu keyframes; pose graph %zu "
                  "keyframes (%zu revisits; %zu nodes, %zu edges optimized), loop closure %.1f MB; resident %.0f MB",
                  sample.seconds, sample.frames, sample.map_points, sample.map_bytes / 1e6, sample.map_keyframes,
                  sample.graph_keyframes, sample.graph_keyframes - sample.map_keyframes, sample.graph_nodes,
                  sample.graph_edges, sample.loop_closure_bytes / 1e6, sample.resident_bytes / 1e6);
    progress_->message(text);
  }

  void recordLoopClosure(const KeyframeInsertion& keyframe, double stamp)
  {
    if (!keyframe.inserted) return;
    const LoopClosureUpdate& update = keyframe.loop_closure;
    const LoopClosure& loops = pipeline_.mapper().loopClosure();
    for (const LoopCheck& check : update.checks)
    {
      result_.loops.check_ms.push_back(check.time_ms);
      char text[256];
      std::snprintf(text, sizeof(text),
                    "map_bag: keyframe %zu (%.3f s) vs %zu (%.3f s): %s (FBR %d inliers; ICP fitness %.2f, rms %.4f m; "
                    "correction %.3f m, %.2f deg)",
                    check.query, loops.stamp(check.query), check.candidate, loops.stamp(check.candidate),
                    check.accepted ? "loop closed" : check.reason.c_str(),
                    check.fbr.inliers, check.icp.fitness, check.icp.rms, check.correction, check.correction_deg);
      if (check.accepted || verbose_loops_) progress_->message(text);
    }
    if (!update.checks.empty()) result_.loops.keyframe_ms.push_back(update.check_ms);
    if (update.loops_closed > 0) result_.loops.optimize_ms.push_back(update.optimize_ms);
    if (keyframe.rebuilt) result_.loops.rebuild_ms.push_back(keyframe.rebuild_ms);
    if (!keyframe.reason.empty()) warn("keyframe " + std::to_string(stamp) + ": " + keyframe.reason);
  }

  // Raw sensor_msgs/Image, or CompressedImage as image_transport's plugins record it.
  static bool isImage(const std::map<std::string, std::string>& types, const std::string& topic)
  {
    const auto found = types.find(topic);
    return found != types.end() && (found->second == "sensor_msgs/Image" || found->second == "sensor_msgs/CompressedImage");
  }

  std::string chooseDepthTopic(const std::map<std::string, std::string>& types) const
  {
    if (!options_.depth_topic.empty())
    {
      if (!isImage(types, options_.depth_topic))
        throw std::runtime_error(options_.bag + ": no sensor_msgs/Image or CompressedImage topic " +
                                 options_.depth_topic + imageTopics(types));
      return options_.depth_topic;
    }
    for (const char* topic : {"/camera/depth/image_raw", "/camera/depth/image", "/camera/depth/image_raw/compressedDepth",
                              "/camera/depth/image/compressedDepth"})
      if (isImage(types, topic)) return topic;
    throw std::runtime_error(options_.bag + ": no depth topic (/camera/depth/image_raw or /camera/depth/image, raw "
                             "or /compressedDepth); choose one with --depth-topic" + imageTopics(types));
  }

  // --rgb-topic, else its compressed one; by default also the driver's image_raw compressed.
  std::string chooseColorTopic(const std::map<std::string, std::string>& types) const
  {
    std::vector<std::string> candidates = {options_.rgb_topic, options_.rgb_topic + "/compressed"};
    if (!options_.rgb_topic_given) candidates.push_back("/camera/rgb/image_raw/compressed");
    for (const std::string& topic : candidates)
      if (isImage(types, topic)) return topic;
    return "";
  }

  // The message as a raw image, decoded when compressed; nullptr when it is neither. A
  // compressed image that cannot be decoded gives an image with its header alone and `problem`.
  static sensor_msgs::ImageConstPtr imageOf(const rosbag::MessageInstance& message, std::string* problem)
  {
    if (sensor_msgs::ImageConstPtr image = message.instantiate<sensor_msgs::Image>()) return image;
    const sensor_msgs::CompressedImageConstPtr compressed = message.instantiate<sensor_msgs::CompressedImage>();
    if (!compressed) return nullptr;
    try
    {
      return decodeCompressedImage(*compressed);
    }
    catch (const CompressedImageError& error)
    {
      *problem = error.what();
      auto header_only = boost::make_shared<sensor_msgs::Image>();
      header_only->header = compressed->header;
      return header_only;
    }
  }

  static std::string imageTopics(const std::map<std::string, std::string>& types)
  {
    std::string list;
    for (const auto& entry : types)
      if (entry.second == "sensor_msgs/Image" || entry.second == "sensor_msgs/CompressedImage")
        list += (list.empty() ? "" : ", ") + entry.first;
    return list.empty() ? " (the bag has no image topic)" : " (image topics: " + list + ")";
  }

  void warn(const std::string& text)
  {
    // The first few, then a sample: a bag full of bad frames should not bury the progress.
    ++warnings_;
    if (warnings_ <= 5 || warnings_ % 100 == 0)
      progress_->message("map_bag: " + text + (warnings_ == 5 ? " (further warnings: every 100th)" : ""));
  }

  sensor_msgs::ImageConstPtr colorNear(const ros::Time& stamp) const
  {
    sensor_msgs::ImageConstPtr best;
    double best_delay = settings_.max_color_delay;
    for (const auto& color : colors_)
    {
      const double delay = std::abs((color->header.stamp - stamp).toSec());
      if (delay <= best_delay) best = color, best_delay = delay;
    }
    return best;
  }

  void processFrame(const sensor_msgs::Image& depth, const ros::Time& bag_time, const std::string& decode_problem)
  {
    FrameStats stats;
    // Some recorders leave the header stamp at zero; the bag's receive time is then the best guess.
    const ros::Time stamp = depth.header.stamp.isZero() ? bag_time : depth.header.stamp;
    stats.stamp = stamp.toSec();
    stats.map_points = pipeline_.map().size();

    std::string problem = decode_problem;
    DepthImageView view;
    ImageStorage depth_pixels, color_pixels;
    if (problem.empty()) problem = toDepthImageView(depth, &view, &depth_pixels);
    if (problem.empty() && !info_) problem = "no camera_info yet";

    if (problem.empty())
    {
      ColorImageView color_view;
      const sensor_msgs::ImageConstPtr color = settings_.use_color ? colorNear(depth.header.stamp) : nullptr;
      const bool color_ok = color && toColorImageView(*color, &color_view, &color_pixels).empty();
      const PipelineFrameResult frame =
          pipeline_.process(view, toIntrinsics(*info_), color_ok ? &color_view : nullptr, stats.stamp);
      stats.times = frame.times;
      if (frame.skipped)
        problem = frame.reason;
      else
      {
        const RegistrationResult& registration = frame.odometry.registration;
        stats.tracked = frame.odometry.tracked;
        stats.inliers = registration.inliers;
        stats.fitness = registration.fitness;
        stats.converged = registration.converged;
        stats.map_points = pipeline_.map().size();
        if (frame.odometry.restarted)
          warn("time went backwards at " + std::to_string(stats.stamp) + ": odometry and map restarted");
        if (!stats.tracked) warn("frame " + std::to_string(stats.stamp) + " lost: " + frame.odometry.reason);
        recordLoopClosure(frame.keyframe, stats.stamp);
      }
    }
    if (!problem.empty())
    {
      stats.skipped = true;
      warn("frame " + std::to_string(stats.stamp) + " skipped: " + problem);
    }
    if (!stats.tracked) ++lost_;
    result_.frames.push_back(stats);
    if (result_.memory.empty() || stats.stamp - first_stamp_ - result_.memory.back().seconds >= kMemoryInterval)
      recordMemory(stats.stamp);
    progress_->update(result_.frames.size(), lost_);
  }

  const Options& options_;
  const Settings& settings_;
  MappingPipeline pipeline_;
  rosbag::Bag bag_;
  ros::Time begin_, end_;
  std::vector<std::string> topics_;
  bool use_color_ = false;
  std::string rgb_topic_;  // the bag's color topic, raw or compressed; empty: none
  RunResult result_;
  double first_stamp_ = 0.0;  // of the first frame, for the memory lines
  std::unique_ptr<Progress> progress_;
  sensor_msgs::CameraInfoConstPtr info_;
  std::deque<sensor_msgs::ImageConstPtr> colors_;
  size_t lost_ = 0;
  size_t warnings_ = 0;
  bool verbose_loops_ = std::getenv("MAP_BAG_VERBOSE_LOOPS") != nullptr;
};

// ---- Output ---------------------------------------------------------------------------------

void makeDirectories(const std::string& path)
{
  for (size_t slash = path.find('/', 1);; slash = path.find('/', slash + 1))
  {
    const std::string prefix = path.substr(0, slash);
    if (!prefix.empty() && ::mkdir(prefix.c_str(), 0777) != 0 && errno != EEXIST)
      throw std::runtime_error(prefix + ": cannot create directory: " + std::strerror(errno));
    if (slash == std::string::npos) break;
  }
  struct stat info;
  if (::stat(path.c_str(), &info) != 0 || !S_ISDIR(info.st_mode))
    throw std::runtime_error(path + ": not a directory");
}

// Writes through `write(temporary_path)`, then renames: readers see the old file or the new one.
void writeAtomically(const std::string& path, const std::function<void(const std::string&)>& write)
{
  const std::string temporary = path + ".tmp";
  try
  {
    write(temporary);
    if (std::rename(temporary.c_str(), path.c_str()) != 0)
      throw std::runtime_error(path + ": cannot rename " + temporary + ": " + std::strerror(errno));
  }
  catch (...)
  {
    std::remove(temporary.c_str());
    throw;
  }
}

void writeText(const std::string& path, const std::string& text)
{
  std::ofstream out(path, std::ios::binary);
  out << text;
  out.close();
  if (!out) throw std::runtime_error(path + ": write failed: " + std::strerror(errno));
}

void writeMap(const std::string& path, const VoxelMap& map, const Isometry& T_map_first_camera)
{
  const Cloud::Ptr cloud = map.toCloud();
  pcl::transformPointCloud(*cloud, *cloud, T_map_first_camera.matrix().cast<float>());
  if (cloud->empty())
  {
    // PCL refuses to write an empty cloud; a header with zero points is still a valid PCD.
    writeText(path, pcl::PCDWriter::generateHeader<Point>(*cloud, 0) + "DATA binary\n");
    return;
  }
  if (pcl::io::savePCDFileBinary(path, *cloud) != 0) throw std::runtime_error(path + ": cannot write the map");
}

std::string statsCsv(const std::vector<FrameStats>& frames)
{
  std::string csv = "stamp,time_ms,inliers,fitness,converged,map_points\n";
  char line[160];
  for (const FrameStats& frame : frames)
  {
    std::snprintf(line, sizeof(line), "%.6f,%.3f,%d,%.4f,%d,%zu\n", frame.stamp, frame.times.total, frame.inliers,
                  frame.fitness, frame.converged ? 1 : 0, frame.map_points);
    csv += line;
  }
  return csv;
}

double median(std::vector<double> values)
{
  if (values.empty()) return 0.0;
  const size_t middle = values.size() / 2;
  std::nth_element(values.begin(), values.begin() + middle, values.end());
  const double upper = values[middle];
  if (values.size() % 2 == 1) return upper;
  return 0.5 * (upper + *std::max_element(values.begin(), values.begin() + middle));
}

// The trajectories against the ground truth.
struct Accuracy
{
  bool available = false;
  std::string problem;  // why not, when there is ground truth
  size_t matches = 0;
  double ate_rmse = 0.0;
  double ate_max = 0.0;
  double odometry_ate_rmse = 0.0;
};

Accuracy evaluate(const RunResult& run)
{
  Accuracy accuracy;
  if (run.groundtruth.empty()) return accuracy;
  try
  {
    const AteResult ate = computeAte(run.groundtruth, run.trajectory);
    accuracy.matches = ate.matches.size();
    accuracy.ate_rmse = ate.rmse;
    accuracy.ate_max = ate.max;
    accuracy.odometry_ate_rmse = computeAte(run.groundtruth, run.odometry_trajectory).rmse;
    accuracy.available = true;
  }
  catch (const std::exception& error)
  {
    accuracy.problem = error.what();
  }
  return accuracy;
}

double mean(const std::vector<double>& values)
{
  return values.empty() ? 0.0 : std::accumulate(values.begin(), values.end(), 0.0) / values.size();
}

double maximum(const std::vector<double>& values)
{
  return values.empty() ? 0.0 : *std::max_element(values.begin(), values.end());
}

struct Summary
{
  size_t frames = 0;
  size_t tracked = 0;
  size_t skipped = 0;
  double fps = 0.0;
  double ms_mean = 0.0;
  double ms_median = 0.0;
  double ms_max = 0.0;
};

constexpr int kExitLostTrack = 3;

// What to try when most frames were lost: the motion between frames is beyond the odometry's reach
// (hand-held data, a low frame rate), or the frames hold nothing it can track (depth in other units).
std::string lostTrackAdvice(const Options& options, const Settings& settings, const Summary& summary)
{
  std::string advice = "map_bag: only " + std::to_string(summary.tracked) + " of " + std::to_string(summary.frames) +
                       " frames tracked (method " + toString(settings.pipeline.odometry.method) + ")";
  if (summary.skipped > 0)
    advice += ", " + std::to_string(summary.skipped) + " skipped before registration";
  advice += ". What helps:\n";
  if (settings.pipeline.odometry.method != RegistrationMethod::FbrIcp)
    advice += "  --method fbr_icp    feature matching gives ICP its start when the camera moves far between frames\n";
  if (options.config.find("handheld.yaml") == std::string::npos)
    advice += "  --config $(rospack find kinect_mapping)/config/handheld.yaml\n"
              "                      the settings for hand-held data with steps of decimetres and tens of degrees\n";
  if (summary.skipped > 0 || summary.tracked == 0)
    advice += "  check the depth's units: frames skipped or never tracked often mean a wrong depth scale\n"
              "  (tum_to_bag --depth-scale: 1000 for millimetres, 5000 for TUM's unit)\n";
  return advice;
}

Summary summarize(const RunResult& run)
{
  Summary summary;
  summary.frames = run.frames.size();
  std::vector<double> totals;
  for (const FrameStats& frame : run.frames)
  {
    summary.tracked += frame.tracked ? 1 : 0;
    summary.skipped += frame.skipped ? 1 : 0;
    totals.push_back(frame.times.total);
  }
  if (!totals.empty())
  {
    summary.ms_mean = std::accumulate(totals.begin(), totals.end(), 0.0) / totals.size();
    summary.ms_median = median(totals);
    summary.ms_max = *std::max_element(totals.begin(), totals.end());
  }
  summary.fps = run.wall_seconds > 0.0 ? summary.frames / run.wall_seconds : 0.0;
  return summary;
}

std::string summaryJson(const Options& options, const Settings& settings, const RunResult& run,
                        const Summary& summary, const VoxelMap& map, const Accuracy& accuracy)
{
  // Stage medians over the frames that ran the whole chain; a skipped frame stops early.
  std::map<std::string, std::vector<double>> stages;
  for (const FrameStats& frame : run.frames)
  {
    if (frame.skipped) continue;
    stages["depth_to_cloud"].push_back(frame.times.depth_to_cloud);
    stages["downsample"].push_back(frame.times.downsample);
    stages["features"].push_back(frame.times.features);
    stages["registration"].push_back(frame.times.registration);
    stages["map"].push_back(frame.times.map);
  }
  std::ostringstream json;
  json.precision(6);
  json << "{\n"
       << "  \"bag\": " << jsonString(options.bag) << ",\n"
       << "  \"depth_topic\": " << jsonString(run.depth_topic) << ",\n"
       << "  \"camera_frame\": " << jsonString(run.camera_frame) << ",\n"
       << "  \"mount_source\": " << jsonString(run.mount_source) << ",\n"
       << "  \"use_color\": " << (settings.use_color ? "true" : "false") << ",\n"
       << "  \"method\": " << jsonString(toString(settings.pipeline.odometry.method)) << ",\n"
       << "  \"frames\": " << summary.frames << ",\n"
       << "  \"frames_in_bag\": " << run.total << ",\n"
       << "  \"tracked\": " << summary.tracked << ",\n"
       << "  \"failures\": " << summary.frames - summary.tracked << ",\n"
       << "  \"skipped\": " << summary.skipped << ",\n"
       << "  \"interrupted\": " << (run.interrupted ? "true" : "false") << ",\n"
       << "  \"wall_seconds\": " << run.wall_seconds << ",\n"
       << "  \"fps\": " << summary.fps << ",\n"
       << "  \"ms_per_frame_mean\": " << summary.ms_mean << ",\n"
       << "  \"ms_per_frame_median\": " << summary.ms_median << ",\n"
       << "  \"ms_per_frame_max\": " << summary.ms_max << ",\n"
       << "  \"stage_ms_median\": {";
  const char* const kStages[] = {"depth_to_cloud", "downsample", "features", "registration", "map"};
  for (size_t i = 0; i < 5; ++i)
    json << (i ? ", " : "") << "\"" << kStages[i] << "\": " << median(stages[kStages[i]]);
  json << "},\n"
       << "  \"map_points\": " << map.size() << ",\n"
       << "  \"map_bytes\": " << map.bytes() << ",\n"
       << "  \"keyframes\": " << map.keyframes().size() << ",\n";
  if (!run.memory.empty())
  {
    const MemorySample& last = run.memory.back();
    json << "  \"graph_keyframes\": " << last.graph_keyframes << ",\n"
         << "  \"revisits\": " << last.graph_keyframes - last.map_keyframes << ",\n"
         << "  \"graph_nodes\": " << last.graph_nodes << ",\n"
         << "  \"graph_edges\": " << last.graph_edges << ",\n"
         << "  \"loop_closure_bytes\": " << last.loop_closure_bytes << ",\n"
         << "  \"memory\": [";
    for (size_t i = 0; i < run.memory.size(); ++i)
    {
      const MemorySample& m = run.memory[i];
      json << (i ? ",\n    " : "\n    ") << "{\"seconds\": " << m.seconds << ", \"frames\": " << m.frames
           << ", \"map_points\": " << m.map_points << ", \"map_bytes\": " << m.map_bytes
           << ", \"map_keyframes\": " << m.map_keyframes << ", \"graph_keyframes\": " << m.graph_keyframes
           << ", \"graph_nodes\": " << m.graph_nodes << ", \"graph_edges\": " << m.graph_edges
           << ", \"loop_closure_bytes\": " << m.loop_closure_bytes << ", \"resident_bytes\": " << m.resident_bytes
           << "}";
    }
    json << "\n  ],\n";
  }
  const LoopStats& loops = run.loops;
  json << "  \"loop_closure\": " << (settings.pipeline.loop_closure.enabled ? "true" : "false") << ",\n"
       << "  \"loops_closed\": " << loops.loops_closed << ",\n"
       << "  \"loop_checks\": " << loops.check_ms.size() << ",\n"
       << "  \"loop_check_ms_mean\": " << mean(loops.check_ms) << ",\n"
       << "  \"loop_check_ms_max\": " << maximum(loops.check_ms) << ",\n"
       << "  \"loop_keyframe_ms_mean\": " << mean(loops.keyframe_ms) << ",\n"
       << "  \"loop_optimize_ms_mean\": " << mean(loops.optimize_ms) << ",\n"
       << "  \"loop_optimize_ms_max\": " << maximum(loops.optimize_ms) << ",\n"
       << "  \"map_rebuilds\": " << loops.rebuild_ms.size() << ",\n"
       << "  \"map_rebuild_ms_max\": " << maximum(loops.rebuild_ms);
  if (accuracy.available)
    json << ",\n  \"groundtruth\": " << jsonString(run.groundtruth_source) << ",\n"
         << "  \"ate_matches\": " << accuracy.matches << ",\n"
         << "  \"ate_rmse\": " << accuracy.ate_rmse << ",\n"
         << "  \"ate_max\": " << accuracy.ate_max << ",\n"
         << "  \"ate_odometry_rmse\": " << accuracy.odometry_ate_rmse;
  json << "\n}\n";
  return json.str();
}
}  // namespace

int main(int argc, char** argv)
{
  Options options;
  if (!parseCommandLine("map_bag", argc, argv, parseOptions, &options)) return 2;
  try
  {
    const Settings settings = loadSettings(options);
    BagMapper mapper(options, settings);
    mapper.open();
    makeDirectories(options.output);
    installInterruptHandler();
    const RunResult run = mapper.run();
    const Summary summary = summarize(run);
    const Accuracy accuracy = evaluate(run);
    if (!accuracy.problem.empty())
      std::fprintf(stderr, "map_bag: warning: no ATE against %s: %s\n", run.groundtruth_source.c_str(),
                   accuracy.problem.c_str());
    const VoxelMap& map = mapper.pipeline().map();

    const std::string dir = options.output + "/";
    writeAtomically(dir + "map.pcd", [&](const std::string& path) { writeMap(path, map, run.T_map_first_camera); });
    writeAtomically(dir + "trajectory.txt",
                    [&](const std::string& path) { writeTumTrajectory(path, run.trajectory); });
    writeAtomically(dir + "stats.csv", [&](const std::string& path) { writeText(path, statsCsv(run.frames)); });
    writeAtomically(dir + "summary.json", [&](const std::string& path) {
      writeText(path, summaryJson(options, settings, run, summary, map, accuracy));
    });

    std::printf("map_bag: %zu frames%s, %zu tracked (%zu lost), %.1f fps, %.1f ms/frame median, map %zu points\n"
                "map_bag: wrote %smap.pcd, trajectory.txt, stats.csv, summary.json\n",
                summary.frames, run.interrupted ? " (interrupted)" : "", summary.tracked,
                summary.frames - summary.tracked, summary.fps, summary.ms_median, map.size(), dir.c_str());
    if (settings.pipeline.loop_closure.enabled)
      std::printf("map_bag: loop closure: %zu loops closed, %zu candidates checked (%.1f ms each, mean), "
                  "%.1f ms per optimization (mean)\n",
                  run.loops.loops_closed, run.loops.check_ms.size(), mean(run.loops.check_ms),
                  mean(run.loops.optimize_ms));
    else
      std::printf("map_bag: loop closure: off (--no-loop-closure)\n");
    if (accuracy.available)
      std::printf("map_bag: ATE rmse %.4f m, max %.4f m over %zu frames (odometry alone: rmse %.4f m)\n",
                  accuracy.ate_rmse, accuracy.ate_max, accuracy.matches, accuracy.odometry_ate_rmse);
    if (run.interrupted) return 130;
    if (2 * summary.tracked < summary.frames)
    {
      std::fflush(stdout);
      std::fputs(lostTrackAdvice(options, settings, summary).c_str(), stderr);
      return kExitLostTrack;
    }
    return 0;
  }
  catch (const std::exception& error)
  {
    std::fprintf(stderr, "map_bag: %s\n", error.what());
    return 1;
  }
}
