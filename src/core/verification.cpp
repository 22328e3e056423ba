#include <kinect_mapping/verification.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>
#include <vector>

#include "neighbour_grid.h"
#include "report_text.h"

namespace kinect_mapping
{
namespace
{
using Vectors = std::vector<Eigen::Vector3f>;

// A depth camera sees nothing this close, and a frame's rays stay well within this tangent.
constexpr float kMinDepth = 0.05f;
constexpr float kMaxTangent = 1.5f;

constexpr double kContradictionWeight = 5.0;
constexpr int kMaxOverlapQueries = 500;

// Kinect v1 axial noise (Nguyen et al. 2012), as the ICP's depth weighting models it.
double depthSigma(double z) { return 0.0012 + 0.0019 * (z - 0.4) * (z - 0.4); }

using report_text::number;

bool inView(const Eigen::Vector3f& p)
{
  return p.z() > kMinDepth && std::abs(p.x()) < kMaxTangent * p.z() && std::abs(p.y()) < kMaxTangent * p.z();
}

/// The nearest depth a view saw per cell of its image (cells square in the rays' tangents).
struct DepthImage
{
  float inv_cell = 0.0f;
  int u0 = 0, v0 = 0, width = 0, height = 0;
  std::vector<float> depth;

  DepthImage() = default;
  explicit DepthImage(double cell) : inv_cell(static_cast<float>(1.0 / cell))
  {
    const int half = static_cast<int>(std::ceil(kMaxTangent * inv_cell));
    u0 = v0 = -half;
    width = height = 2 * half + 1;
    depth.assign(static_cast<size_t>(width) * height, std::numeric_limits<float>::infinity());
  }

  void add(const Eigen::Vector3f& p)
  {
    const int index = cellOf(p);
    if (index >= 0) depth[index] = std::min(depth[index], p.z());
  }

  int cellOf(const Eigen::Vector3f& p) const
  {
    if (!inView(p)) return -1;
    const int u = static_cast<int>(std::floor(p.x() / p.z() * inv_cell)) - u0;
    const int v = static_cast<int>(std::floor(p.y() / p.z() * inv_cell)) - v0;
    if (u < 0 || v < 0 || u >= width || v >= height) return -1;
    return v * width + u;
  }

  /// The depth seen along the ray through p, or infinity where the view saw nothing.
  float at(const Eigen::Vector3f& p) const
  {
    const int index = cellOf(p);
    return index < 0 ? std::numeric_limits<float>::infinity() : depth[index];
  }
};

/// At most `max_points` indices of 0..n-1, spread evenly.
std::vector<int> spread(size_t n, int max_points)
{
  const size_t kept = max_points > 0 ? std::min(n, static_cast<size_t>(max_points)) : n;
  std::vector<int> indices(kept);
  for (size_t k = 0; k < kept; ++k) indices[k] = static_cast<int>(k * n / std::max<size_t>(1, kept));
  return indices;
}

/// The points of a cloud to check, and its depth image when it is a view seen from its origin. A
/// target keeps every point (and normal) for the overlap search; a source only its sample.
struct View
{
  Vectors points;
  Vectors normals;
  std::vector<int> sample;
  bool camera = false;
  DepthImage image;

  View(const CloudNormal& cloud, const VerificationSettings& settings, bool keep_all)
  {
    std::vector<int> finite;
    finite.reserve(cloud.size());
    size_t in_view = 0;
    // One pass: the image is filled before it is known whether the cloud is a camera's view.
    image = DepthImage(settings.visibility_cell);
    for (int i = 0; i < static_cast<int>(cloud.size()); ++i)
    {
      const Eigen::Vector3f p = cloud.points[i].getVector3fMap();
      if (!p.allFinite()) continue;
      finite.push_back(i);
      if (!inView(p)) continue;
      ++in_view;
      image.add(p);
    }
    camera = !finite.empty() && in_view >= 0.9 * finite.size();
    if (!camera) image = DepthImage();
    const std::vector<int> spread_indices = spread(finite.size(), settings.max_points);
    const auto keep = [&](int i) {
      points.push_back(cloud.points[i].getVector3fMap());
      if (!keep_all) return;
      const Eigen::Vector3f n = cloud.points[i].getNormalVector3fMap();
      normals.push_back(n.allFinite() ? n : Eigen::Vector3f::Zero());
    };
    if (keep_all)
    {
      points.reserve(finite.size());
      normals.reserve(finite.size());
      for (const int i : finite) keep(i);
      sample = spread_indices;
    }
    else
    {
      points.reserve(spread_indices.size());
      for (const int k : spread_indices) keep(finite[k]);
      sample.resize(points.size());
      for (size_t k = 0; k < sample.size(); ++k) sample[k] = static_cast<int>(k);
    }
  }
};

/// Where the points `sample` of `from`, moved by T_to_from, fall against the view `to`.
struct Sight
{
  int comparable = 0;  // in a cell the view saw, not hidden behind what it saw there
  int front = 0;       // of those, in front of what it saw: in space it saw to be empty
  std::vector<int> at_surface;
};

Sight look(const View& to, const View& from, const Eigen::Isometry3f& T_to_from, const VerificationSettings& settings)
{
  Sight sight;
  for (const int i : from.sample)
  {
    const Eigen::Vector3f q = T_to_from * from.points[i];
    if (!to.camera)
    {
      ++sight.comparable;
      sight.at_surface.push_back(i);
      continue;
    }
    const float seen = to.image.at(q);
    if (!std::isfinite(seen)) continue;
    const double margin = std::max(settings.free_space_margin, 4.0 * depthSigma(q.z()));
    const double dz = q.z() - seen;
    if (dz > margin) continue;
    ++sight.comparable;
    if (dz < -margin)
      ++sight.front;
    else
      sight.at_surface.push_back(i);
  }
  return sight;
}
}  // namespace

struct VerificationSource::Data
{
  View view;
  Data(const CloudNormal& cloud, const VerificationSettings& settings) : view(cloud, settings, false) {}
};

VerificationSource::VerificationSource(const CloudNormal& cloud, const VerificationSettings& settings)
  : data_(std::make_unique<Data>(cloud, settings))
{
}

VerificationSource::~VerificationSource() = default;

struct VerificationTarget::Data
{
  CloudNormal::ConstPtr cloud;
  View view;
  grid::NeighbourGrid grid;

  Data(CloudNormal::ConstPtr c, const VerificationSettings& settings)
    : cloud(std::move(c)), view(*cloud, settings, true), grid(view.points, std::max(1e-3, settings.overlap_distance))
  {
  }
};

VerificationTarget::VerificationTarget(CloudNormal::ConstPtr cloud, const VerificationSettings& settings)
  : data_(std::make_unique<Data>(cloud ? std::move(cloud) : std::make_shared<CloudNormal>(), settings))
{
}

VerificationTarget::~VerificationTarget() = default;

double verificationScore(const Verification& v)
{
  // A point in empty space contradicts a pose; a point on the surface only fails to contradict it,
  // and over a plain floor most points do that for many poses. So a contradiction outweighs five.
  return std::max(0.0, v.visible_points * (v.overlap - kContradictionWeight * std::max(0.0, v.free_space)));
}

Verification verifyRegistration(const VerificationTarget& target, const VerificationSource& source,
                                const Isometry& T_target_source, const VerificationSettings& settings)
{
  Verification v;
  v.checked = true;
  const auto fail = [&v](const std::string& reason) {
    v.verified = false;
    v.reason = reason;
    return v;
  };
  if (!T_target_source.matrix().allFinite()) return fail("the transform is not finite");
  const VerificationTarget::Data& t = target.data();
  const View& s = source.data().view;
  const Eigen::Isometry3f T = T_target_source.cast<float>();

  const Sight into_target = look(t.view, s, T, settings);
  const float distance_sq = static_cast<float>(settings.overlap_distance * settings.overlap_distance);
  // The overlap search dominates the check's cost: a spread share of the candidates estimates it
  // within a few percent.
  const std::vector<int>& candidates = into_target.at_surface;
  const std::vector<int> searched = spread(candidates.size(), kMaxOverlapQueries);
  int overlapping = 0;
  double residual_sq = 0.0;
  for (const int k : searched)
  {
    const Eigen::Vector3f q = T * s.points[candidates[k]];
    const int j = t.grid.nearest(q, distance_sq);
    if (j < 0) continue;
    ++overlapping;
    const float along_normal = t.view.normals[j].dot(q - t.view.points[j]);
    residual_sq += t.view.normals[j].isZero() ? (q - t.view.points[j]).squaredNorm() : along_normal * along_normal;
  }
  v.visible_points = into_target.comparable;
  const double found = searched.empty() ? 0.0 : static_cast<double>(overlapping) / searched.size();
  v.overlap = into_target.comparable > 0 ? found * candidates.size() / into_target.comparable : 0.0;
  v.residual = overlapping > 0 ? std::sqrt(residual_sq / overlapping) : 0.0;

  v.free_space = -1.0;
  if (t.view.camera && into_target.comparable > 0)
    v.free_space = static_cast<double>(into_target.front) / into_target.comparable;
  if (s.camera)
  {
    const Sight into_source = look(s, t.view, T.inverse(), settings);
    if (into_source.comparable >= settings.min_visible_points)
      v.free_space = std::max(v.free_space, static_cast<double>(into_source.front) / into_source.comparable);
  }

  if (v.visible_points < settings.min_visible_points)
    return fail("the views share too little: " + std::to_string(v.visible_points) + " source points the target saw < " +
                std::to_string(settings.min_visible_points));
  if (v.overlap < settings.min_overlap)
    return fail("overlap " + number(v.overlap) + " < " + number(settings.min_overlap) +
                " of the source points the target saw");
  if (v.free_space > settings.max_free_space)
    return fail(number(v.free_space) + " of the points lie where the other camera saw empty space (> " +
                number(settings.max_free_space) + ")");
  v.verified = true;
  return v;
}

void applyVerification(const VerificationTarget& target, const VerificationSource& source,
                       const VerificationSettings& settings, RegistrationResult* result)
{
  if (!settings.enabled) return;
  const int hypotheses = result->verification.hypotheses;
  const double runner_up = result->verification.runner_up_score;
  result->verification = verifyRegistration(target, source, result->T_target_source, settings);
  result->verification.hypotheses = hypotheses;
  result->verification.runner_up_score = runner_up;
  if (settings.enabled && result->converged && !result->verification.verified)
  {
    result->converged = false;
    result->reason = "not verified: " + result->verification.reason;
  }
}
}  // namespace kinect_mapping
