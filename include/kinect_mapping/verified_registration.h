#pragma once
/// One registration by any method, verified against the two clouds: what register_pair, the
/// odometry and loop closure run, so that "converged" means the same everywhere.
#include <memory>
#include <string>

#include <kinect_mapping/fbr.h>
#include <kinect_mapping/icp.h>
#include <kinect_mapping/verification.h>

namespace kinect_mapping
{
enum class RegistrationMethod
{
  Icp,     ///< ICP from a guess (the odometry's: constant velocity)
  Fbr,     ///< feature-based registration alone
  FbrIcp   ///< FBR's hypotheses, each refined by ICP
};

/// "icp" | "fbr" | "fbr_icp".
bool parseRegistrationMethod(const std::string& name, RegistrationMethod* method);
std::string toString(RegistrationMethod method);

/// A target ready to register against: its cloud's ICP and verification structures, and its
/// features (null when the method needs none).
struct RegistrationTarget
{
  RegistrationTarget(CloudNormal::ConstPtr cloud, std::shared_ptr<const FeatureSet> features,
                     const IcpSettings& icp, const VerificationSettings& verification);
  /// ICP against `icp_cloud` (a model of several views), verification against `view`, the one
  /// camera view the model is expressed in.
  RegistrationTarget(CloudNormal::ConstPtr icp_cloud, CloudNormal::ConstPtr view,
                     std::shared_ptr<const FeatureSet> features, const IcpSettings& icp,
                     const VerificationSettings& verification);

  IcpTarget icp;
  VerificationTarget verification;
  std::shared_ptr<const FeatureSet> features;
};

/// Registers `source` onto `target` by `method` and verifies the result:
/// - icp: ICP from `guess` (the identity when null);
/// - fbr: FBR's distinct hypotheses, each verified;
/// - fbr_icp: each hypothesis refined by ICP and verified; ICP from `guess`, when given, if none
///   verifies (loop closure gives none: a loop comes from the features or not at all).
/// Of the verified answers the best-scoring one wins; it fails as ambiguous when another pose
/// scores within verification.ambiguity_ratio of it. T_target_source of a failure is the best
/// unverified answer (or the guess), for diagnostics only. `fbr_result`, when given, receives
/// FBR's own best answer (fbr, fbr_icp). With `motion`, ICP moves the source's rows along its
/// estimate (alignIcp); the verification checks the source as given.
RegistrationResult registerVerified(const RegistrationTarget& target, const CloudNormal& source,
                                    const FeatureSet* source_features, const Isometry* guess,
                                    RegistrationMethod method, const IcpSettings& icp, const FbrSettings& fbr,
                                    const VerificationSettings& verification, RegistrationResult* fbr_result = nullptr,
                                    const SourceMotion* motion = nullptr);
}  // namespace kinect_mapping
