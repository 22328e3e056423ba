#pragma once
// The image topics the master knows, for a warning that names what a silent input could be remapped to.
#include <string>

#include <ros/master.h>

namespace kinect_mapping
{
/// The sensor_msgs/Image topics published but `except`, comma-separated; "none" without any.
inline std::string publishedImageTopics(const std::string& except)
{
  std::string images;
  ros::master::V_TopicInfo topics;
  if (ros::master::getTopics(topics))
    for (const ros::master::TopicInfo& topic : topics)
      if (topic.datatype == "sensor_msgs/Image" && topic.name != except)
        images += (images.empty() ? "" : ", ") + topic.name;
  return images.empty() ? "none" : images;
}
}  // namespace kinect_mapping
