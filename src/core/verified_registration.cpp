#include <kinect_mapping/verified_registration.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <utility>
#include <vector>

#include "report_text.h"

namespace kinect_mapping
{
namespace
{
// fbr_icp refines a hypothesis with ICP only if it scores at least this share of the best one
// before ICP: ICP moves an answer a few centimetres, not from a poor fit to a rival of the best.
constexpr double kRefineShare = 0.5;

using report_text::number;
using report_text::millisecondsSince;

/// Whether two answers are different explanations of the views rather than one answer estimated
/// twice: FBR alone leaves a few degrees and centimetres of error, so twice samePose's bounds.
bool rivals(const Isometry& a, const Isometry& b)
{
  return !posesWithin(a, b, 2.0 * kDistinctRotationDeg, 2.0 * kDistinctTranslation);
}

/// The best-scoring verified answer, or a failure: none verified, or another verified pose
/// scores nearly as well (a repeated or symmetric scene fits both).
RegistrationResult choose(std::vector<RegistrationResult> answers, const VerificationSettings& settings)
{
  int best = -1;
  for (int i = 0; i < static_cast<int>(answers.size()); ++i)
    if (answers[i].converged &&
        (best < 0 || verificationScore(answers[i].verification) > verificationScore(answers[best].verification)))
      best = i;
  if (best < 0)
  {
    // The first answer is the one the method trusted most (FBR's most inliers, or ICP's own).
    RegistrationResult failure = answers.front();
    failure.verification.hypotheses = static_cast<int>(answers.size());
    return failure;
  }
  RegistrationResult chosen = answers[best];
  const double best_score = verificationScore(chosen.verification);
  double runner_up = 0.0;
  const RegistrationResult* rival = nullptr;
  for (const RegistrationResult& answer : answers)
  {
    if (&answer == &answers[best] || !answer.converged || !rivals(answer.T_target_source, chosen.T_target_source))
      continue;
    const double score = best_score > 0.0 ? verificationScore(answer.verification) / best_score : 0.0;
    if (score > runner_up)
    {
      runner_up = score;
      rival = &answer;
    }
  }
  chosen.verification.hypotheses = static_cast<int>(answers.size());
  chosen.verification.runner_up_score = runner_up;
  if (settings.enabled && rival && runner_up >= settings.ambiguity_ratio)
  {
    const Isometry d = chosen.T_target_source.inverse() * rival->T_target_source;
    chosen.converged = false;
    chosen.verification.verified = false;
    chosen.verification.reason = chosen.reason =
        "ambiguous: another pose " + number(Eigen::AngleAxisd(d.linear()).angle() * 180.0 / M_PI) + " deg, " +
        number(d.translation().norm()) + " m away fits " + number(runner_up) + " as well";
  }
  return chosen;
}
}  // namespace

bool parseRegistrationMethod(const std::string& name, RegistrationMethod* method)
{
  if (name == "icp") *method = RegistrationMethod::Icp;
  else if (name == "fbr") *method = RegistrationMethod::Fbr;
  else if (name == "fbr_icp") *method = RegistrationMethod::FbrIcp;
  else return false;
  return true;
}

std::string toString(RegistrationMethod method)
{
  switch (method)
  {
    case RegistrationMethod::Icp: return "icp";
    case RegistrationMethod::Fbr: return "fbr";
    case RegistrationMethod::FbrIcp: return "fbr_icp";
  }
  return "icp";
}

RegistrationTarget::RegistrationTarget(CloudNormal::ConstPtr cloud, std::shared_ptr<const FeatureSet> target_features,
                                       const IcpSettings& icp_settings, const VerificationSettings& verification_settings)
  : icp(cloud, icp_settings),
    verification(verification_settings.enabled ? cloud : nullptr, verification_settings),
    features(std::move(target_features))
{
}

RegistrationTarget::RegistrationTarget(CloudNormal::ConstPtr icp_cloud, CloudNormal::ConstPtr view,
                                       std::shared_ptr<const FeatureSet> target_features,
                                       const IcpSettings& icp_settings, const VerificationSettings& verification_settings)
  : icp(std::move(icp_cloud), icp_settings),
    verification(verification_settings.enabled ? std::move(view) : nullptr, verification_settings),
    features(std::move(target_features))
{
}

RegistrationResult registerVerified(const RegistrationTarget& target, const CloudNormal& source,
                                    const FeatureSet* source_features, const Isometry* guess,
                                    RegistrationMethod method, const IcpSettings& icp, const FbrSettings& fbr,
                                    const VerificationSettings& verification, RegistrationResult* fbr_result,
                                    const SourceMotion* motion)
{
  const auto start = std::chrono::steady_clock::now();
  static const CloudNormal kNothing;
  const VerificationSource checked_source(verification.enabled ? source : kNothing, verification);
  const auto verified = [&](RegistrationResult r) {
    applyVerification(target.verification, checked_source, verification, &r);
    return r;
  };
  if (method == RegistrationMethod::Icp)
  {
    RegistrationResult r = verified(alignIcp(target.icp, source, guess ? *guess : Isometry::Identity(), icp, motion));
    r.time_ms = millisecondsSince(start);
    return r;
  }
  if (!source_features || !target.features)
  {
    RegistrationResult missing;
    if (guess) missing.T_target_source = *guess;
    missing.reason = "no features for " + toString(method);
    return missing;
  }
  const std::vector<RegistrationResult> hypotheses = alignFeatureHypotheses(*target.features, *source_features, fbr);
  if (fbr_result) *fbr_result = hypotheses.front();
  std::vector<RegistrationResult> answers;
  if (hypotheses.front().converged)
    for (const RegistrationResult& hypothesis : hypotheses) answers.push_back(verified(hypothesis));
  if (method == RegistrationMethod::FbrIcp && !answers.empty())
  {
    // ICP refines the hypotheses that could win or rival the winner; one far behind on the check
    // cannot.
    double best = 0.0;
    for (const RegistrationResult& a : answers) best = std::max(best, verificationScore(a.verification));
    std::vector<RegistrationResult> refined;
    for (const RegistrationResult& a : answers)
      if (verificationScore(a.verification) >= kRefineShare * best)
        refined.push_back(verified(alignIcp(target.icp, source, a.T_target_source, icp, motion)));
    answers = std::move(refined);
  }
  const bool any_verified =
      std::any_of(answers.begin(), answers.end(), [](const RegistrationResult& r) { return r.converged; });
  if (method == RegistrationMethod::FbrIcp && !any_verified && guess)
    answers.push_back(verified(alignIcp(target.icp, source, *guess, icp, motion)));
  if (answers.empty()) answers.push_back(hypotheses.front());
  RegistrationResult result = choose(std::move(answers), verification);
  result.time_ms = millisecondsSince(start);
  return result;
}
}  // namespace kinect_mapping
