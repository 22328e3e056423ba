#pragma once
/// One reader per algorithm's settings, shared by the nodelets (ROS parameters) and the offline
/// tools (YAML files), so every parameter has one name everywhere.
#include <string>
#include <vector>

#include <kinect_mapping/depth_to_cloud.h>
#include <kinect_mapping/downsample.h>
#include <kinect_mapping/features.h>
#include <kinect_mapping/loop_closure.h>
#include <kinect_mapping/normals.h>
#include <kinect_mapping/odometry.h>
#include <kinect_mapping/voxel_map.h>

namespace kinect_mapping
{
/// Where parameters come from. `get` leaves the value untouched and returns false when the name
/// is not set; nested names use '/' ("icp/max_iterations").
class ParameterSource
{
public:
  virtual ~ParameterSource() = default;
  virtual bool get(const std::string& name, double* value) const = 0;
  virtual bool get(const std::string& name, int* value) const = 0;
  virtual bool get(const std::string& name, bool* value) const = 0;
  virtual bool get(const std::string& name, std::string* value) const = 0;
  virtual bool get(const std::string& name, std::vector<double>* value) const = 0;
};

/// The names under `section/` of another source, read as if they were top-level. A renamed
/// section gives its former name too: a name not set under `section/` is then read under
/// `former_section/`, so that configurations written before the rename keep working.
class SectionParameters : public ParameterSource
{
public:
  SectionParameters(const ParameterSource& source, const std::string& section, const std::string& former_section = "")
    : source_(source), prefix_(section + "/"), former_prefix_(former_section.empty() ? "" : former_section + "/")
  {
  }
  bool get(const std::string& name, double* value) const override { return find(name, value); }
  bool get(const std::string& name, int* value) const override { return find(name, value); }
  bool get(const std::string& name, bool* value) const override { return find(name, value); }
  bool get(const std::string& name, std::string* value) const override { return find(name, value); }
  bool get(const std::string& name, std::vector<double>* value) const override { return find(name, value); }

private:
  template <typename T>
  bool find(const std::string& name, T* value) const
  {
    return source_.get(prefix_ + name, value) || (!former_prefix_.empty() && source_.get(former_prefix_ + name, value));
  }
  const ParameterSource& source_;
  std::string prefix_;
  std::string former_prefix_;
};

/// Each reader keeps the defaults for unset names and returns one message per invalid value
/// (which is replaced by its default).
std::vector<std::string> readDepthToCloudSettings(const ParameterSource& source, DepthToCloudSettings* settings);
std::vector<std::string> readDownsampleSettings(const ParameterSource& source, DownsampleSettings* settings);
std::vector<std::string> readNormalSettings(const ParameterSource& source, NormalSettings* settings);
std::vector<std::string> readOrganizedNormalSettings(const ParameterSource& source, OrganizedNormalSettings* settings);
std::vector<std::string> readFeatureSettings(const ParameterSource& source, FeatureSettings* settings);
std::vector<std::string> readOdometrySettings(const ParameterSource& source, OdometrySettings* settings);
std::vector<std::string> readVoxelMapSettings(const ParameterSource& source, VoxelMapSettings* settings);
/// The loop-closure bounds; its registration settings keep what they hold (the odometry's in the
/// pipeline) but for voxel_size and num_threads.
std::vector<std::string> readLoopClosureSettings(const ParameterSource& source, LoopClosureSettings* settings);
}  // namespace kinect_mapping
