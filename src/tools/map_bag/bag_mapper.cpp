#include "bag_mapper.h"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <stdexcept>

#include <sys/stat.h>

#include <boost/make_shared.hpp>
#include <rosbag/view.h>
#include <sensor_msgs/CompressedImage.h>
#include <tf2_eigen/tf2_eigen.h>
#include <tf2_msgs/TFMessage.h>

#include <kinect_mapping/resident_memory.h>
#include <kinect_mapping/ros/compressed_images.h>
#include <kinect_mapping/ros/image_conversions.h>
#include <kinect_mapping/xyz_ypr.h>

#include "interruption.h"

namespace kinect_mapping
{
namespace map_bag
{
namespace
{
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
}  // namespace

void BagMapper::open()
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


RunResult BagMapper::run()
{
  const std::string& correction = settings_.pipeline.depth_to_cloud.depth_correction;
  std::fprintf(stderr, "map_bag: %s: %zu depth images on %s, method %s%s%s%s\n", options_.bag.c_str(), result_.total,
               result_.depth_topic.c_str(), toString(settings_.pipeline.odometry.method).c_str(),
               use_color_ ? ", with color" : "", correction.empty() ? "" : ", depth correction ", correction.c_str());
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
  // The map as the final corrected poses place it, to half a voxel: corrections left below the
  // rebuild tolerance included.
  {
    const auto settle_start = std::chrono::steady_clock::now();
    if (pipeline_.settleMap())
      result_.loops.rebuild_ms.push_back(
          std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - settle_start).count());
  }
  result_.trajectory = inMapFrame(pipeline_.trajectory());
  result_.odometry_trajectory = inMapFrame(pipeline_.odometryTrajectory());
  for (const auto& segment : pipeline_.otherSegments()) result_.other_segments.push_back(inMapFrame(segment.second));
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

Trajectory BagMapper::inMapFrame(Trajectory poses) const
{
  for (StampedPose& pose : poses) pose.pose = result_.T_map_first_camera * pose.pose;
  return poses;
}

// The map frame's pose of the first camera frame (see the file's comment): the bag's /tf_static
// base_link -> depth frame, else --base-to-camera with camera_link -> optical frame.
void BagMapper::chooseMount(const std::map<std::string, std::string>& types)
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
bool BagMapper::bagStaticTransform(const std::map<std::string, std::string>& types, const std::string& parent,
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
void BagMapper::readGroundTruth(const std::map<std::string, std::string>& types)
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

void BagMapper::recordMemory(double stamp)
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

void BagMapper::recordLoopClosure(const KeyframeInsertion& keyframe, double stamp)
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
bool BagMapper::isImage(const std::map<std::string, std::string>& types, const std::string& topic)
{
  const auto found = types.find(topic);
  return found != types.end() && (found->second == "sensor_msgs/Image" || found->second == "sensor_msgs/CompressedImage");
}

std::string BagMapper::chooseDepthTopic(const std::map<std::string, std::string>& types) const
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
std::string BagMapper::chooseColorTopic(const std::map<std::string, std::string>& types) const
{
  std::vector<std::string> candidates = {options_.rgb_topic, options_.rgb_topic + "/compressed"};
  if (!options_.rgb_topic_given) candidates.emplace_back("/camera/rgb/image_raw/compressed");
  for (const std::string& topic : candidates)
    if (isImage(types, topic)) return topic;
  return "";
}


// The message as a raw image, decoded when compressed; nullptr when it is neither. A
// compressed image that cannot be decoded gives an image with its header alone and `problem`.
sensor_msgs::ImageConstPtr BagMapper::imageOf(const rosbag::MessageInstance& message, std::string* problem)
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

std::string BagMapper::imageTopics(const std::map<std::string, std::string>& types)
{
  std::string list;
  for (const auto& entry : types)
    if (entry.second == "sensor_msgs/Image" || entry.second == "sensor_msgs/CompressedImage")
      list += (list.empty() ? "" : ", ") + entry.first;
  return list.empty() ? " (the bag has no image topic)" : " (image topics: " + list + ")";
}

void BagMapper::warn(const std::string& text)
{
  // The first few, then a sample: a bag full of bad frames should not bury the progress.
  ++warnings_;
  if (warnings_ <= 5 || warnings_ % 100 == 0)
    progress_->message("map_bag: " + text + (warnings_ == 5 ? " (further warnings: every 100th)" : ""));
}

sensor_msgs::ImageConstPtr BagMapper::colorNear(const ros::Time& stamp) const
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

void BagMapper::processFrame(const sensor_msgs::Image& depth, const ros::Time& bag_time,
                             const std::string& decode_problem)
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
}  // namespace map_bag
}  // namespace kinect_mapping
