#include "wide_baseline_section.h"

#include <cstdio>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <kinect_mapping/features.h>
#include <kinect_mapping/verified_registration.h>

#include "methods.h"

namespace kinect_mapping
{
namespace bench
{
namespace fbr
{
namespace
{
// What "right" means for a wide-baseline answer, as the issue tracker's reports count it.
constexpr double kRightDeg = 5.0;
constexpr double kRightMetres = 0.10;

struct Method
{
  std::string name;
  std::function<Outcome(const Pair&)> run;
};

FeatureSettings featureSettings(const Pair& pair)
{
  FeatureSettings features;
  features.voxel_size = kMainVoxel;
  if (pair.object_scale)
  {
    // As section 2 and test_fbr do for the carton.
    features.keypoint_radius = kMainVoxel;
    features.max_keypoints = 1 << 20;
    features.descriptor_spacing = kMainVoxel;
    features.descriptor_radius = 5.0 * kMainVoxel;
    features.normal_radius = 2.0 * kMainVoxel;
  }
  return features;
}

// Our registration as register_pair runs it: both clouds' features, then registerVerified; the
// time covers everything from the two downsampled clouds to the (verified) transform.
Outcome oursVerified(const Pair& pair, RegistrationMethod method, bool verify)
{
  const CloudNormal::Ptr& target = pair.target->at(kMainVoxel);
  const CloudNormal::Ptr& source = pair.source->at(kMainVoxel);
  IcpSettings icp;
  FbrSettings fbr;
  fbr.voxel_size = kMainVoxel;
  VerificationSettings verification;
  verification.enabled = verify;
  if (!verify) fbr.hypotheses = 1;
  const auto start = Clock::now();
  std::shared_ptr<const FeatureSet> target_features, source_features;
  if (method != RegistrationMethod::Icp)
  {
    const FeatureSettings features = featureSettings(pair);
    target_features = std::make_shared<FeatureSet>(computeFeatures(*target, features));
    source_features = std::make_shared<FeatureSet>(computeFeatures(*source, features));
  }
  const RegistrationTarget prepared(target, target_features, icp, verification);
  // From the identity, with fbr_icp's fallback to it, as register_pair runs.
  const Isometry identity = Isometry::Identity();
  const RegistrationResult r = registerVerified(prepared, *source, source_features.get(), &identity, method,
                                                icp, fbr, verification);
  Outcome out;
  out.ms = millisecondsSince(start);
  out.T = r.T_target_source;
  out.converged = r.converged;
  out.inliers = r.inliers;
  out.note = r.reason;
  return out;
}

std::vector<Method> methods()
{
  std::vector<Method> all = {
      {"ours icp", [](const Pair& p) { return oursVerified(p, RegistrationMethod::Icp, true); }},
      {"ours fbr", [](const Pair& p) { return oursVerified(p, RegistrationMethod::Fbr, true); }},
      {"ours fbr_icp", [](const Pair& p) { return oursVerified(p, RegistrationMethod::FbrIcp, true); }},
      {"ours icp, unverified", [](const Pair& p) { return oursVerified(p, RegistrationMethod::Icp, false); }},
      {"ours fbr_icp, unverified, 1 hypothesis",
       [](const Pair& p) { return oursVerified(p, RegistrationMethod::FbrIcp, false); }},
      {"pcl::SampleConsensusPrerejective", [](const Pair& p) { return pclPrerejective(p, kMainVoxel); }},
  };
#ifdef KINECT_MAPPING_HAVE_OPEN3D
  all.push_back({"Open3D FPFH + RANSAC", [](const Pair& p) { return open3dRansac(p, kMainVoxel); }});
#endif
  return all;
}

struct Tally
{
  int pairs = 0;
  int right = 0;     // within kRightDeg / kRightMetres, whatever the method said
  int reported = 0;  // the method said converged
  int right_reported = 0;
  std::vector<double> ms;

  void add(const Outcome& o, const Isometry* truth)
  {
    ++pairs;
    ms.push_back(o.ms);
    reported += o.converged;
    if (!truth) return;
    const bool is_right =
        rotationErrorDeg(o.T, *truth) < kRightDeg && translationError(o.T, *truth) < kRightMetres;
    right += is_right;
    right_reported += is_right && o.converged;
  }
};

std::string ratio(int a, int b) { return b > 0 ? std::to_string(a) + "/" + std::to_string(b) + format(" (%.0f %%)", 100.0 * a / b) : "–"; }

// Every method on every pair of `set`, counted into `by_method` (when given) against the pairs'
// truths; pairs without one (unrelated scenes, or a reference still to be found) count only what
// the methods reported.
void runSet(const PairSet& set, const std::vector<Method>& all, std::map<std::string, Tally>* by_method,
            std::vector<std::vector<Outcome>>* outcomes = nullptr)
{
  for (const Pair& pair : set.pairs)
  {
    std::vector<Outcome> row;
    for (const Method& method : all)
    {
      row.push_back(method.run(pair));
      const Outcome& o = row.back();
      std::fprintf(stderr, "  %-28s %-14s %-40s %7.1f ms %s rot %.1f° tr %.1f cm %s\n", set.name.c_str(),
                   pair.name.c_str(), method.name.c_str(), o.ms, o.converged ? "converged    " : "not converged",
                   pair.has_truth ? rotationErrorDeg(o.T, pair.truth) : 0.0,
                   pair.has_truth ? 100.0 * translationError(o.T, pair.truth) : 0.0, o.note.c_str());
      if (by_method) (*by_method)[method.name].add(o, pair.has_truth ? &pair.truth : nullptr);
    }
    if (outcomes) outcomes->push_back(row);
  }
}

void table(std::ostringstream& md, const PairSet& set, const std::vector<Method>& all,
           std::map<std::string, Tally>& by_method, bool no_overlap)
{
  md << "\n### " << set.name << "\n\n" << set.description << ". " << set.pairs.size() << " pairs.\n\n";
  if (no_overlap)
  {
    md << "| method | reported converged (all wrong) | median ms |\n|---|---:|---:|\n";
    for (const Method& m : all)
    {
      Tally& t = by_method[m.name];
      md << "| " << m.name << " | " << t.reported << "/" << t.pairs << " | " << format("%.0f", median(t.ms)) << " |\n";
    }
    return;
  }
  md << "| method | right (within " << kRightDeg << "° / " << kRightMetres * 100
     << " cm) | success (right and reported converged) | **precision** (right among reported) | median ms |\n"
        "|---|---:|---:|---:|---:|\n";
  for (const Method& m : all)
  {
    Tally& t = by_method[m.name];
    md << "| " << m.name << " | " << ratio(t.right, t.pairs) << " | " << ratio(t.right_reported, t.pairs) << " | **"
       << ratio(t.right_reported, t.reported) << "** | " << format("%.0f", median(t.ms)) << " |\n";
  }
}
}  // namespace

void wideBaselineSection(std::ostringstream& md, SimulatedFrames& sim, const Options& options)
{
  const std::vector<Method> all = methods();
  std::fprintf(stderr, "bench_fbr: wide baselines\n");
  md << "\n## 4. Wide baselines: right answers and trustworthy verdicts\n\n"
     << "Every method registers each pair from the identity. Right: within " << kRightDeg << "° and "
     << kRightMetres * 100
     << " cm of the reference, whatever the method reports. Success: right and reported converged. "
        "**Precision**: of the answers a method reports converged, the share that are right (a wrong answer "
        "reported converged becomes a bad odometry step, a false loop or a wrong relocalization). Time: wall "
        "clock per pair from the two downsampled clouds (1 cm) to the transform, both clouds' features "
        "included, median.\n\n"
     << "- **ours icp / fbr / fbr_icp**: `registerVerified` with the defaults, as `register_pair --method M` "
        "runs it: converged means verified (overlap, free space, no second pose fitting nearly as well).\n"
     << "- **unverified**: the same without the verification and with one RANSAC hypothesis: what "
        "converged meant before the verification.\n"
     << "- **pcl::SampleConsensusPrerejective**, **Open3D FPFH + RANSAC**: as in section 2; converged is "
        "`hasConverged()` and a non-zero fitness.\n";

  // Real: the room of pcl/pairwise one and two captures apart. The consecutive references are the
  // best-fitting ICP runs from every method's estimate; two apart, their product.
  PairSet consecutive;
  consecutive.name = "real, pcl/pairwise 1 and 2 captures apart";
  const PairSet all_consecutive = consecutivePairs(options.data);
  for (const Pair& pair : all_consecutive.pairs)
    if (pair.name.rfind("pairwise", 0) == 0) consecutive.pairs.push_back(pair);
  std::map<std::string, Tally> real_tally;
  std::vector<std::vector<Outcome>> consecutive_outcomes;
  runSet(consecutive, all, nullptr, &consecutive_outcomes);
  for (size_t i = 0; i < consecutive.pairs.size(); ++i)
  {
    std::vector<Isometry> estimates;
    for (const Outcome& o : consecutive_outcomes[i])
      if (o.converged) estimates.push_back(o.T);
    consecutive.pairs[i].truth = referenceFor(consecutive.pairs[i], estimates);
    consecutive.pairs[i].has_truth = true;
    for (size_t m = 0; m < all.size(); ++m) real_tally[all[m].name].add(consecutive_outcomes[i][m], &consecutive.pairs[i].truth);
  }
  PairSet two_apart;
  for (size_t i = 0; i + 1 < consecutive.pairs.size(); ++i)
  {
    Pair pair;
    pair.name = "pairwise " + std::to_string(i + 1) + "→" + std::to_string(i + 3);
    pair.target = consecutive.pairs[i].target;
    pair.source = consecutive.pairs[i + 1].source;
    pair.truth = consecutive.pairs[i].truth * consecutive.pairs[i + 1].truth;
    pair.has_truth = true;
    two_apart.pairs.push_back(pair);
  }
  two_apart.name = consecutive.name;
  runSet(two_apart, all, &real_tally);
  PairSet real = consecutive;
  real.pairs.insert(real.pairs.end(), two_apart.pairs.begin(), two_apart.pairs.end());
  real.description =
      "a room, the camera turning about 10–20° per capture; references: for consecutive captures the "
      "best-fitting of our ICP runs from every method's estimate and the identity, two apart the product of "
      "the two consecutive ones (chained consistency)";
  table(md, real, all, real_tally, false);

  const PairSet milk = milkPairs(options.data, options.quick ? 2 : 4, 35.0, 45.0, 0.25, 0.35);
  std::map<std::string, Tally> milk_tally;
  runSet(milk, all, &milk_tally);
  table(md, milk, all, milk_tally, false);

  const PairSet unrelated = noOverlapPairs(options.data);
  std::map<std::string, Tally> unrelated_tally;
  runSet(unrelated, all, &unrelated_tally);
  table(md, unrelated, all, unrelated_tally, true);

  for (const int gap : {30, 60})
  {
    PairSet simulated = simulatedPairs(sim, gap, options.quick ? 4 : 12);
    simulated.name = "simulated, " + std::to_string(gap) + " frames apart";
    std::map<std::string, Tally> tally;
    runSet(simulated, all, &tally);
    table(md, simulated, all, tally, false);
  }
}
}  // namespace fbr
}  // namespace bench
}  // namespace kinect_mapping
