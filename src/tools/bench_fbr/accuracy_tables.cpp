#include "accuracy_tables.h"

#include <cstdio>
#include <functional>
#include <map>
#include <string>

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
struct Method
{
  std::string name;
  std::function<Outcome(const Pair&)> run;
  // Skipped on sets where it costs too much for what it shows.
  bool on_consecutive = true;
};

std::vector<Method> methods()
{
  std::vector<Method> all = {
      {"ours FPFH", [](const Pair& p) { return ours(p, kMainVoxel, DescriptorType::Fpfh); }},
      {"ours PFH", [](const Pair& p) { return ours(p, kMainVoxel, DescriptorType::Pfh); }},
      {"ours NARF", [](const Pair& p) { return ours(p, kMainVoxel, DescriptorType::Narf); }},
      {"ours FPFH + our ICP (fbr_icp)", [](const Pair& p) { return ours(p, kMainVoxel, DescriptorType::Fpfh, true); }},
      {"PCL recipe FPFH (NARF keypoints)",
       [](const Pair& p) { return pclRecipe(p, kMainVoxel, DescriptorType::Fpfh); }},
      {"pcl::SampleConsensusPrerejective", [](const Pair& p) { return pclPrerejective(p, kMainVoxel); }},
  };
#ifdef KINECT_MAPPING_HAVE_OPEN3D
  all.push_back({"Open3D FPFH + RANSAC", [](const Pair& p) { return open3dRansac(p, kMainVoxel); }});
#endif
  return all;
}
}  // namespace

void accuracyTables(std::ostringstream& md, std::vector<PairSet>& sets)
{
  const std::vector<Method> all = methods();
  md << "\n## 2. Accuracy per method (voxel 1 cm)\n\n"
     << "Every method registers the same pairs from the identity. Success: rotation error < " << kSuccessDeg
     << "° and translation error < " << kSuccessMetres * 100
     << " cm (and the method reports a result). Time: wall clock per pair, median; correspondences: what the "
        "method keeps as inliers, median.\n\n"
     << "- **ours FPFH / PFH / NARF**: as in section 1; **+ our ICP**: the FPFH result refined by our "
        "point-to-plane ICP (the odometry's fbr_icp), time included.\n"
     << "- **PCL recipe FPFH**: the paper's pipeline as in section 1.\n"
     << "- **pcl::SampleConsensusPrerejective**: PCL's alignment_prerejective tutorial settings (3 samples, "
        "correspondence randomness 5, similarity 0.9, inlier fraction 0.25, max correspondence distance 2.5 "
        "voxels) but "
     << kPrerejectiveIterations
     << " iterations instead of 50000 (each validates the sample on every keypoint), on `pcl::FPFHEstimationOMP` "
        "(radius 5 voxels, normals over 3) at `pcl::UniformSampling` keypoints every "
     << kPrerejectiveKeypointVoxels << " voxels (our grid before its cap).\n"
#ifdef KINECT_MAPPING_HAVE_OPEN3D
     << "- **Open3D FPFH + RANSAC**: `open3d::pipelines::registration::RegistrationRANSACBasedOnFeatureMatching` "
        "with its global-registration tutorial's settings at its own voxel of "
     << kOpen3dVoxelFactor
     << " × ours (voxel-downsampled from our cloud): normals over 2 voxels, `ComputeFPFHFeature` over 5 "
        "(at most 100 neighbours), mutual filter, edge-length (0.9) and distance (1.5 voxels) checkers, at most "
        "100000 iterations, confidence 0.999; Open3D's OpenMP threads.\n"
#else
     << "- Open3D: not built (Open3D was not found when configuring).\n"
#endif
     ;
  std::map<std::string, Summary> overall_real;
  for (PairSet& set : sets)
  {
    std::map<std::string, Summary> by_method;
    for (Pair& pair : set.pairs)
    {
      std::vector<Outcome> outcomes;
      for (const Method& method : all)
      {
        if (!pair.has_truth && !method.on_consecutive)
        {
          outcomes.emplace_back();
          continue;
        }
        outcomes.push_back(method.run(pair));
        std::fprintf(stderr, "  %-20s %-50s %-34s %8.1f ms %5d inliers %s\n", set.name.c_str(), pair.name.c_str(),
                     method.name.c_str(), outcomes.back().ms, outcomes.back().inliers, outcomes.back().note.c_str());
      }
      if (!pair.has_truth)
      {
        std::vector<Isometry> estimates;
        for (const Outcome& o : outcomes)
          if (o.converged) estimates.push_back(o.T);
        pair.truth = referenceFor(pair, estimates);
      }
      for (size_t m = 0; m < all.size(); ++m)
      {
        const Record r = score(outcomes[m], pair.truth);
        by_method[all[m].name].records.push_back(r);
        if (set.real) overall_real[all[m].name].records.push_back(r);
      }
    }
    md << "\n### " << set.name << "\n\n" << set.description << ". " << set.pairs.size() << " pairs.\n\n";
    md << "| method | median ms | median rot. error (°) | median transl. error (cm) | p90 rot. (°) "
          "| p90 transl. (cm) | success | median correspondences |\n|---|---:|---:|---:|---:|---:|---:|---:|\n";
    for (const Method& method : all)
    {
      const Summary& s = by_method[method.name];
      std::vector<double> cm = s.column(&Record::translation_m);
      for (double& v : cm) v *= 100.0;
      md << "| " << method.name << " | " << format("%.0f", median(s.column(&Record::ms))) << " | "
         << format("%.2f", median(s.column(&Record::rotation_deg))) << " | " << format("%.2f", median(cm)) << " | "
         << format("%.2f", percentile(s.column(&Record::rotation_deg), 0.9)) << " | "
         << format("%.2f", percentile(cm, 0.9)) << " | " << s.successText() << " | "
         << format("%.0f", median(s.inliers())) << " |\n";
    }
  }
  md << "\n### all real pairs\n\n| method | median ms | success | median correspondences |\n|---|---:|---:|---:|\n";
  for (const Method& method : all)
  {
    const Summary& s = overall_real[method.name];
    md << "| " << method.name << " | " << format("%.0f", median(s.column(&Record::ms))) << " | " << s.successText()
       << " | " << format("%.0f", median(s.inliers())) << " |\n";
  }
}
}  // namespace fbr
}  // namespace bench
}  // namespace kinect_mapping
