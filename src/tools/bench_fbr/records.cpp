#include "records.h"

namespace kinect_mapping
{
namespace bench
{
namespace fbr
{
Record score(const Outcome& o, const Isometry& truth)
{
  Record r;
  r.ms = o.ms;
  r.inliers = o.inliers;
  r.rotation_deg = rotationErrorDeg(o.T, truth);
  r.translation_m = translationError(o.T, truth);
  r.success = o.converged && r.rotation_deg < kSuccessDeg && r.translation_m < kSuccessMetres;
  return r;
}
}  // namespace fbr
}  // namespace bench
}  // namespace kinect_mapping
