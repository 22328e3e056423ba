// Accuracy benchmark of the mapping chain, one markdown table: the simulated Kinect rendered
// in-process along each of its paths with each noise model, through the mapping pipeline with icp and
// fbr_icp and loop closure on and off, against the path's exact poses; then the real frames of the
// data folder, which have no reliable reference, as chained-consistency checks.
//
// Not a test: frames/s depends on what else the machine is doing. Prints markdown.
#include <algorithm>
#include <cstdio>
#include <ctime>
#include <memory>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include <pcl/console/print.h>

#include "bench_accuracy/open3d_peer.h"
#include "bench_accuracy/options.h"
#include "bench_accuracy/real.h"
#include "bench_accuracy/simulated.h"
#include "bench_accuracy/table.h"
#include "bench_common.h"
#include "command_line.h"
#include "yaml_parameters.h"

using namespace kinect_mapping;
using namespace kinect_mapping::bench;
using namespace kinect_mapping::bench::accuracy;

namespace
{
// At 30 Hz; enough for the first keyframes and a few seconds of RPE windows.
constexpr int kQuickFrames = 60;

std::string commandOutput(const std::string& command)
{
  std::unique_ptr<std::FILE, int (*)(std::FILE*)> pipe(popen(command.c_str(), "r"), pclose);
  if (!pipe) return "";
  std::string text;
  char buffer[256];
  while (std::fgets(buffer, sizeof(buffer), pipe.get())) text += buffer;
  while (!text.empty() && (text.back() == '\n' || text.back() == '\r')) text.pop_back();
  return text;
}

// The checkout this tool was built from: its source file's folder, else the working directory.
std::string gitCommit()
{
  std::string folder = __FILE__;
  folder = folder.substr(0, folder.find_last_of('/') + 1);
  for (const std::string& where : {folder.empty() ? std::string(".") : folder, std::string(".")})
  {
    const std::string git = "git -C '" + where + "' ";
    const std::string commit = commandOutput(git + "rev-parse --short HEAD 2>/dev/null");
    if (commit.empty()) continue;
    // The numbers are of the working tree, which may differ from the commit.
    const bool changed = !commandOutput(git + "status --porcelain --untracked-files=no 2>/dev/null").empty();
    return changed ? commit + " (with uncommitted changes)" : commit;
  }
  return "unknown";
}

std::string now()
{
  const std::time_t t = std::time(nullptr);
  char text[64];
  std::strftime(text, sizeof(text), "%Y-%m-%d %H:%M %Z", std::localtime(&t));
  return text;
}

std::vector<std::string> orAll(const std::vector<std::string>& chosen, const std::vector<std::string>& all)
{
  return chosen.empty() ? all : chosen;
}

std::string legend()
{
  return "Simulated rows: the room of the simulator, every --step-th frame of a 30 Hz camera from the path's "
         "start (the whole path unless --frames or --quick), rendered once per path and noise model and played through "
         "`MappingPipeline` with its default settings (as map_bag and the nodelets run them) but the method and "
         "loop closure. ATE: RMSE and max of the position error after a rigid alignment (trajectory.h), over the "
         "tracked frames of the main trajectory segment, loop-closure corrected. RPE: RMSE over 1 s windows, per "
         "second. frames/s: the pipeline's own time per frame (rendering not counted). Drift: the end-point "
         "position error with both trajectories starting at the first frame, over the path length travelled. "
         "Segments: trajectory segments with a tracked frame (more than 1 after a loss of tracking no loop "
         "joined back). On fast_rotation, which turns in place, the path is short and its drift large by "
         "definition.\n\n"
         "Real rows (no reliable reference poses): for consecutive frames A, B, C, the odometry's registration "
         "(`registerVerified` from the identity with the pipeline's default settings, the call the odometry makes "
         "against its keyframe, without its FBR retry or motion checks) of A→B, B→C and A→C; the last column is "
         "the difference of T_AC and T_AB·T_BC (translation mm / rotation °), whether the registrations verified "
         "or not; tracked / total counts the verified ones. The slambook2 coarse-reference row chains its "
         "consecutive registrations into a trajectory against pose.txt, which is itself only good to 4–11 cm and "
         "1–3°: it shows gross failures, not accuracy.\n";
}
}  // namespace

int main(int argc, char** argv)
{
  Options options;
  if (!parseCommandLine("bench_accuracy", argc, argv, parseOptions, &options)) return 2;
  try
  {
    pcl::console::setVerbosityLevel(pcl::console::L_ERROR);
    const auto run_start = Clock::now();
    const std::vector<std::string> paths = options.quick && options.paths.empty()
                                               ? std::vector<std::string>{simulatedPathNames().front()}
                                               : orAll(options.paths, simulatedPathNames());
    const std::vector<std::string> noise_models = options.quick && options.noise_models.empty()
                                                      ? std::vector<std::string>{quickNoiseModel()}
                                                      : orAll(options.noise_models, defaultNoiseModels());
    std::vector<RegistrationMethod> methods;
    for (const std::string& name : options.methods)
    {
      RegistrationMethod method = RegistrationMethod::Icp;
      parseRegistrationMethod(name, &method);
      methods.push_back(method);
    }
    if (methods.empty()) methods = benchmarkedMethods();

    Playback playback;
    if (!options.config.empty())
    {
      const YamlParameters yaml(options.config);
      checkConfig("bench_accuracy", yaml, options.config, readPipelineSettings(yaml, &playback.settings),
                  nodeletOnlyAndColorNames());
    }
    playback.local_models = {playback.settings.odometry.local_model.type};
    playback.frames = options.frames > 0 ? options.frames : options.quick ? kQuickFrames : 0;
    playback.step = options.step > 0 ? options.step : options.quick ? 1 : kDefaultStep;
    playback.loop_closure_off = !options.quick;
    playback.photometric_weights = options.photometric_weights;
    playback.color_offset = options.color_offset;
    if (!options.local_models.empty()) playback.local_models.clear();
    for (const std::string& name : options.local_models)
    {
      LocalModelType type = LocalModelType::Fused;
      parseLocalModelType(name, &type);
      playback.local_models.push_back(type);
    }
    // The peer runs once, on the loop with the camera's default noise model (or the first one chosen).
    const std::string peer_noise =
        std::find(noise_models.begin(), noise_models.end(), quickNoiseModel()) != noise_models.end()
            ? quickNoiseModel()
            : noise_models.front();
    std::vector<Row> rows;
    for (const std::string& path_name : paths)
      for (const std::string& noise_model : noise_models)
      {
        std::vector<PeerOdometry> peers;
        if (!options.quick && path_name == "loop" && noise_model == peer_noise) peers = open3dPeers();
        const std::vector<Row> more = simulatedRows(path_name, noise_model, methods, playback, peers);
        rows.insert(rows.end(), more.begin(), more.end());
      }
    const std::vector<Row> real = realRows(options.data, methods, playback.settings, options.photometric_weights);
    rows.insert(rows.end(), real.begin(), real.end());

    std::string md = "# Accuracy benchmark\n\n`" + options.command + "`, " + now() + ", commit " + gitCommit() +
                     ", " + std::to_string(std::thread::hardware_concurrency()) + " hardware threads.\n\n" +
                     markdownTable(rows) + "\n" + legend() + "\nTotal run time: " +
                     format("%.0f", millisecondsSince(run_start) / 1000.0) + " s.\n";
    printReport(md, options.out);
    return 0;
  }
  catch (const std::exception& error)
  {
    std::fprintf(stderr, "bench_accuracy: %s\n", error.what());
    return 1;
  }
}
