// Side-by-side benchmark of pairwise registration: the core's ICP (point-to-plane and generalized)
// against pcl::IterativeClosestPoint, pcl::IterativeClosestPointWithNormals,
// pcl::GeneralizedIterativeClosestPoint and Open3D's point-to-plane ICP, in one process, on the same
// downsampled clouds with the same correspondence distance, iteration cap and tolerances. Then the
// per-stage timing of the per-frame odometry path on 640x480 simulated frames.
//
// Not a test: the numbers depend on what else the machine is doing. Prints markdown.
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include <pcl/console/print.h>
#include <pcl/kdtree/kdtree_flann.h>

#include "bench_common.h"
#include "bench_registration/convergence.h"
#include "bench_registration/inputs.h"
#include "bench_registration/methods.h"
#include "bench_registration/odometry_path.h"
#include "bench_registration/options.h"
#include "bench_registration/results.h"
#include "command_line.h"

using namespace kinect_mapping;
using namespace kinect_mapping::bench;
using namespace kinect_mapping::bench::registration;

int main(int argc, char** argv)
{
  Options options;
  if (!parseCommandLine("bench_registration", argc, argv, parseOptions, &options)) return 2;
  try
  {
    pcl::console::setVerbosityLevel(pcl::console::L_ERROR);
    const auto run_start = Clock::now();
    std::fprintf(stderr, "bench_registration: preparing pairs\n");
    SimulatedFrames sim;
    std::vector<PairSet> sets;
    const auto wanted = [&](const std::string& name) {
      return options.only.empty() || ("," + options.only + ",").find("," + name + ",") != std::string::npos;
    };
    if (wanted("grabber")) sets.push_back(grabberPairs(options.data, options.room_voxel));
    if (wanted("pairwise")) sets.push_back(pairwisePairs(options.data, options.room_voxel));
    if (wanted("milk")) sets.push_back(milkPairs(options.data));
    const int sim_pairs = options.quick ? 2 : 4;
    for (int gap : {1, 5, 15})
      if (wanted("sim" + std::to_string(gap))) sets.push_back(simulatedPairs(sim, gap, sim_pairs, options.room_voxel));

    const std::vector<Method> all = methods();
    Results results;
    for (const PairSet& set : sets)
    {
      for (const Pair& pair : set.pairs)
      {
        const PreparedPair prepared = prepareForMethods(pair);
        pcl::KdTreeFLANN<pcl::PointXYZ> tree;
        tree.setInputCloud(prepared.target_xyz);
        std::vector<Outcome> outcomes;
        for (const Method& method : all)
        {
          outcomes.push_back(method.run(set, prepared));
          const Outcome& o = outcomes.back();
          std::fprintf(stderr, "  %-10s %-10s %-38s %8.1f ms  %6.3f deg %6.2f cm from %s (%zu / %zu points)\n",
                       set.name.c_str(), pair.name.c_str(), method.name.c_str(), o.ms,
                       rotationErrorDeg(o.T, pair.truth), translationError(o.T, pair.truth) * 100,
                       pair.has_truth ? "truth" : "identity", pair.source->size(), pair.target->size());
        }
        std::vector<Isometry> estimates;
        estimates.reserve(outcomes.size());
        for (const Outcome& o : outcomes) estimates.push_back(o.T);
        const Isometry reference = pair.has_truth ? pair.truth : medoid(estimates);
        for (size_t m = 0; m < all.size(); ++m)
        {
          Record r;
          r.ms = outcomes[m].ms;
          r.prepare_ms = outcomes[m].prepare_ms;
          r.reported_converged = outcomes[m].reported_converged;
          r.rotation_deg = rotationErrorDeg(outcomes[m].T, reference);
          r.translation_m = translationError(outcomes[m].T, reference);
          r.success = r.rotation_deg < kSuccessDeg && r.translation_m < kSuccessMetres;
          r.overlap = overlap(pair, tree, outcomes[m].T, 2.0 * set.voxel);
          results[set.name][all[m].name].records.push_back(r);
          (pair.has_truth ? results["all with ground truth"] : results["all without ground truth"])[all[m].name]
              .records.push_back(r);
        }
      }
    }

    std::ostringstream md;
    std::string command = "rosrun kinect_mapping bench_registration";
    for (int i = 1; i < argc; ++i) command += std::string(" ") + argv[i];
    std::string load = "unknown";
    {
      std::ifstream loadavg("/proc/loadavg");
      std::string one, five;
      if (loadavg >> one >> five) load = one + " / " + five;
    }
    md << "# Registration benchmark\n\n"
       << "`" << command << "` on " << std::thread::hardware_concurrency() << " hardware threads (OMP_WAIT_POLICY="
       << (std::getenv("OMP_WAIT_POLICY") ? std::getenv("OMP_WAIT_POLICY") : "unset")
       << "); load average when the tables were written (1 / 5 min): " << load
       << ", so other processes shared the cores and every time is inflated by them.\n\n"
       << "Every method registers the same downsampled clouds (with the normals of the mapping chain) from the same "
          "start, with the same correspondence distance, at most "
       << g_max_iterations << " iterations and update tolerances of " << kTranslationTolerance * 1000
       << " mm / " << kRotationTolerance * 1000
       << " mrad (PCL ICP: squared translation and cosine; PCL GICP: translation and rotation entries; Open3D: its "
          "relative fitness / RMSE change of 1e-6, as it has no update tolerance). Times are wall clock per pair and "
          "include each method's own target preparation (kd-tree; for GICP the covariances; for ours the plane refit "
          "of the target and its kd-tree, shown apart as \"of which target prep.\": the odometry prepares a keyframe "
          "once and reuses it, see the last table); converting the clouds into each library's types is not timed. Ours uses 2 threads and "
          "at most 6000 source points (its default), PCL is single-threaded, Open3D uses OpenMP. Our ICP shrinks the "
          "correspondence distance over the iterations from the common maximum towards 2 cm; the peers keep it "
          "fixed. Without ground truth the rotation / translation columns give the deviation from the consensus: per "
          "pair, the method's result closest to all the others (a medoid), so they measure agreement, not "
          "accuracy.\n";
    if (!sets.empty()) md << "\n## Results per pair set\n";
    for (const PairSet& set : sets)
      tableForSet(md, &set, set.name, results[set.name], all, set.pairs.front().has_truth);
    if (!sets.empty()) md << "\n## All pairs\n";
    // With --only, one of the two kinds may have no pair at all.
    if (results.count("all with ground truth"))
      tableForSet(md, nullptr, "all with ground truth (milk, sim)", results["all with ground truth"], all, true);
    if (results.count("all without ground truth"))
      tableForSet(md, nullptr, "all without ground truth (grabber, pairwise)", results["all without ground truth"],
                  all, false);

    if (wanted("odometry"))
    {
      const int frames = options.frames > 0 ? options.frames : (options.quick ? 30 : 900);
      const std::vector<OdometryConfiguration> configurations = odometryConfigurations();
      std::vector<OdometryStageTimes> times;
      for (const OdometryConfiguration& c : configurations)
      {
        std::fprintf(stderr, "bench_registration: odometry path over %d frames, %s\n", frames, c.name.c_str());
        times.push_back(odometryPath(sim, frames, c.settings));
      }
      stageTable(md, configurations, times, frames);
    }
    md << "\nTotal benchmark run time: " << format("%.0f", millisecondsSince(run_start) / 1000.0) << " s.\n";

    printReport(md.str(), options.out);
    return 0;
  }
  catch (const std::exception& error)
  {
    std::fprintf(stderr, "bench_registration: %s\n", error.what());
    return 1;
  }
}
