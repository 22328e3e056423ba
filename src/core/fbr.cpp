#include <kinect_mapping/fbr.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <omp.h>

#include "descriptor_matching.h"
#include "neighbour_grid.h"

#if defined(__GNUC__) && defined(__x86_64__)
#include <immintrin.h>
#define KINECT_MAPPING_AVX2_MATCHING 1
#endif

namespace kinect_mapping
{
namespace
{
using Clock = std::chrono::steady_clock;
using descriptor_matching::bruteForceNearest;
using descriptor_matching::NearestNeighbours;
using descriptor_matching::RowMatrix;

struct Correspondence
{
  Eigen::Vector3f source;
  Eigen::Vector3f target;
};

/// Rows of `descriptors` and their keypoints, keeping only finite ones.
struct ValidFeatures
{
  RowMatrix descriptors;
  std::vector<Eigen::Vector3f> keypoints;
};

ValidFeatures validFeatures(const FeatureSet& features)
{
  std::vector<Eigen::Index> keep;
  keep.reserve(features.keypoints.size());
  for (Eigen::Index i = 0; i < features.descriptors.rows(); ++i)
    if (features.descriptors.row(i).allFinite() && features.keypoints[i].allFinite()) keep.push_back(i);
  ValidFeatures valid;
  valid.descriptors.resize(static_cast<Eigen::Index>(keep.size()), features.descriptors.cols());
  valid.keypoints.reserve(keep.size());
  for (std::size_t k = 0; k < keep.size(); ++k)
  {
    valid.descriptors.row(static_cast<Eigen::Index>(k)) = features.descriptors.row(keep[k]);
    valid.keypoints.push_back(features.keypoints[keep[k]]);
  }
  return valid;
}
}  // namespace

namespace descriptor_matching
{
/// Exhaustive search in descriptor space as one matrix product per block of queries: with a few
/// thousand 33- to 125-dimensional descriptors this beats a kd-tree, which degrades to a linear scan in
/// that many dimensions.
void portableNearest(const RowMatrix& queries, const RowMatrix& refs, int num_threads, NearestNeighbours* query_nn,
                     std::vector<int>* ref_best)
{
  const Eigen::Index nq = queries.rows();
  const Eigen::Index nr = refs.rows();
  const Eigen::VectorXf query_sq = queries.rowwise().squaredNorm();
  const Eigen::VectorXf ref_sq = refs.rowwise().squaredNorm();
  const float inf = std::numeric_limits<float>::infinity();

  query_nn->best.assign(nq, -1);
  query_nn->best_sq.assign(nq, inf);
  query_nn->second_sq.assign(nq, inf);
  std::vector<float> ref_best_sq(nr, inf);
  ref_best->assign(nr, -1);

  constexpr Eigen::Index kBlock = 256;
  const int blocks = static_cast<int>((nq + kBlock - 1) / kBlock);
#pragma omp parallel num_threads(std::max(1, num_threads))
  {
    std::vector<float> local_sq(nr, inf);
    std::vector<int> local_best(nr, -1);
    Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> dots;
#pragma omp for schedule(dynamic, 1)
    for (int b = 0; b < blocks; ++b)
    {
      const Eigen::Index begin = b * kBlock;
      const Eigen::Index rows = std::min(kBlock, nq - begin);
      dots.noalias() = queries.middleRows(begin, rows) * refs.transpose();
      for (Eigen::Index i = 0; i < rows; ++i)
      {
        const Eigen::Index q = begin + i;
        float d1 = inf, d2 = inf;
        int best = -1;
        for (Eigen::Index r = 0; r < nr; ++r)
        {
          const float d = std::max(0.0f, query_sq[q] + ref_sq[r] - 2.0f * dots(i, r));
          if (d < d1)
          {
            d2 = d1;
            d1 = d;
            best = static_cast<int>(r);
          }
          else if (d < d2)
            d2 = d;
          if (d < local_sq[r])
          {
            local_sq[r] = d;
            local_best[r] = static_cast<int>(q);
          }
        }
        query_nn->best[q] = best;
        query_nn->best_sq[q] = d1;
        query_nn->second_sq[q] = d2;
      }
    }
#pragma omp critical
    for (Eigen::Index r = 0; r < nr; ++r)
    {
      // Ties go to the lower query index so the outcome does not depend on thread scheduling.
      if (local_best[r] < 0) continue;
      if (local_sq[r] < ref_best_sq[r] ||
          (local_sq[r] == ref_best_sq[r] && (*ref_best)[r] >= 0 && local_best[r] < (*ref_best)[r]) ||
          (*ref_best)[r] < 0)
      {
        ref_best_sq[r] = local_sq[r];
        (*ref_best)[r] = local_best[r];
      }
    }
  }
}

#ifdef KINECT_MAPPING_AVX2_MATCHING
/// The same search with AVX2 and FMA, for the CPUs that have them (the library is built for plain
/// x86-64): tiles of 4 queries x 16 references keep their dot products in registers, and the
/// bookkeeping of the two nearest references per query and the nearest query per reference runs
/// 8 references at a time. About five times faster than the Eigen product and scalar scan above.
/// Ties go to the lower index, as there.
__attribute__((target("avx2,fma"))) void avx2Nearest(const RowMatrix& queries, const RowMatrix& refs, int num_threads,
                                                       NearestNeighbours* query_nn, std::vector<int>* ref_best)
{
  const int nq = static_cast<int>(queries.rows());
  const int nr = static_cast<int>(refs.rows());
  const int dims = static_cast<int>(queries.cols());
  const int nr_pad = (nr + 15) / 16 * 16;
  const float inf = std::numeric_limits<float>::infinity();

  // References dimension-major, padded with zero rows of infinite norm that are never the nearest.
  std::vector<float> refs_t(static_cast<std::size_t>(dims) * nr_pad, 0.0f);
  std::vector<float> ref_sq(nr_pad, inf);
  for (int r = 0; r < nr; ++r)
  {
    for (int k = 0; k < dims; ++k) refs_t[static_cast<std::size_t>(k) * nr_pad + r] = refs(r, k);
    ref_sq[r] = refs.row(r).squaredNorm();
  }
  const Eigen::VectorXf query_sq = queries.rowwise().squaredNorm();

  query_nn->best.assign(nq, -1);
  query_nn->best_sq.assign(nq, inf);
  query_nn->second_sq.assign(nq, inf);
  ref_best->assign(nr, -1);
  std::vector<float> ref_best_sq(nr, inf);

  const int tiles = (nq + 3) / 4;
#pragma omp parallel num_threads(std::max(1, num_threads))
  {
    std::vector<float> column_sq(nr_pad, inf);
    std::vector<int> column_best(nr_pad, -1);
    std::vector<float> tail(static_cast<std::size_t>(4) * dims, 0.0f);
    const __m256i lanes = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
    const __m256 two = _mm256_set1_ps(2.0f);
#pragma omp for schedule(dynamic, 8)
    for (int t = 0; t < tiles; ++t)
    {
      const int q0 = 4 * t;
      const int count = std::min(4, nq - q0);
      const float* rows = queries.data() + static_cast<std::size_t>(q0) * dims;
      if (count < 4)
      {
        std::fill(tail.begin(), tail.end(), 0.0f);
        std::copy(rows, rows + static_cast<std::size_t>(count) * dims, tail.begin());
        rows = tail.data();
      }
      // A missing query has infinite norm: it never becomes a reference's nearest.
      float qsq[4];
      for (int q = 0; q < 4; ++q) qsq[q] = q < count ? query_sq[q0 + q] : inf;
      __m256 b1[4], b2[4];
      __m256i i1[4];
      for (int q = 0; q < 4; ++q)
      {
        b1[q] = b2[q] = _mm256_set1_ps(inf);
        i1[q] = _mm256_set1_epi32(-1);
      }
      for (int r0 = 0; r0 < nr_pad; r0 += 16)
      {
        __m256 acc[4][2];
        for (int q = 0; q < 4; ++q) acc[q][0] = acc[q][1] = _mm256_setzero_ps();
        for (int k = 0; k < dims; ++k)
        {
          const float* column = &refs_t[static_cast<std::size_t>(k) * nr_pad + r0];
          const __m256 lo = _mm256_loadu_ps(column);
          const __m256 hi = _mm256_loadu_ps(column + 8);
          for (int q = 0; q < 4; ++q)
          {
            const __m256 x = _mm256_broadcast_ss(rows + q * dims + k);
            acc[q][0] = _mm256_fmadd_ps(x, lo, acc[q][0]);
            acc[q][1] = _mm256_fmadd_ps(x, hi, acc[q][1]);
          }
        }
        for (int h = 0; h < 2; ++h)
        {
          const int r = r0 + 8 * h;
          const __m256 rsq = _mm256_loadu_ps(&ref_sq[r]);
          const __m256i index = _mm256_add_epi32(_mm256_set1_epi32(r), lanes);
          __m256 col_sq = _mm256_loadu_ps(&column_sq[r]);
          __m256i col_best = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(&column_best[r]));
          for (int q = 0; q < 4; ++q)
          {
            // |q - r|^2 - |q|^2: the query's own norm does not change which reference is nearest.
            const __m256 e = _mm256_fnmadd_ps(two, acc[q][h], rsq);
            const __m256 below1 = _mm256_cmp_ps(e, b1[q], _CMP_LT_OQ);
            const __m256 below2 = _mm256_cmp_ps(e, b2[q], _CMP_LT_OQ);
            b2[q] = _mm256_blendv_ps(_mm256_blendv_ps(b2[q], e, below2), b1[q], below1);
            b1[q] = _mm256_blendv_ps(b1[q], e, below1);
            i1[q] = _mm256_castps_si256(
                _mm256_blendv_ps(_mm256_castsi256_ps(i1[q]), _mm256_castsi256_ps(index), below1));
            const __m256 d = _mm256_add_ps(_mm256_set1_ps(qsq[q]), e);
            const __m256 below = _mm256_cmp_ps(d, col_sq, _CMP_LT_OQ);
            col_sq = _mm256_blendv_ps(col_sq, d, below);
            col_best = _mm256_castps_si256(_mm256_blendv_ps(
                _mm256_castsi256_ps(col_best), _mm256_castsi256_ps(_mm256_set1_epi32(q0 + q)), below));
          }
          _mm256_storeu_ps(&column_sq[r], col_sq);
          _mm256_storeu_si256(reinterpret_cast<__m256i*>(&column_best[r]), col_best);
        }
      }
      for (int q = 0; q < count; ++q)
      {
        alignas(32) float v1[8], v2[8];
        alignas(32) int j1[8];
        _mm256_store_ps(v1, b1[q]);
        _mm256_store_ps(v2, b2[q]);
        _mm256_store_si256(reinterpret_cast<__m256i*>(j1), i1[q]);
        int lane = 0;
        for (int l = 1; l < 8; ++l)
          if (v1[l] < v1[lane] || (v1[l] == v1[lane] && j1[l] >= 0 && (j1[lane] < 0 || j1[l] < j1[lane]))) lane = l;
        float second = v2[lane];
        for (int l = 0; l < 8; ++l)
          if (l != lane) second = std::min(second, v1[l]);
        query_nn->best[q0 + q] = j1[lane];
        query_nn->best_sq[q0 + q] = std::max(0.0f, qsq[q] + v1[lane]);
        query_nn->second_sq[q0 + q] = std::max(0.0f, qsq[q] + second);
      }
    }
#pragma omp critical
    for (int r = 0; r < nr; ++r)
    {
      if (column_best[r] < 0) continue;
      if ((*ref_best)[r] < 0 || column_sq[r] < ref_best_sq[r] ||
          (column_sq[r] == ref_best_sq[r] && column_best[r] < (*ref_best)[r]))
      {
        ref_best_sq[r] = column_sq[r];
        (*ref_best)[r] = column_best[r];
      }
    }
  }
}

bool avx2Available()
{
  static const bool avx2 = __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
  return avx2;
}
#else
bool avx2Available() { return false; }

void avx2Nearest(const RowMatrix& queries, const RowMatrix& refs, int num_threads, NearestNeighbours* query_nn,
                 std::vector<int>* ref_best)
{
  portableNearest(queries, refs, num_threads, query_nn, ref_best);
}
#endif

void bruteForceNearest(const RowMatrix& queries, const RowMatrix& refs, int num_threads, NearestNeighbours* query_nn,
                       std::vector<int>* ref_best)
{
  if (avx2Available())
    avx2Nearest(queries, refs, num_threads, query_nn, ref_best);
  else
    portableNearest(queries, refs, num_threads, query_nn, ref_best);
}
}  // namespace descriptor_matching

namespace
{
std::uint64_t splitmix64(std::uint64_t* state)
{
  std::uint64_t z = (*state += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

/// The three correspondences of RANSAC iteration `iteration`, distinct; seeding per iteration keeps
/// the samples independent of how iterations are spread over threads.
void drawSample(unsigned seed, std::uint64_t iteration, int n, int* sample)
{
  std::uint64_t state = (static_cast<std::uint64_t>(seed) << 32) ^ (iteration * 0xD1B54A32D192ED03ull);
  for (int k = 0; k < 3;)
  {
    const int candidate = static_cast<int>(splitmix64(&state) % static_cast<std::uint64_t>(n));
    bool repeated = false;
    for (int j = 0; j < k; ++j) repeated = repeated || sample[j] == candidate;
    if (!repeated) sample[k++] = candidate;
  }
}

bool edgesAgree(const std::vector<Correspondence>& c, const int* s, double similarity, double min_edge)
{
  static constexpr int kEdges[3][2] = {{0, 1}, {1, 2}, {0, 2}};
  for (const auto& e : kEdges)
  {
    const float ds = (c[s[e[0]]].source - c[s[e[1]]].source).norm();
    const float dt = (c[s[e[0]]].target - c[s[e[1]]].target).norm();
    // Short edges make the rotation of the sample ill-conditioned.
    if (ds < min_edge || dt < min_edge) return false;
    if (std::min(ds, dt) < similarity * std::max(ds, dt)) return false;
  }
  return true;
}

int countInliers(const std::vector<Correspondence>& c, const Eigen::Matrix4f& T, float threshold_sq)
{
  const Eigen::Matrix3f R = T.topLeftCorner<3, 3>();
  const Eigen::Vector3f t = T.topRightCorner<3, 1>();
  int inliers = 0;
  for (const auto& x : c) inliers += (R * x.source + t - x.target).squaredNorm() < threshold_sq;
  return inliers;
}

std::vector<int> inliersOf(const std::vector<Correspondence>& c, const Eigen::Matrix4d& T, double threshold)
{
  const Eigen::Matrix3d R = T.topLeftCorner<3, 3>();
  const Eigen::Vector3d t = T.topRightCorner<3, 1>();
  std::vector<int> inliers;
  for (int i = 0; i < static_cast<int>(c.size()); ++i)
    if ((R * c[i].source.cast<double>() + t - c[i].target.cast<double>()).norm() < threshold) inliers.push_back(i);
  return inliers;
}

/// Least-squares rigid fit on the given correspondences, in double precision: the sums over a full
/// frame's inliers lose digits in float.
Eigen::Matrix4d fit(const std::vector<Correspondence>& c, const std::vector<int>& subset)
{
  Eigen::Matrix3Xd src(3, subset.size()), dst(3, subset.size());
  for (std::size_t k = 0; k < subset.size(); ++k)
  {
    src.col(static_cast<Eigen::Index>(k)) = c[subset[k]].source.cast<double>();
    dst.col(static_cast<Eigen::Index>(k)) = c[subset[k]].target.cast<double>();
  }
  return Eigen::umeyama(src, dst, false);
}

/// Point-to-point ICP on the keypoints themselves from `T`: each source keypoint paired with the
/// nearest target keypoint within `distance`. A descriptor match often picks a keypoint next to the
/// right one (their histograms differ little), and over a face or an edge those errors lean the same
/// way; the nearest keypoint in space is off only by the sampling.
Eigen::Matrix4d refineOnKeypoints(const std::vector<Eigen::Vector3f>& source,
                                  const std::vector<Eigen::Vector3f>& target, Eigen::Matrix4d T, double distance,
                                  const FbrSettings& settings)
{
  const grid::NeighbourGrid target_grid(target, distance);
  const float distance_sq = static_cast<float>(distance * distance);
  std::vector<Correspondence> pairs(source.size());
  std::vector<char> paired(source.size());
  for (int round = 0; round < settings.refine_iterations; ++round)
  {
    const Eigen::Matrix3f R = T.topLeftCorner<3, 3>().cast<float>();
    const Eigen::Vector3f t = T.topRightCorner<3, 1>().cast<float>();
#pragma omp parallel for num_threads(std::max(1, settings.num_threads)) schedule(static)
    for (int i = 0; i < static_cast<int>(source.size()); ++i)
    {
      const Eigen::Vector3f moved = R * source[i] + t;
      const int j = target_grid.nearest(moved, distance_sq);
      paired[i] = j >= 0;
      if (j >= 0) pairs[i] = {source[i], target[j]};
    }
    std::vector<int> subset;
    for (int i = 0; i < static_cast<int>(source.size()); ++i)
      if (paired[i]) subset.push_back(i);
    if (subset.size() < 3) break;
    const Eigen::Matrix4d fitted = fit(pairs, subset);
    if (!fitted.allFinite()) break;
    const Eigen::Matrix4d step = fitted * T.inverse();
    T = fitted;
    if (step.topRightCorner<3, 1>().norm() < 1e-4 &&
        Eigen::AngleAxisd(Eigen::Matrix3d(step.topLeftCorner<3, 3>())).angle() < 1e-4)
      break;
  }
  return T;
}

RegistrationResult fail(RegistrationResult result, const std::string& reason, Clock::time_point start)
{
  result.converged = false;
  result.T_target_source = Isometry::Identity();
  result.reason = reason;
  result.time_ms = std::chrono::duration<double, std::milli>(Clock::now() - start).count();
  return result;
}
}  // namespace

double inlierDistance(const FbrSettings& settings)
{
  return settings.inlier_distance > 0.0 ? settings.inlier_distance : 2.5 * settings.voxel_size;
}

RegistrationResult alignFeatures(const FeatureSet& target, const FeatureSet& source, const FbrSettings& settings)
{
  const auto start = Clock::now();
  RegistrationResult result;

  const double threshold = inlierDistance(settings);
  if (!(threshold > 0.0) || settings.ransac_iterations < 1 || !(settings.ratio_test > 0.0) ||
      !(settings.edge_length_similarity >= 0.0 && settings.edge_length_similarity < 1.0) ||
      !(settings.confidence > 0.0 && settings.confidence < 1.0))
    return fail(result, "invalid settings", start);

  const std::size_t min_keypoints = static_cast<std::size_t>(std::max(3, settings.min_inliers));
  if (target.keypoints.size() < min_keypoints || source.keypoints.size() < min_keypoints)
    return fail(result,
                "too few keypoints (target " + std::to_string(target.keypoints.size()) + ", source " +
                    std::to_string(source.keypoints.size()) + ", need " + std::to_string(min_keypoints) + ")",
                start);
  if (target.descriptors.size() == 0 || source.descriptors.size() == 0) return fail(result, "no descriptors", start);
  if (target.descriptor_type != source.descriptor_type)
    return fail(result,
                "descriptor types differ (target " + toString(target.descriptor_type) + ", source " +
                    toString(source.descriptor_type) + ")",
                start);
  if (target.descriptors.cols() != source.descriptors.cols())
    return fail(result, "descriptor sizes differ", start);
  if (target.descriptors.rows() != static_cast<Eigen::Index>(target.keypoints.size()) ||
      source.descriptors.rows() != static_cast<Eigen::Index>(source.keypoints.size()))
    return fail(result, "descriptor count does not match keypoint count", start);

  const ValidFeatures tgt = validFeatures(target);
  const ValidFeatures src = validFeatures(source);
  if (tgt.keypoints.size() < min_keypoints || src.keypoints.size() < min_keypoints)
    return fail(result, "too few keypoints with finite descriptors", start);

  NearestNeighbours src_nn;
  std::vector<int> tgt_best;
  bruteForceNearest(src.descriptors, tgt.descriptors, settings.num_threads, &src_nn, &tgt_best);

  const bool ratio_on = settings.ratio_test < 1.0;
  const float ratio_sq = static_cast<float>(settings.ratio_test * settings.ratio_test);
  std::vector<Correspondence> correspondences;
  correspondences.reserve(src.keypoints.size());
  for (std::size_t i = 0; i < src.keypoints.size(); ++i)
  {
    const int j = src_nn.best[i];
    if (j < 0) continue;
    if (settings.mutual_check && tgt_best[j] != static_cast<int>(i)) continue;
    // Strict, so identical descriptors (a flat wall, a constant histogram) never pass.
    if (ratio_on && !(src_nn.best_sq[i] < ratio_sq * src_nn.second_sq[i])) continue;
    correspondences.push_back({src.keypoints[i], tgt.keypoints[j]});
  }
  const int n = static_cast<int>(correspondences.size());
  if (n == 0) return fail(result, "all correspondences rejected by the mutual check / ratio test", start);
  if (n < std::max(3, settings.min_inliers))
    return fail(result, "too few correspondences (" + std::to_string(n) + ")", start);

  const float threshold_sq = static_cast<float>(threshold * threshold);
  const double log_miss = std::log(1.0 - settings.confidence);
  constexpr int kBatch = 1024;
  std::vector<int> batch_inliers(kBatch);
  std::vector<Eigen::Matrix4f> batch_T(kBatch);
  int best_inliers = 0;
  Eigen::Matrix4f best_T = Eigen::Matrix4f::Identity();
  long needed = settings.ransac_iterations;
  long drawn = 0;
  while (drawn < needed)
  {
    const int count = static_cast<int>(std::min<long>(kBatch, needed - drawn));
#pragma omp parallel for num_threads(std::max(1, settings.num_threads)) schedule(static)
    for (int k = 0; k < count; ++k)
    {
      batch_inliers[k] = 0;
      int s[3];
      drawSample(settings.seed, static_cast<std::uint64_t>(drawn + k), n, s);
      if (!edgesAgree(correspondences, s, settings.edge_length_similarity, threshold)) continue;
      // In double, which costs nothing for three points.
      Eigen::Matrix3d a, b;
      for (int m = 0; m < 3; ++m)
      {
        a.col(m) = correspondences[s[m]].source.cast<double>();
        b.col(m) = correspondences[s[m]].target.cast<double>();
      }
      const Eigen::Matrix4f T = Eigen::umeyama(a, b, false).cast<float>();
      if (!T.allFinite()) continue;
      batch_T[k] = T;
      batch_inliers[k] = countInliers(correspondences, T, threshold_sq);
    }
    for (int k = 0; k < count; ++k)
      if (batch_inliers[k] > best_inliers)
      {
        best_inliers = batch_inliers[k];
        best_T = batch_T[k];
      }
    drawn += count;
    // The classic bound on the samples needed to draw one all-inlier triple with the given confidence.
    const double w = static_cast<double>(best_inliers) / n;
    const double p_good = w * w * w;
    if (p_good >= 1.0)
      needed = std::min<long>(needed, drawn);
    else if (p_good > 0.0)
      needed = std::min<long>(needed, static_cast<long>(std::ceil(log_miss / std::log1p(-p_good))));
  }
  result.iterations = static_cast<int>(drawn);
  if (best_inliers < 3) return fail(result, "no consistent sample among " + std::to_string(n) + " correspondences", start);

  // Refit on all inliers of the best sample until the inlier set settles, then again within a tighter
  // distance: a wide RANSAC threshold admits correspondences that are off by most of it, and on a small
  // object those tilt the fit by degrees. A refit that loses inliers is discarded.
  Eigen::Matrix4d T = best_T.cast<double>();
  std::vector<int> inliers;
  for (const double distance : {threshold, 0.6 * threshold})
  {
    inliers = inliersOf(correspondences, T, distance);
    for (int round = 0; round < 10 && inliers.size() >= 3; ++round)
    {
      const Eigen::Matrix4d fitted = fit(correspondences, inliers);
      if (!fitted.allFinite()) break;
      std::vector<int> refitted = inliersOf(correspondences, fitted, distance);
      if (refitted.size() < inliers.size()) break;
      T = fitted;
      const bool settled = refitted == inliers;
      inliers = std::move(refitted);
      if (settled) break;
    }
  }
  if (settings.refine_iterations > 0)
  {
    const Eigen::Matrix4d refined = refineOnKeypoints(src.keypoints, tgt.keypoints, T, threshold, settings);
    // Sliding along a wall would keep the keypoints paired but lose descriptor matches; a better fit
    // may trade a few at the edge of the distance.
    const std::size_t before = inliersOf(correspondences, T, threshold).size();
    if (inliersOf(correspondences, refined, threshold).size() >= 0.95 * before) T = refined;
  }
  // Inliers, fitness and rms are reported at the RANSAC threshold, comparable across settings.
  inliers = inliersOf(correspondences, T, threshold);

  const Eigen::Matrix3d R = T.topLeftCorner<3, 3>();
  const Eigen::Vector3d t = T.topRightCorner<3, 1>();
  double sum_sq = 0.0;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (int i : inliers)
  {
    sum_sq += (R * correspondences[i].source.cast<double>() + t - correspondences[i].target.cast<double>()).squaredNorm();
    mean += correspondences[i].source.cast<double>();
  }
  const int m = static_cast<int>(inliers.size());
  result.inliers = m;
  result.fitness = static_cast<double>(m) / n;
  result.rms = m > 0 ? std::sqrt(sum_sq / m) : 0.0;
  if (m < std::max(3, settings.min_inliers))
    return fail(result, "too few inliers (" + std::to_string(m) + " of " + std::to_string(n) + " correspondences)",
                start);

  // Inliers along a line leave the rotation about that line free.
  mean /= m;
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
  for (int i : inliers)
  {
    const Eigen::Vector3d d = correspondences[i].source.cast<double>() - mean;
    covariance += d * d.transpose();
  }
  covariance /= m;
  const Eigen::Vector3d spread = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(covariance).eigenvalues();
  if (!(spread[1] > threshold * threshold))
  {
    result.degenerate = true;
    return fail(result, "inliers nearly collinear", start);
  }

  if (!T.allFinite()) return fail(result, "non-finite transform", start);
  result.T_target_source.matrix() = T;
  result.converged = true;
  result.reason.clear();
  result.time_ms = std::chrono::duration<double, std::milli>(Clock::now() - start).count();
  return result;
}
}  // namespace kinect_mapping
