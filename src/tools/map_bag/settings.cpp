#include "settings.h"

#include <cstdio>
#include <stdexcept>
#include <string>
#include <vector>

#include "../yaml_parameters.h"

namespace kinect_mapping
{
namespace map_bag
{
Settings loadSettings(const Options& options)
{
  Settings settings;
  if (!options.config.empty())
  {
    const YamlParameters yaml(options.config);
    std::vector<std::string> problems = readPipelineSettings(yaml, &settings.pipeline);
    yaml.get("depth_to_cloud/use_color", &settings.use_color);
    yaml.get("depth_to_cloud/max_color_delay", &settings.max_color_delay);
    checkConfig("map_bag", yaml, options.config, problems, nodeletOnlyNames());
  }
  if (!options.method.empty()) parseRegistrationMethod(options.method, &settings.pipeline.odometry.method);
  if (options.no_loop_closure) settings.pipeline.loop_closure.enabled = false;
  if (options.use_color) settings.use_color = true;
  return settings;
}
}  // namespace map_bag
}  // namespace kinect_mapping
