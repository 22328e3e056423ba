#include "options.h"

#include "../command_line.h"
#include "convergence.h"

namespace kinect_mapping
{
namespace bench
{
namespace registration
{
namespace
{
const char* const kUsage =
    "Usage: bench_registration [--data DIR] [--out FILE.md] [options]\n"
    "\n"
    "Registers the same pairs with our ICP (point_to_plane, generalized), PCL's ICP, ICP with normals and\n"
    "GICP, and Open3D's point-to-plane ICP (when built with it); prints markdown tables of time, error\n"
    "against ground truth and success rate per pair set, then per-stage timing of the odometry path.\n"
    "\n"
    "Options:\n";
}  // namespace

Options parseOptions(int argc, char** argv)
{
  Options options;
  const CommandLine command_line(
      kUsage,
      {Flag::text("--data", "DIR", "the real captures (default: ../shared/data)", &options.data),
       Flag::text("--out", "FILE.md", "also write the markdown there", &options.out),
       Flag::toggle("--quick", "fewer simulated pairs and frames (a smoke run)", &options.quick),
       Flag::number("--voxel", "M",
                    "voxel edge of the Kinect and simulated pairs (default 0.01, the chain's; milk: 0.005)",
                    &options.room_voxel),
       Flag::integer("--iterations", "N", "iteration cap of every method (default 20)", &g_max_iterations, 1),
       Flag::text("--only", "LIST",
                  "comma-separated parts: grabber,pairwise,milk,sim1,sim5,sim15 (pair sets) and odometry\n"
                  "(the per-frame path; default all)",
                  &options.only),
       Flag::integer("--frames", "N",
                     "frames of the simulated loop for the odometry path (default 900, the whole loop; --quick 30)",
                     &options.frames, 2)},
      "", 17);
  command_line.parse(argc, argv);
  return options;
}
}  // namespace registration
}  // namespace bench
}  // namespace kinect_mapping
