#pragma once
// The nodelets' parameters: a node handle's private namespace as a ParameterSource.
#include <string>
#include <vector>

#include <ros/node_handle.h>

#include <kinect_mapping/parameters.h>

namespace kinect_mapping
{
/// The parameters under `nh`'s namespace, as the core's parameter readers take them.
class RosParameters : public ParameterSource
{
public:
  explicit RosParameters(const ros::NodeHandle& nh) : nh_(nh) {}
  bool get(const std::string& name, double* value) const override { return nh_.getParam(name, *value); }
  bool get(const std::string& name, int* value) const override { return nh_.getParam(name, *value); }
  bool get(const std::string& name, bool* value) const override { return nh_.getParam(name, *value); }
  bool get(const std::string& name, std::string* value) const override { return nh_.getParam(name, *value); }
  bool get(const std::string& name, std::vector<double>* value) const override { return nh_.getParam(name, *value); }

private:
  ros::NodeHandle nh_;
};
}  // namespace kinect_mapping
