#pragma once
// The pipeline's parameters for a run: config/mapping.yaml's sections (--config), then the flags.
#include <kinect_mapping/pipeline.h>

#include "options.h"

namespace kinect_mapping
{
namespace map_bag
{
struct Settings
{
  PipelineSettings pipeline;
  // Read by the depth_to_cloud nodelet itself, not by the core's readers.
  bool use_color = false;
  double max_color_delay = 0.02;
};

/// --config's parameters with the flags over them; throws when the file has invalid ones.
Settings loadSettings(const Options& options);
}  // namespace map_bag
}  // namespace kinect_mapping
