#pragma once
// The offline tools' parameters: a YAML file with the sections of config/mapping.yaml as a
// ParameterSource, so a file that configures the nodelets configures the tools the same way.
#include <cstdio>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

#include <yaml-cpp/yaml.h>

#include <kinect_mapping/parameters.h>

namespace kinect_mapping
{
class YamlParameters : public ParameterSource
{
public:
  /// Throws std::runtime_error("path: what") when the file cannot be read or parsed, or its top
  /// level is not a map.
  explicit YamlParameters(const std::string& path) : path_(path)
  {
    try
    {
      root_ = YAML::LoadFile(path);
    }
    catch (const YAML::BadFile&)
    {
      throw std::runtime_error(path + ": cannot open for reading");
    }
    catch (const YAML::Exception& error)
    {
      throw std::runtime_error(path + ":" + std::to_string(error.mark.line + 1) + ": " + error.msg);
    }
    if (!root_.IsMap() && !root_.IsNull())
      throw std::runtime_error(path + ": expected sections (a YAML map) at the top level");
  }

  bool get(const std::string& name, double* value) const override { return scalar(name, value, "a number"); }
  bool get(const std::string& name, int* value) const override { return scalar(name, value, "an integer"); }
  bool get(const std::string& name, bool* value) const override { return scalar(name, value, "true or false"); }
  bool get(const std::string& name, std::string* value) const override { return scalar(name, value, "a string"); }
  bool get(const std::string& name, std::vector<double>* value) const override
  {
    const YAML::Node node = find(name);
    if (!node) return false;
    if (!node.IsSequence())
    {
      problem(name, node, "a list of numbers");
      return false;
    }
    std::vector<double> values;
    for (const YAML::Node& item : node)
    {
      double number;
      if (!item.IsScalar() || !YAML::convert<double>::decode(item, number))
      {
        problem(name, node, "a list of numbers");
        return false;
      }
      values.push_back(number);
    }
    *value = values;
    return true;
  }

  /// Values of the wrong type, one message each ("file:line: name: expected ..."); such a name
  /// reads as unset, so the readers keep its default.
  const std::vector<std::string>& problems() const { return problems_; }

  /// Whether the file sets `name`, a value or a section.
  bool has(const std::string& name) const { return static_cast<bool>(find(name)); }

  /// Leaves of the file that nobody asked for: usually a misspelt name.
  std::vector<std::string> unusedNames() const
  {
    std::vector<std::string> unused;
    collectUnused(root_, "", &unused);
    return unused;
  }

private:
  // yaml-cpp nodes are handles: assigning one writes into the tree it refers to, and a non-const
  // operator[] inserts the key, so the walk rebinds with reset() and looks up through const refs.
  YAML::Node find(const std::string& name) const
  {
    used_.insert(name);
    YAML::Node node = root_;
    size_t begin = 0;
    while (true)
    {
      if (!node.IsMap()) return YAML::Node(YAML::NodeType::Undefined);
      const size_t slash = name.find('/', begin);
      const std::string key = name.substr(begin, slash == std::string::npos ? std::string::npos : slash - begin);
      const YAML::Node& parent = node;
      const YAML::Node child = parent[key];
      if (!child) return YAML::Node(YAML::NodeType::Undefined);
      if (slash == std::string::npos) return child;
      node.reset(child);
      begin = slash + 1;
    }
  }

  template <typename T>
  bool scalar(const std::string& name, T* value, const char* expected) const
  {
    const YAML::Node node = find(name);
    if (!node) return false;
    T decoded;
    if (!node.IsScalar() || !YAML::convert<T>::decode(node, decoded))
    {
      problem(name, node, expected);
      return false;
    }
    *value = decoded;
    return true;
  }

  void problem(const std::string& name, const YAML::Node& node, const char* expected) const
  {
    const std::string text = node.IsScalar()     ? "'" + node.Scalar() + "'"
                             : node.IsSequence() ? std::string("a list")
                             : node.IsMap()      ? std::string("a map")
                                                 : std::string("no value");
    problems_.push_back(path_ + ":" + std::to_string(node.Mark().line + 1) + ": " + name + ": expected " + expected +
                        ", got " + text);
  }

  void collectUnused(const YAML::Node& node, const std::string& prefix, std::vector<std::string>* unused) const
  {
    if (!node.IsMap())
    {
      if (!prefix.empty() && used_.count(prefix) == 0) unused->push_back(prefix);
      return;
    }
    for (const auto& entry : node)
      collectUnused(entry.second, prefix.empty() ? entry.first.Scalar() : prefix + "/" + entry.first.Scalar(), unused);
  }

  std::string path_;
  YAML::Node root_;
  mutable std::set<std::string> used_;
  mutable std::vector<std::string> problems_;
};

/// Names of config/mapping.yaml that only the nodelets read (frames, rates, queues): an offline
/// tool reading a file that sets them is fine.
inline std::set<std::string> nodeletOnlyNames()
{
  return {"depth_to_cloud/queue_size", "odometry/odom_frame",       "odometry/base_frame",
          "odometry/publish_tf",       "map_accumulator/map_frame", "map_accumulator/publish_rate"};
}

/// nodeletOnlyNames() and the color settings of depth_to_cloud, for a tool that decides on color
/// itself.
inline std::set<std::string> nodeletOnlyAndColorNames()
{
  std::set<std::string> names = nodeletOnlyNames();
  names.insert({"depth_to_cloud/use_color", "depth_to_cloud/max_color_delay"});
  return names;
}

/// A tool's verdict on its --config file: throws std::runtime_error listing `problems` (the
/// readers') and the file's own, if any; warns on stderr, as `tool`, of names no reader took but
/// those in `ignored` (what only the nodelets read).
inline void checkConfig(const char* tool, const YamlParameters& yaml, const std::string& path,
                        std::vector<std::string> problems, const std::set<std::string>& ignored)
{
  // The odometry section's former name, which SectionParameters still reads.
  const std::string former = "registration/";
  if (yaml.has("registration"))
    std::fprintf(stderr, "%s: note: %s: the section registration is now called odometry; read under its former name\n",
                 tool, path.c_str());
  problems.insert(problems.end(), yaml.problems().begin(), yaml.problems().end());
  // The nodelets would log these and fall back to defaults; a batch run should not silently run
  // with parameters other than the ones asked for.
  if (!problems.empty())
  {
    std::string message = path + ": invalid parameters:";
    for (const std::string& problem : problems) message += "\n  " + problem;
    throw std::runtime_error(message);
  }
  for (const std::string& name : yaml.unusedNames())
  {
    const bool former_ignored = name.compare(0, former.size(), former) == 0 &&
                                ignored.count("odometry/" + name.substr(former.size())) != 0;
    if (ignored.count(name) == 0 && !former_ignored)
      std::fprintf(stderr, "%s: warning: %s: unknown parameter %s is ignored\n", tool, path.c_str(), name.c_str());
  }
}
}  // namespace kinect_mapping
