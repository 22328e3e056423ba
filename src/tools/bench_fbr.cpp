// Benchmark of feature-based registration: our keypoints / descriptors / RANSAC against the paper's PCL
// recipe (NARF keypoints on a range image; PFH, FPFH or NARF descriptors; kd-tree correspondences;
// RANSAC rejection; SVD), PCL's SampleConsensusPrerejective and Open3D's FPFH + RANSAC, on real Kinect
// pairs and on simulated pairs with exact ground truth; then odometry with icp and fbr_icp on a
// simulated sequence played at a fifth of its frames.
//
// Not a test: the numbers depend on what else the machine is doing. Prints markdown.
#include <cstdio>
#include <cstdlib>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include <pcl/console/print.h>

#include "bench_common.h"
#include "bench_fbr/accuracy_tables.h"
#include "bench_fbr/inputs.h"
#include "bench_fbr/options.h"
#include "bench_fbr/paper_tables.h"
#include "bench_fbr/sequence_section.h"
#include "bench_fbr/timing_section.h"
#include "bench_fbr/wide_baseline_section.h"
#include "command_line.h"

using namespace kinect_mapping;
using namespace kinect_mapping::bench;
using namespace kinect_mapping::bench::fbr;

int main(int argc, char** argv)
{
  Options options;
  if (!parseCommandLine("bench_fbr", argc, argv, parseOptions, &options)) return 2;
  try
  {
    pcl::console::setVerbosityLevel(pcl::console::L_ERROR);
    const auto run_start = Clock::now();
    std::fprintf(stderr, "bench_fbr: preparing pairs\n");
    SimulatedFrames sim;
    const auto wanted = [&options](int section) { return options.section < 0 || options.section == section; };
    std::vector<PairSet> sets;
    if (options.section < 0 || options.section <= 2)
    {
      sets.push_back(knownMotionPairs(realFrames(options.data), options.quick ? 1 : 2));
      sets.push_back(consecutivePairs(options.data));
      sets.push_back(milkPairs(options.data, options.quick ? 2 : 4, 10.0, 30.0, 0.05, 0.20));
      sets.push_back(simulatedPairs(sim, 15, options.quick ? 2 : 6));
    }

    std::ostringstream md;
    md << "# Feature-based registration benchmark\n\n"
       << "`rosrun kinect_mapping bench_fbr" << (options.quick ? " --quick" : "")
       << (options.section >= 0 ? " --section " + std::to_string(options.section) : std::string()) << "` on "
       << std::thread::hardware_concurrency() << " hardware threads (OMP_WAIT_POLICY="
       << (std::getenv("OMP_WAIT_POLICY") ? std::getenv("OMP_WAIT_POLICY") : "unset")
       << "); other processes may load the machine, so times are indicative. Clouds: the chain's path for "
          "camera frames (organized normals, then the voxel grid), a voxel grid and neighbour-search normals for "
          "the milk clouds; preparing them is not timed.\n";
    if (wanted(0)) timingSection(md, sets, options);
    if (wanted(1)) paperTables(md, sets.front(), options);
    if (wanted(2)) accuracyTables(md, sets);
    if (wanted(3)) sequenceSection(md, sim, options);
    if (wanted(4)) wideBaselineSection(md, sim, options);
    md << "\nTotal benchmark run time: " << format("%.0f", millisecondsSince(run_start) / 1000.0) << " s.\n";

    printReport(md.str(), options.out);
    return 0;
  }
  catch (const std::exception& error)
  {
    std::fprintf(stderr, "bench_fbr: %s\n", error.what());
    return 1;
  }
}
