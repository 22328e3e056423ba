#include "options.h"

#include "../command_line.h"

namespace kinect_mapping
{
namespace bench
{
namespace fbr
{
namespace
{
const char* const kUsage =
    "Usage: bench_fbr [--data DIR] [--out FILE.md] [--quick] [--section N]\n"
    "\n"
    "Feature-based registration on real Kinect pairs and simulated pairs: the paper's Tables 1-3 (time per\n"
    "pair and correspondences surviving RANSAC, for voxel 5, 7 and 10 mm x NARF, PFH and FPFH) with our\n"
    "implementation and the paper's PCL recipe side by side; rotation / translation error and success rate\n"
    "per method, also for PCL's SampleConsensusPrerejective and Open3D's FPFH + RANSAC (when built with\n"
    "it); odometry with icp and fbr_icp on a simulated sequence at a fifth of its frames; and wide\n"
    "baselines (real and simulated pairs 1-2 s apart, unrelated scenes) with each method's precision, how\n"
    "often its \"converged\" is right. Prints markdown.\n"
    "\n";
}  // namespace

Options parseOptions(int argc, char** argv)
{
  Options options;
  CommandLine(kUsage,
              {Flag::text("--data", "DIR", "the real captures (default: ../shared/data)", &options.data),
               Flag::text("--out", "FILE.md", "also write the markdown there", &options.out),
               Flag::toggle("--quick", "fewer pairs and frames (a smoke run)", &options.quick),
               Flag::custom("--section", "N", "run only section N (0-4)",
                            [&](const char* value) {
                              const double n = numberFlag("--section", value);
                              if (!(n >= 0 && n <= 4 && n == static_cast<int>(n)))
                                throw UsageError("--section must be 0, 1, 2, 3 or 4");
                              options.section = static_cast<int>(n);
                            })},
              "", 17)
      .parse(argc, argv);
  return options;
}
}  // namespace fbr
}  // namespace bench
}  // namespace kinect_mapping
