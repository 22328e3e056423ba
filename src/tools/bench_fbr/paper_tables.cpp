#include "paper_tables.h"

#include <algorithm>
#include <cstdio>
#include <map>
#include <vector>

#include "methods.h"
#include "records.h"

namespace kinect_mapping
{
namespace bench
{
namespace fbr
{
namespace
{
const double kVoxels[] = {0.005, 0.007, 0.01};

// The paper's Tables 1-3: seconds per pair and surviving correspondences, per voxel size above.
struct PaperRow
{
  double seconds;
  int correspondences;
};
const PaperRow kPaperNarf[] = {{1.3, 3}, {1.03, 3}, {0.99, 1}};
const PaperRow kPaperPfh[] = {{4.54, 2}, {2.92, 3}, {1.98, 3}};
const PaperRow kPaperFpfh[] = {{5.17, 2}, {3.19, 4}, {2.07, 2}};

struct PaperTable
{
  const char* title;
  DescriptorType descriptor;
  const PaperRow* paper;
};
}  // namespace

void paperTables(std::ostringstream& md, const PairSet& real, const Options& options)
{
  // The PCL recipe at 5 mm takes seconds per pair: fewer pairs there.
  const std::map<double, int> pcl_pairs = {{0.005, options.quick ? 1 : 2}, {0.007, options.quick ? 1 : 3},
                                           {0.01, options.quick ? 2 : 6}};
  const int our_pairs = std::min<int>(real.pairs.size(), options.quick ? 3 : 12);
  const PaperTable tables[] = {{"Table 1: NARF descriptor", DescriptorType::Narf, kPaperNarf},
                               {"Table 2: PFH descriptor", DescriptorType::Pfh, kPaperPfh},
                               {"Table 3: FPFH descriptor", DescriptorType::Fpfh, kPaperFpfh}};
  // Pairs spread over the set's frames: every `stride`-th.
  const auto pick = [&](int count) {
    std::vector<const Pair*> chosen;
    chosen.reserve(count);
    const double stride = static_cast<double>(real.pairs.size()) / count;
    for (int i = 0; i < count; ++i) chosen.push_back(&real.pairs[static_cast<size_t>(i * stride)]);
    return chosen;
  };

  md << "\n## 1. The paper's Tables 1–3, reproduced and beaten\n\n"
     << "Pairs: the real known-motion pairs (section 2's first set); ours on " << our_pairs
     << " of them, the paper's PCL recipe on " << pcl_pairs.at(0.01) << " at 10 mm, " << pcl_pairs.at(0.007)
     << " at 7 mm and only " << pcl_pairs.at(0.005)
     << " at 5 mm (it is slow there), each set spread over the frames. Time: wall clock per pair from the "
        "downsampled clouds with normals to the transform (both frames' keypoints and descriptors, matching, "
        "RANSAC, fit), median over the pairs. Correspondences: those that survive RANSAC, median. Success: "
        "rotation error < "
     << kSuccessDeg << "° and translation error < " << kSuccessMetres * 100 << " cm.\n\n"
     << "- **ours** (default settings, every radius derived from the voxel size): uniform keypoints every 5 "
        "voxels (the grid coarsened to at most 4000 per frame; PFH 2000, NARF 1500), FPFH / PFH over 15 voxels "
        "from the cloud averaged over 3-voxel cubes with normals refitted over 7.5 voxels, NARF over 20 voxels "
        "on the range image; mutual + ratio-test matching by exhaustive search; RANSAC with an edge-length "
        "pre-check, Umeyama on the inliers, then ICP on the keypoints themselves; 2 threads.\n"
     << "- **PCL recipe** (the paper's pipeline; PCL defaults where the paper gives no value): "
        "`pcl::NarfKeypoint` on a `pcl::RangeImagePlanar` of the downsampled cloud (support size "
     << kNarfSupportSize
     << " m), `pcl::PFHEstimation` / `pcl::FPFHEstimation` (radius 5 voxels, normals from "
        "`pcl::NormalEstimationOMP` over 3 voxels) or `pcl::NarfDescriptor` (support "
     << kNarfSupportSize
     << " m, rotation invariant), `pcl::registration::CorrespondenceEstimation`, "
        "`pcl::registration::CorrespondenceRejectorSampleConsensus` (5 cm, 1000 iterations), "
        "`pcl::registration::TransformationEstimationSVD`; single-threaded but for the normals.\n"
     << "- **paper**: the published figures (its own library scenes, its own machine).\n";

  for (const PaperTable& table : tables)
  {
    md << "\n### " << table.title << "\n\n"
       << "| voxel grid (m) | ours time (s) | ours correspondences | ours success | PCL recipe time (s) | PCL recipe "
          "correspondences | PCL recipe success | paper time (s) | paper correspondences |\n"
       << "|---|---:|---:|---:|---:|---:|---:|---:|---:|\n";
    for (int v = 0; v < 3; ++v)
    {
      const double voxel = kVoxels[v];
      Summary mine, theirs;
      for (const Pair* pair : pick(our_pairs))
      {
        mine.records.push_back(score(ours(*pair, voxel, table.descriptor), pair->truth));
        std::fprintf(stderr, "  table %-4s %.3f ours  %-50s %8.1f ms %4d inliers\n", toString(table.descriptor).c_str(),
                     voxel, pair->name.c_str(), mine.records.back().ms, mine.records.back().inliers);
      }
      for (const Pair* pair : pick(pcl_pairs.at(voxel)))
      {
        theirs.records.push_back(score(pclRecipe(*pair, voxel, table.descriptor), pair->truth));
        std::fprintf(stderr, "  table %-4s %.3f pcl   %-50s %8.1f ms %4d inliers\n", toString(table.descriptor).c_str(),
                     voxel, pair->name.c_str(), theirs.records.back().ms, theirs.records.back().inliers);
      }
      md << "| " << format("%.3f", voxel) << " | " << format("%.3f", median(mine.column(&Record::ms)) / 1000.0) << " | "
         << format("%.0f", median(mine.inliers())) << " | " << mine.successText() << " | "
         << format("%.2f", median(theirs.column(&Record::ms)) / 1000.0) << " | "
         << format("%.0f", median(theirs.inliers())) << " | " << theirs.successText() << " | "
         << format("%.2f", table.paper[v].seconds) << " | " << table.paper[v].correspondences << " |\n";
    }
  }
}
}  // namespace fbr
}  // namespace bench
}  // namespace kinect_mapping
