#pragma once
// The nodelets' parameters: a node handle's private namespace as a ParameterSource.
#include <functional>
#include <string>
#include <vector>

#include <ros/node_handle.h>

#include <kinect_mapping/parameters.h>

namespace kinect_mapping
{
/// The parameters under `nh`'s namespace, as the core's parameter readers take them. With
/// `former`, the namespace of a node's former name, names not set under `nh` are read there.
class RosParameters : public ParameterSource
{
public:
  explicit RosParameters(const ros::NodeHandle& nh) : nh_(nh) {}
  RosParameters(const ros::NodeHandle& nh, const ros::NodeHandle& former) : nh_(nh), former_(former), renamed_(true) {}
  bool get(const std::string& name, double* value) const override { return find(name, value); }
  bool get(const std::string& name, int* value) const override { return find(name, value); }
  bool get(const std::string& name, bool* value) const override { return find(name, value); }
  bool get(const std::string& name, std::string* value) const override { return find(name, value); }
  bool get(const std::string& name, std::vector<double>* value) const override { return find(name, value); }

private:
  template <typename T>
  bool find(const std::string& name, T* value) const
  {
    return nh_.getParam(name, *value) || (renamed_ && former_.getParam(name, *value));
  }
  ros::NodeHandle nh_;
  ros::NodeHandle former_;
  bool renamed_ = false;
};

/// A renamed nodelet's parameters: its private namespace `pnh`, and when the namespace of its
/// former name beside it (`former_name` under `nh`) holds parameters, that one for the names
/// not set in `pnh`, which `warn` is told. Launch files and configurations written for the
/// former name keep working.
inline RosParameters renamedNodeletParameters(const ros::NodeHandle& nh, const ros::NodeHandle& pnh,
                                              const std::string& former_name,
                                              const std::function<void(const std::string&)>& warn)
{
  const ros::NodeHandle former(nh, former_name);
  if (former.getNamespace() == pnh.getNamespace() || !nh.hasParam(former_name)) return RosParameters(pnh);
  warn("Reading the parameters under " + former.getNamespace() + " that " + pnh.getNamespace() +
       " does not set: " + former_name + " is the former name of this nodelet's section; rename it");
  return RosParameters(pnh, former);
}
}  // namespace kinect_mapping
