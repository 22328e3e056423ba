#include "options.h"

#include <sstream>

#include <kinect_mapping/local_model.h>
#include <kinect_mapping/verified_registration.h>

#include "../bench_common.h"
#include "../command_line.h"
#include "simulated.h"

namespace kinect_mapping
{
namespace bench
{
namespace accuracy
{
namespace
{
const char* const kUsage =
    "Usage: bench_accuracy [--quick] [--frames N] [--step K] [--paths LIST] [--noise-models LIST] [--methods LIST]\n"
    "                      [--local-models LIST] [--photometric-weights LIST] [--color-offset S] [--config FILE.yaml]\n"
    "                      [--data DIR] [--out FILE.md]\n"
    "\n"
    "Accuracy of the mapping chain in one markdown table: the simulated Kinect rendered in-process along\n"
    "each path with each noise model, through the mapping pipeline per registration method with loop\n"
    "closure on and off, against the path's exact poses (ATE, RPE, drift, frames/s, tracking, segments,\n"
    "loops); then the real frames of the data folder as chained-consistency checks (A→C against A→B·B→C).\n"
    "Not a test: frames/s depends on what else the machine is doing.\n"
    "\n"
    "Options:\n";

std::vector<std::string> splitList(const std::string& flag, const std::string& text)
{
  std::vector<std::string> items;
  std::istringstream in(text);
  std::string item;
  while (std::getline(in, item, ','))
    if (!item.empty()) items.push_back(item);
  if (items.empty()) throw UsageError(flag + " expects a comma-separated list, got '" + text + "'");
  return items;
}

std::string joined(const std::vector<std::string>& names)
{
  std::string text;
  for (const std::string& name : names) text += (text.empty() ? "" : ",") + name;
  return text;
}

// A list flag whose every item must be one of `known`.
Flag listFlag(const std::string& name, const std::string& help, const std::vector<std::string>& known,
              const std::vector<std::string>& defaults, std::vector<std::string>* target)
{
  return Flag::custom(name, "LIST",
                      help + " (" + joined(known) + "; default " +
                          (defaults == known ? std::string("all") : joined(defaults)) + ")",
                      [name, known, target](const char* value) {
                        *target = splitList(name, value);
                        for (const std::string& item : *target)
                          if (std::find(known.begin(), known.end(), item) == known.end())
                            throw UsageError(name + ": unknown '" + item + "' (known: " + joined(known) + ")");
                      });
}
}  // namespace

Options parseOptions(int argc, char** argv)
{
  Options options;
  std::vector<std::string> methods;
  for (RegistrationMethod method : benchmarkedMethods()) methods.push_back(toString(method));
  const CommandLine command_line(
      kUsage,
      {Flag::toggle("--quick",
                    "the loop with the camera's default noise model, 60 frames at 30 Hz, loop closure on\n"
                    "only (a smoke run of about 20 s)",
                    &options.quick),
       Flag::integer("--frames", "N", "frames played of each simulated run (default: the whole path)",
                     &options.frames, 2),
       Flag::integer("--step", "K",
                     "play every K-th frame of the 30 Hz camera (default " + std::to_string(kDefaultStep) +
                         ", --quick 1;\n1 = all frames, about " + std::to_string(kDefaultStep) +
                         " times as long)",
                     &options.step, 1),
       listFlag("--paths", "simulated paths", simulatedPathNames(), simulatedPathNames(), &options.paths),
       listFlag("--noise-models", "simulated noise models", noiseModelNames(), defaultNoiseModels(),
                &options.noise_models),
       listFlag("--methods", "registration methods", methods, methods, &options.methods),
       listFlag("--local-models", "the odometry's local models", {"keyframe", "window", "fused"},
                {toString(LocalModelSettings().type)}, &options.local_models),
       Flag::custom("--photometric-weights", "LIST",
                    "icp/photometric_weight values compared (e.g. 0,0.03,0.1); every run then gets the\n"
                    "color images, the real rows only the sequences with color (default: the configured\n"
                    "weight, no color)",
                    [&options](const char* value) {
                      options.photometric_weights.clear();
                      for (const std::string& item : splitList("--photometric-weights", value))
                      {
                        const double weight = numberFlag("--photometric-weights", item.c_str());
                        if (!(weight >= 0.0)) throw UsageError("--photometric-weights: '" + item + "' is negative");
                        options.photometric_weights.push_back(weight);
                      }
                    }),
       Flag::number("--color-offset", "S",
                    "the kinect noise model's color image this long after its depth image (default " +
                        format("%g", KinectSensorSettings().color_offset) + "; 0 = at the\nsame time)",
                    &options.color_offset),
       Flag::text("--config", "FILE.yaml",
                  "parameters every run starts from, the sections of config/mapping.yaml (default: its\n"
                  "values); the flags above still choose the method, local model and weight compared",
                  &options.config),
       Flag::text("--data", "DIR", "the real captures (default: ../shared/data); missing, no real rows",
                  &options.data),
       Flag::text("--out", "FILE.md", "also write the report there", &options.out)},
      "", 24);
  command_line.parse(argc, argv);
  options.command = "bench_accuracy";
  for (int i = 1; i < argc; ++i) options.command += std::string(" ") + argv[i];
  return options;
}
}  // namespace accuracy
}  // namespace bench
}  // namespace kinect_mapping
