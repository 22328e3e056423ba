#include "timing_section.h"

#include <cstdio>
#include <ctime>
#include <limits>

#include <kinect_mapping/fbr.h>
#include <kinect_mapping/features.h>

#include "methods.h"

namespace kinect_mapping
{
namespace bench
{
namespace fbr
{
namespace
{
double cpuMilliseconds()
{
  timespec t;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return t.tv_sec * 1e3 + t.tv_nsec * 1e-6;
}
}  // namespace

void timingSection(std::ostringstream& md, const std::vector<PairSet>& sets, const Options& options)
{
  const int repeats = options.quick ? 1 : 3;
  std::vector<double> points, keypoints, features_ms, align_ms, pair_ms, pair_cpu_ms, inliers;
  int pairs = 0;
  for (const PairSet& set : sets)
    for (const Pair& pair : set.pairs)
    {
      if (pair.name.rfind("pairwise", 0) != 0) continue;
      ++pairs;
      const CloudNormal::Ptr& target = pair.target->at(kMainVoxel);
      const CloudNormal::Ptr& source = pair.source->at(kMainVoxel);
      struct Run
      {
        double features = 0.0, align = 0.0, total = std::numeric_limits<double>::infinity(), cpu = 0.0;
        size_t keypoints = 0;
        int inliers = 0;
      } best;
      for (int r = 0; r < repeats; ++r)
      {
        const double cpu_start = cpuMilliseconds();
        const auto start = Clock::now();
        const FeatureSet tf = computeFeatures(*target, FeatureSettings());
        const FeatureSet sf = computeFeatures(*source, FeatureSettings());
        const double features = millisecondsSince(start);
        const RegistrationResult result = alignFeatures(tf, sf, FbrSettings());
        const double total = millisecondsSince(start);
        if (total < best.total)
          best = {0.5 * features, total - features, total, cpuMilliseconds() - cpu_start,
                  (tf.keypoints.size() + sf.keypoints.size()) / 2, result.inliers};
      }
      points.push_back(0.5 * (target->size() + source->size()));
      keypoints.push_back(best.keypoints);
      features_ms.push_back(best.features);
      align_ms.push_back(best.align);
      pair_ms.push_back(best.total);
      pair_cpu_ms.push_back(best.cpu);
      inliers.push_back(best.inliers);
      std::fprintf(stderr, "  timing %-50s %8.1f ms\n", pair.name.c_str(), pair_ms.back());
    }
  md << "\n## 0. Our FPFH pipeline on 640x480 room frames at 1 cm\n\n"
     << "The " << pairs
     << " pairs of pcl/pairwise captures among the pairs below (known motion and consecutive), default settings, "
     << "each pair run " << repeats
     << " times and the fastest kept (other processes share the 2 cores). Keypoints to transform: both frames' "
        "features, then the matching, RANSAC and fits. In the odometry a frame's features are computed once, so "
        "a frame costs one features step plus one alignment.\n\n"
     << "| | median | max |\n|---|---:|---:|\n"
     << "| points per frame (after the 1 cm voxel grid) | " << format("%.0f", median(points)) << " | "
     << format("%.0f", percentile(points, 1.0)) << " |\n"
     << "| keypoints per frame | " << format("%.0f", median(keypoints)) << " | "
     << format("%.0f", percentile(keypoints, 1.0)) << " |\n"
     << "| features per frame (ms) | " << format("%.1f", median(features_ms)) << " | "
     << format("%.1f", percentile(features_ms, 1.0)) << " |\n"
     << "| matching + RANSAC + fits (ms) | " << format("%.1f", median(align_ms)) << " | "
     << format("%.1f", percentile(align_ms, 1.0)) << " |\n"
     << "| **per pair, keypoints to transform (ms)** | **" << format("%.1f", median(pair_ms)) << "** | **"
     << format("%.1f", percentile(pair_ms, 1.0)) << "** |\n"
     << "| CPU time per pair, both threads (ms) | " << format("%.1f", median(pair_cpu_ms)) << " | "
     << format("%.1f", percentile(pair_cpu_ms, 1.0)) << " |\n"
     << "| per odometry frame: features + alignment (ms) | "
     << format("%.1f", median(features_ms) + median(align_ms)) << " | – |\n"
     << "| RANSAC inliers | " << format("%.0f", median(inliers)) << " | min " << format("%.0f", percentile(inliers, 0.0))
     << " |\n";
}
}  // namespace fbr
}  // namespace bench
}  // namespace kinect_mapping
