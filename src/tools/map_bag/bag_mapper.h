#pragma once
// The run: reads the bag's depth, camera_info and color in order and feeds them to the pipeline.
#include <cstdlib>
#include <deque>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <rosbag/bag.h>
#include <rosbag/message_instance.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>

#include <kinect_mapping/pipeline.h>
#include <kinect_mapping/trajectory.h>

#include "options.h"
#include "progress.h"
#include "run_result.h"
#include "settings.h"

namespace kinect_mapping
{
namespace map_bag
{
class BagMapper
{
public:
  BagMapper(const Options& options, const Settings& settings)
    : options_(options), settings_(settings), pipeline_(settings.pipeline)
  {
  }

  /// Checks the bag, its topics and the time range; throws with what is wrong.
  void open();

  /// Maps the bag opened by open(), until its end or an interruption.
  RunResult run();

  const MappingPipeline& pipeline() const { return pipeline_; }

  /// Poses of the pipeline (in the first camera frame) in the map frame.
  Trajectory inMapFrame(Trajectory poses) const;

private:
  void chooseMount(const std::map<std::string, std::string>& types);
  bool bagStaticTransform(const std::map<std::string, std::string>& types, const std::string& parent,
                          const std::string& child, Isometry* T_parent_child);
  void readGroundTruth(const std::map<std::string, std::string>& types);

  static constexpr double kMemoryInterval = 15.0;  // s of bag time between memory lines

  void recordMemory(double stamp);
  void recordLoopClosure(const KeyframeInsertion& keyframe, double stamp);
  static bool isImage(const std::map<std::string, std::string>& types, const std::string& topic);
  std::string chooseDepthTopic(const std::map<std::string, std::string>& types) const;
  std::string chooseColorTopic(const std::map<std::string, std::string>& types) const;
  static sensor_msgs::ImageConstPtr imageOf(const rosbag::MessageInstance& message, std::string* problem);
  static std::string imageTopics(const std::map<std::string, std::string>& types);
  void warn(const std::string& text);
  sensor_msgs::ImageConstPtr colorNear(const ros::Time& stamp) const;
  void processFrame(const sensor_msgs::Image& depth, const ros::Time& bag_time, const std::string& decode_problem);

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
}  // namespace map_bag
}  // namespace kinect_mapping
