#include <kinect_mapping/icp.h>

#include <algorithm>
#include <chrono>
#include <cmath>

#include <Eigen/Eigenvalues>
#include <nanoflann.hpp>
#include <omp.h>

#include <pcl/common/io.h>

#include <kinect_mapping/downsample.h>
#include <kinect_mapping/normals.h>
#include <kinect_mapping/rolling_shutter.h>
#include <kinect_mapping/skew.h>

#include "depth_noise.h"
#include "photometric_term.h"

namespace kinect_mapping
{
namespace
{
using Vec3 = Eigen::Vector3f;
using Mat6 = Eigen::Matrix<double, 6, 6>;
using Vec6 = Eigen::Matrix<double, 6, 1>;

struct PointsAdaptor
{
  const std::vector<Vec3>* points;
  size_t kdtree_get_point_count() const { return points->size(); }
  float kdtree_get_pt(size_t index, size_t dim) const { return (*points)[index][dim]; }
  template <class BoundingBox>
  bool kdtree_get_bbox(BoundingBox&) const
  {
    return false;
  }
};

using KdTree = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<float, PointsAdaptor>,
                                                   PointsAdaptor, 3, uint32_t>;

// Nearest neighbour with the search radius bounded from the start, so that far branches of the
// tree are pruned immediately instead of after the first hit.
class NearestWithin
{
public:
  explicit NearestWithin(float max_squared_distance) : best_(max_squared_distance) {}
  size_t size() const { return found_ ? 1 : 0; }
  bool full() const { return true; }
  bool addPoint(float squared_distance, uint32_t index)
  {
    if (squared_distance < best_)
    {
      best_ = squared_distance;
      index_ = index;
      found_ = true;
    }
    return true;
  }
  float worstDist() const { return best_; }
  bool found() const { return found_; }
  uint32_t index() const { return index_; }
  float squaredDistance() const { return best_; }

private:
  float best_;
  uint32_t index_ = 0;
  bool found_ = false;
};

// Plane-like covariance: small along the normal, unit in the plane (the GICP surface model).
constexpr float kPlaneEpsilon = 1e-3f;
Eigen::Matrix3f planeCovariance(const Vec3& normal)
{
  return Eigen::Matrix3f::Identity() - (1.0f - kPlaneEpsilon) * normal * normal.transpose();
}

// What the generalized variant's squared residual weighs a plane distance by: the information along
// the normal of two such covariances. The photometric weight is relative to the squared plane
// distance, so that one weight means the same balance in both variants.
constexpr double kPlaneInformation = 1.0 / (2.0 * kPlaneEpsilon);

// Scale of the Geman-McClure kernel on the photometric residual (intensity, 0..1), on whenever the
// geometric one is. The linear model of the intensity fails across a sharp color edge, where a
// voxel mixes two surfaces and where the color was taken a moment after the depth: those residuals
// are large and this narrow kernel leaves them out, while an uncorrected motion along a textured
// surface still pulls through its many small ones (a textured wall 2 cm off is recovered).
constexpr double kIntensityKernelScale = 0.03;

// Neighbours within this radius (m) fit the intensity gradients: the linear model of the
// intensity holds over a few samples only, so at the input resolution the radius is the normals'
// default rather than the plane refit's, which is wider to average depth noise.
double gradientRadius(double voxel_size)
{
  return voxel_size > 0.0 ? 2.5 * voxel_size : NormalSettings().radius;
}

Isometry expSE3(const Vec6& xi)
{
  Isometry T = Isometry::Identity();
  const Eigen::Vector3d omega = xi.head<3>();
  const double angle = omega.norm();
  if (angle > 1e-12) T.linear() = Eigen::AngleAxisd(angle, omega / angle).toRotationMatrix();
  T.translation() = xi.tail<3>();
  return T;
}

Vec3 centroid(const std::vector<Vec3>& points, const Isometry& T)
{
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (const auto& p : points) sum += p.cast<double>();
  return (T * (sum / std::max<size_t>(1, points.size()))).cast<float>();
}

// Root-mean-square distance of the points from their centroid: how far a rotation of one radian
// about the centroid moves a typical point.
double spread(const std::vector<Vec3>& points)
{
  const Vec3 c = centroid(points, Isometry::Identity());
  double sum = 0.0;
  for (const auto& p : points) sum += (p - c).squaredNorm();
  return std::sqrt(sum / std::max<size_t>(1, points.size()));
}

// Squared-residual weight of the Geman-McClure kernel; 1 without a kernel.
double robustWeight(double squared_residual, double scale)
{
  if (scale <= 0.0) return 1.0;
  const double k = scale * scale;
  const double d = k + squared_residual;
  return k * k / (d * d);
}

// Aligned to a cache line: each thread adds into its own, on every correspondence, and the
// threads' accumulators lie side by side.
struct alignas(64) Accumulator
{
  Mat6 H = Mat6::Zero();
  Vec6 b = Vec6::Zero();
  double squared_residuals = 0.0;
  int inliers = 0;

  void add(const Accumulator& other)
  {
    H += other.H;
    b += other.b;
    squared_residuals += other.squared_residuals;
    inliers += other.inliers;
  }
};
}  // namespace

struct IcpTarget::Level
{
  double voxel_size = 0.0;  // 0 = the input resolution
  std::vector<Vec3> points;
  std::vector<Vec3> normals;
  std::vector<Eigen::Matrix3f> covariances;  // only for the generalized variant
  // Only with the photometric term: each point's color sample (its intensity and where it was
  // measured: empty when that is the point itself) and the intensity gradient on its tangent plane.
  std::vector<float> intensities;
  std::vector<Vec3> anchors;
  std::vector<Vec3> gradients;
  PointsAdaptor adaptor{&points};
  KdTree tree{3, adaptor, nanoflann::KDTreeSingleIndexAdaptorParams(12)};

  // `measured`: for points moved onto fitted planes, where each point of `cloud` was measured (its
  // color belongs there), or null.
  Level(const CloudNormal& cloud, double voxel, const IcpSettings& settings,
        const std::vector<Vec3>* measured = nullptr)
    : voxel_size(voxel)
  {
    const bool photometric = settings.photometric_weight > 0.0;
    points.reserve(cloud.size());
    normals.reserve(cloud.size());
    if (photometric) intensities.reserve(cloud.size());
    // A plane refit moves a point by up to its radius, and its color would then be compared as if
    // it had been measured there: a texture shifted at every edge.
    const bool anchored = photometric && measured;
    if (anchored) anchors.reserve(cloud.size());
    for (size_t k = 0; k < cloud.size(); ++k)
    {
      const PointNormal& p = cloud.points[k];
      if (!p.getVector3fMap().allFinite() || !p.getNormalVector3fMap().allFinite()) continue;
      points.emplace_back(p.getVector3fMap());
      normals.emplace_back(p.getNormalVector3fMap());
      if (photometric) intensities.push_back(photometric::intensity(p));
      if (anchored) anchors.push_back((*measured)[k]);
    }
    if (settings.variant == IcpVariant::Generalized)
    {
      covariances.reserve(normals.size());
      for (const auto& n : normals) covariances.push_back(planeCovariance(n));
    }
    if (photometric)
      gradients = photometric::tangentGradients(anchored ? anchors : points, normals, intensities,
                                                gradientRadius(voxel), settings.num_threads);
    if (!points.empty()) tree.buildIndex();
  }
};

bool parseIcpVariant(const std::string& name, IcpVariant* variant)
{
  if (name == "point_to_plane") *variant = IcpVariant::PointToPlane;
  else if (name == "generalized") *variant = IcpVariant::Generalized;
  else return false;
  return true;
}

std::string toString(IcpVariant variant)
{
  return variant == IcpVariant::PointToPlane ? "point_to_plane" : "generalized";
}

IcpTarget::IcpTarget(CloudNormal::ConstPtr cloud, const IcpSettings& settings) : cloud_(std::move(cloud))
{
  if (!cloud_) return;
  for (double voxel : settings.coarse_levels)
  {
    if (!(voxel > 0.0)) continue;
    DownsampleSettings coarse;
    coarse.voxel_size = voxel;
    coarse.min_range = 0.0;
    coarse.max_range = 1e6;
    levels_.push_back(std::make_unique<Level>(*downsample(*cloud_, coarse), voxel, settings));
  }
  if (settings.target_plane_radius > 0.0)
  {
    Cloud positions;
    pcl::copyPointCloud(*cloud_, positions);
    NormalSettings planes;
    planes.radius = settings.target_plane_radius;
    planes.smooth_positions = true;
    planes.num_threads = settings.num_threads;
    // The photometric term compares colors where they were measured, before the refit moved them.
    const bool photometric = settings.photometric_weight > 0.0;
    std::vector<uint32_t> source_indices;
    const CloudNormal::Ptr refit =
        computeNormals(positions, planes, Eigen::Vector3f::Zero(), photometric ? &source_indices : nullptr);
    std::vector<Vec3> measured;
    measured.reserve(source_indices.size());
    for (const uint32_t index : source_indices) measured.emplace_back(positions.points[index].getVector3fMap());
    levels_.push_back(std::make_unique<Level>(*refit, 0.0, settings, photometric ? &measured : nullptr));
  }
  else
    levels_.push_back(std::make_unique<Level>(*cloud_, 0.0, settings));
}

IcpTarget::~IcpTarget() = default;

size_t IcpTarget::size() const { return levels_.empty() ? 0 : levels_.back()->points.size(); }

namespace
{
struct SourceLevel
{
  std::vector<Vec3> points;
  std::vector<Vec3> normals;
  std::vector<float> intensities;  // only with the photometric term
};

// The valid points of `cloud`, thinned by an even stride to at most `max_points` (0 = all).
// Only the kept points are copied: a frame has ~100k points and keeps a few thousand.
SourceLevel sourceLevel(const CloudNormal& cloud, int max_points, bool with_intensities)
{
  const auto valid = [](const PointNormal& p) {
    return p.getVector3fMap().allFinite() && p.getNormalVector3fMap().allFinite();
  };
  const size_t count = static_cast<size_t>(std::count_if(cloud.points.begin(), cloud.points.end(), valid));
  const size_t kept = max_points > 0 ? std::min(count, static_cast<size_t>(max_points)) : count;
  SourceLevel level;
  level.points.reserve(kept);
  level.normals.reserve(kept);
  if (with_intensities) level.intensities.reserve(kept);
  // The k-th kept point is the floor(k * count / kept)-th valid one.
  const double stride = kept > 0 ? static_cast<double>(count) / kept : 1.0;
  size_t valid_index = 0;
  for (const auto& p : cloud.points)
  {
    if (level.points.size() == kept) break;
    if (!valid(p)) continue;
    if (valid_index++ != static_cast<size_t>(level.points.size() * stride)) continue;
    level.points.emplace_back(p.getVector3fMap());
    level.normals.emplace_back(p.getNormalVector3fMap());
    if (with_intensities) level.intensities.push_back(photometric::intensity(p));
  }
  return level;
}

// One Gauss-Newton linearization of all correspondences at the current estimate.
// Rotations are linearized about `pivot` (the source centroid in the target frame): about the
// camera origin, a rotation and a translation of a distant object are nearly collinear and
// Gauss-Newton overshoots.
// A correspondence as the degeneracy measure sees it: the source point in the target frame and
// the target's normal there.
using PlaneMatch = std::pair<Vec3, Vec3>;

// One thread's correspondences, its vector's ends on a cache line of their own (see Accumulator).
struct alignas(64) ThreadMatches
{
  std::vector<PlaneMatch> matches;
};

// With `matches`, the accepted correspondences are also returned, in source order.
Accumulator linearize(const IcpTarget::Level& target, const SourceLevel& source, const Isometry& T,
                      const Vec3& pivot, double max_distance, const IcpSettings& settings,
                      std::vector<PlaneMatch>* matches = nullptr)
{
  // A kernel much narrower than the correspondence bound down-weights exactly the large residuals
  // that carry an uncorrected motion, and Gauss-Newton crawls; so it widens with the bound.
  const double kernel_scale =
      settings.robust_kernel_scale > 0.0 ? std::max(settings.robust_kernel_scale, max_distance / 2.0) : 0.0;
  const Eigen::Matrix3f R = T.linear().cast<float>();
  const Vec3 t = T.translation().cast<float>();
  const float max_sq = static_cast<float>(max_distance * max_distance);
  const bool generalized = settings.variant == IcpVariant::Generalized;
  const int n = static_cast<int>(source.points.size());
  const bool photometric =
      settings.photometric_weight > 0.0 && !target.gradients.empty() && !source.intensities.empty();
  const double photometric_scale = settings.photometric_weight * (generalized ? kPlaneInformation : 1.0);
  const float min_normal_cosine = static_cast<float>(std::cos(settings.max_normal_angle_deg * M_PI / 180.0));

  const int threads = std::max(1, settings.num_threads);
  std::vector<Accumulator> partial(threads);
  std::vector<ThreadMatches> partial_matches(matches ? threads : 0);
#pragma omp parallel for num_threads(threads) schedule(static)
  for (int i = 0; i < n; ++i)
  {
    Accumulator& acc = partial[omp_get_thread_num()];
    const Vec3 p = R * source.points[i] + t;
    NearestWithin nearest(max_sq);
    target.tree.findNeighbors(nearest, p.data(), nanoflann::SearchParams());
    if (!nearest.found()) continue;
    const uint32_t j = nearest.index();
    const Vec3& q = target.points[j];
    const Vec3& nq = target.normals[j];
    if (std::abs(nq.dot(R * source.normals[i])) < min_normal_cosine) continue;
    if (matches) partial_matches[omp_get_thread_num()].matches.emplace_back(p, nq);
    const Eigen::Vector3d pd = (p - pivot).cast<double>();
    const double plane_residual = nq.dot(p - q);
    const double squared = plane_residual * plane_residual;
    const double depth_weight = settings.depth_noise_weighting ? depth_noise::weight(source.points[i].z()) : 1.0;
    const double w = robustWeight(squared, kernel_scale) * depth_weight;

    if (!generalized)
    {
      Vec6 J;
      J.head<3>() = pd.cross(nq.cast<double>());
      J.tail<3>() = nq.cast<double>();
      acc.H.noalias() += w * J * J.transpose();
      acc.b.noalias() += w * plane_residual * J;
    }
    else
    {
      const Eigen::Matrix3f source_cov = R * planeCovariance(source.normals[i]) * R.transpose();
      const Eigen::Matrix3d information = (target.covariances[j] + source_cov).cast<double>().inverse();
      const Eigen::Vector3d d = (q - p).cast<double>();
      Eigen::Matrix<double, 3, 6> J;
      J.leftCols<3>() = skew(pd);
      J.rightCols<3>() = -Eigen::Matrix3d::Identity();
      const Eigen::Matrix<double, 6, 3> JtO = J.transpose() * information;
      acc.H.noalias() += w * JtO * J;
      acc.b.noalias() += w * JtO * d;
    }
    if (photometric && source.intensities[i] >= 0.0f && target.intensities[j] >= 0.0f &&
        target.gradients[j].squaredNorm() > 0.0f)
    {
      // The same form as a point-to-plane row, the gradient in place of the normal.
      const Vec3& gradient = target.gradients[j];
      const Vec3& sample = target.anchors.empty() ? q : target.anchors[j];
      const double r = photometric::residual(p, source.intensities[i], sample, nq, target.intensities[j], gradient);
      const double wc = photometric_scale * depth_weight *
                        robustWeight(r * r, kernel_scale > 0.0 ? kIntensityKernelScale : 0.0);
      Vec6 J;
      J.head<3>() = pd.cross(gradient.cast<double>());
      J.tail<3>() = gradient.cast<double>();
      acc.H.noalias() += wc * J * J.transpose();
      acc.b.noalias() += wc * r * J;
    }
    acc.squared_residuals += squared;
    ++acc.inliers;
  }
  Accumulator total;
  for (const auto& acc : partial) total.add(acc);
  if (matches)
  {
    // A static schedule hands each thread one contiguous range, in thread order.
    matches->clear();
    for (const auto& part : partial_matches) matches->insert(matches->end(), part.matches.begin(), part.matches.end());
  }
  return total;
}

// Smallest eigenvalue of the normal matrix of point-to-plane constraints, normalized so that it
// does not depend on the number of points or the scene's size: rotations are measured about the
// inliers' centroid and scaled by their spread.
double degeneracyMeasure(const std::vector<PlaneMatch>& matches)
{
  if (matches.size() < 6) return 0.0;
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  for (const auto& m : matches) centroid += m.first.cast<double>();
  centroid /= matches.size();
  double spread = 0.0;
  for (const auto& m : matches) spread += (m.first.cast<double>() - centroid).squaredNorm();
  spread = std::sqrt(spread / matches.size());
  if (!(spread > 1e-9)) return 0.0;

  Mat6 H = Mat6::Zero();
  for (const auto& m : matches)
  {
    Vec6 J;
    const Eigen::Vector3d n = m.second.cast<double>();
    J.head<3>() = ((m.first.cast<double>() - centroid) / spread).cross(n);
    J.tail<3>() = n;
    H.noalias() += J * J.transpose();
  }
  H /= static_cast<double>(matches.size());
  return Eigen::SelfAdjointEigenSolver<Mat6>(H, Eigen::EigenvaluesOnly).eigenvalues()(0);
}

// Bad input: points that all lie within a micrometre of each other span no surface, however many.
bool allCoincide(const std::vector<Vec3>& points)
{
  for (const Vec3& p : points)
    if ((p - points.front()).squaredNorm() > 1e-12f) return false;
  return true;
}

RegistrationResult failure(const std::string& reason, const Isometry& init)
{
  RegistrationResult result;
  result.T_target_source = init;
  result.reason = reason;
  return result;
}
}  // namespace

RegistrationResult alignIcp(const IcpTarget& target, const CloudNormal& source,
                            const Isometry& init_T_target_source, const IcpSettings& settings,
                            const SourceMotion* source_motion)
{
  const auto start = std::chrono::steady_clock::now();
  const auto elapsed_ms = [&start] {
    return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  };
  if (!init_T_target_source.matrix().allFinite())
    return failure("initial guess is not finite", Isometry::Identity());
  if (target.size() < 6)
    return failure("target has " + std::to_string(target.size()) + " valid points", init_T_target_source);

  const bool photometric = settings.photometric_weight > 0.0;
  const SourceLevel full_source = sourceLevel(source, settings.max_source_points, photometric);
  if (full_source.points.size() < 6)
    return failure("source has " + std::to_string(full_source.points.size()) + " valid points",
                   init_T_target_source);
  if (allCoincide(target.levels().back()->points))
    return failure("the target's points all coincide", init_T_target_source);
  if (allCoincide(full_source.points)) return failure("the source's points all coincide", init_T_target_source);

  // The rows' times, and the points as the source holds them, for a source that follows the estimate.
  const bool follows = source_motion && source_motion->readout_time > 0.0 && source_motion->seconds > 0.0 &&
                       source_motion->intrinsics.valid();
  std::vector<double> row_times;
  SourceLevel moving;
  if (follows)
  {
    row_times.reserve(full_source.points.size());
    for (const Vec3& p : full_source.points)
      row_times.push_back(rowTime(p, source_motion->intrinsics, source_motion->readout_time));
    moving = full_source;
  }
  const RowMotion compensated =
      follows ? RowMotion::of(source_motion->compensated, source_motion->seconds) : RowMotion();
  const auto follow = [&](const Isometry& T_target_source) {
    moving.points = full_source.points;
    moving.normals = full_source.normals;
    const Isometry step = source_motion->T_target_previous.inverse() * T_target_source;
    moveRows(RowMotion::of(step, source_motion->seconds) - compensated, row_times, &moving.points, &moving.normals);
  };

  Isometry T = orthonormalized(init_T_target_source);
  RegistrationResult result;
  double distance = settings.max_correspondence_distance;
  const double shrink = 0.7;
  bool converged = false;
  Accumulator last;
  // The last linearization's correspondences: the result is reported from them instead of
  // searching them once more after the final (below tolerance) update.
  std::vector<PlaneMatch> matches;
  const auto& levels = target.levels();
  for (size_t level_index = 0; level_index < levels.size(); ++level_index)
  {
    const IcpTarget::Level& level = *levels[level_index];
    SourceLevel coarse;
    const SourceLevel* src = follows ? &moving : &full_source;
    if (level.voxel_size > 0.0)
    {
      DownsampleSettings down;
      down.voxel_size = level.voxel_size;
      down.min_range = 0.0;
      down.max_range = 1e6;
      coarse = sourceLevel(*downsample(source, down), settings.max_source_points, photometric);
      src = &coarse;
    }
    const bool finest = level_index + 1 == levels.size();
    const double min_distance = std::max(settings.min_correspondence_distance, 2.0 * level.voxel_size);
    const double radius = std::max(1e-3, spread(src->points));
    converged = false;
    // The rows follow the estimate until it moves by less than ten times the tolerances; moving the
    // source on after that would keep the last updates jittering above them.
    bool following = follows && src == &moving;
    for (int iteration = 0; iteration < settings.max_iterations; ++iteration)
    {
      if (following) follow(T);
      const Vec3 pivot = centroid(src->points, T);
      last = linearize(level, *src, T, pivot, distance, settings, finest ? &matches : nullptr);
      ++result.iterations;
      if (last.inliers < 6) break;
      // Levenberg-style damping keeps a nearly singular system (a wall) from exploding.
      Mat6 H = last.H;
      H.diagonal().array() += 1e-6 * (1.0 + H.diagonal().maxCoeff());
      Vec6 xi = H.ldlt().solve(-last.b);
      if (!xi.allFinite()) break;
      // The linearization holds only as far as its correspondences reach: a step that would move
      // a typical point farther than the correspondence distance is cut to that length, so a
      // large motion is approached in bounded steps instead of overshot.
      const double motion = xi.tail<3>().norm() + xi.head<3>().norm() * radius;
      if (motion > distance) xi *= distance / motion;
      const Eigen::Translation3d to_pivot(pivot.cast<double>());
      T = to_pivot * expSE3(xi) * to_pivot.inverse() * T;
      // The bound shrinks with the iterations, but not below what the estimate still moves.
      distance = std::max(min_distance, std::min(distance, std::max(distance * shrink, 2.0 * std::min(motion, distance))));
      following = following && !(xi.head<3>().norm() < 10.0 * settings.rotation_tolerance_rad &&
                                  xi.tail<3>().norm() < 10.0 * settings.translation_tolerance);
      if (xi.head<3>().norm() < settings.rotation_tolerance_rad && xi.tail<3>().norm() < settings.translation_tolerance)
      {
        converged = true;
        break;
      }
    }
    if (finest) break;
  }

  T = orthonormalized(T);
  result.T_target_source = T;
  result.inliers = last.inliers;
  result.fitness = static_cast<double>(last.inliers) / full_source.points.size();
  result.rms = last.inliers > 0 ? std::sqrt(last.squared_residuals / last.inliers) : 0.0;
  result.min_eigenvalue = degeneracyMeasure(matches);
  result.degenerate = result.min_eigenvalue < settings.degeneracy_threshold;
  result.time_ms = elapsed_ms();
  if (!T.matrix().allFinite())
  {
    result = failure("the estimate diverged to a non-finite transform", init_T_target_source);
    result.time_ms = elapsed_ms();
    return result;
  }
  if (last.inliers < settings.min_inliers)
    result.reason = "only " + std::to_string(last.inliers) + " inlier correspondences";
  else if (!converged)
    result.reason = "no convergence within " + std::to_string(settings.max_iterations) + " iterations";
  result.converged = result.reason.empty();
  return result;
}

RegistrationResult alignIcp(const CloudNormal::ConstPtr& target, const CloudNormal& source,
                            const Isometry& init_T_target_source, const IcpSettings& settings)
{
  if (!target) return failure("no target cloud", init_T_target_source);
  const IcpTarget prepared(target, settings);
  return alignIcp(prepared, source, init_T_target_source, settings);
}
}  // namespace kinect_mapping
