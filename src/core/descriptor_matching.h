#pragma once
// The exhaustive nearest-neighbour search in descriptor space behind alignFeatures, with both its
// paths callable: the portable one and the AVX2 one it dispatches to on CPUs that have AVX2 and FMA.
#include <vector>

#include <kinect_mapping/features.h>

namespace kinect_mapping
{
namespace descriptor_matching
{
using RowMatrix = FeatureSet::Descriptors;

/// Per query row: the index of the nearest reference row and the squared distances to the nearest
/// and second-nearest.
struct NearestNeighbours
{
  std::vector<int> best;
  std::vector<float> best_sq;
  std::vector<float> second_sq;
};

/// Fills the two nearest references of every query and, for the mutual check, the nearest query of
/// every reference (`ref_best`). Ties go to the lower index.
void portableNearest(const RowMatrix& queries, const RowMatrix& refs, int num_threads, NearestNeighbours* query_nn,
                     std::vector<int>* ref_best);

/// True when this build has the AVX2 path and the CPU runs it.
bool avx2Available();

/// The same search with AVX2 and FMA; only to be called when avx2Available().
void avx2Nearest(const RowMatrix& queries, const RowMatrix& refs, int num_threads, NearestNeighbours* query_nn,
                 std::vector<int>* ref_best);

/// avx2Nearest where available, portableNearest otherwise: what alignFeatures uses.
void bruteForceNearest(const RowMatrix& queries, const RowMatrix& refs, int num_threads, NearestNeighbours* query_nn,
                       std::vector<int>* ref_best);
}  // namespace descriptor_matching
}  // namespace kinect_mapping
