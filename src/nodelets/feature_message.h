#pragma once
// Conversions between the core's FeatureSet and the kinect_mapping/Features message.
#include <pcl_conversions/pcl_conversions.h>

#include <kinect_mapping/Features.h>
#include <kinect_mapping/features.h>

namespace kinect_mapping
{
inline kinect_mapping::FeaturesPtr toMessage(const FeatureSet& features, const pcl::PCLHeader& header)
{
  auto msg = boost::make_shared<kinect_mapping::Features>();
  pcl_conversions::fromPCL(header, msg->header);
  msg->keypoint_type = toString(features.keypoint_type);
  msg->descriptor_type = toString(features.descriptor_type);
  msg->descriptor_size = features.descriptors.cols();
  msg->keypoints.reserve(3 * features.keypoints.size());
  for (const auto& k : features.keypoints) msg->keypoints.insert(msg->keypoints.end(), k.data(), k.data() + 3);
  msg->descriptors.assign(features.descriptors.data(), features.descriptors.data() + features.descriptors.size());
  return msg;
}

/// Null when the message is inconsistent (unknown types, sizes that do not add up).
inline std::shared_ptr<FeatureSet> fromMessage(const kinect_mapping::Features& msg, std::string* error)
{
  auto features = std::make_shared<FeatureSet>();
  if (!parseKeypointType(msg.keypoint_type, &features->keypoint_type) ||
      !parseDescriptorType(msg.descriptor_type, &features->descriptor_type))
  {
    *error = "unknown keypoint or descriptor type '" + msg.keypoint_type + "', '" + msg.descriptor_type + "'";
    return nullptr;
  }
  const size_t count = msg.keypoints.size() / 3;
  if (msg.keypoints.size() % 3 != 0 || msg.descriptors.size() != count * msg.descriptor_size)
  {
    *error = "keypoint and descriptor array sizes do not match";
    return nullptr;
  }
  features->keypoints.resize(count);
  for (size_t i = 0; i < count; ++i)
    features->keypoints[i] = Eigen::Vector3f(msg.keypoints[3 * i], msg.keypoints[3 * i + 1], msg.keypoints[3 * i + 2]);
  features->descriptors =
      Eigen::Map<const FeatureSet::Descriptors>(msg.descriptors.data(), count, msg.descriptor_size);
  return features;
}
}  // namespace kinect_mapping
