// The exhaustive nearest-neighbour search in descriptor space (descriptor_matching.h).
#include "descriptor_matching.h"

#include <algorithm>
#include <limits>
#include <vector>

#include <omp.h>

#if defined(__GNUC__) && defined(__x86_64__)
#include <immintrin.h>
#define KINECT_MAPPING_AVX2_MATCHING 1
#endif

namespace kinect_mapping
{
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
}  // namespace kinect_mapping
