#include "table.h"

#include "../bench_common.h"

namespace kinect_mapping
{
namespace bench
{
namespace accuracy
{
namespace
{
std::string count(long value) { return value < 0 ? "–" : std::to_string(value); }
}  // namespace

std::string markdownTable(const std::vector<Row>& rows)
{
  std::string md =
      "| input | method | setting | ATE RMSE (cm) | ATE max (cm) | RPE (cm/s) | RPE (°/s) | frames/s | drift (%) | "
      "tracked / total | segments | loops closed | A→C vs A→B·B→C (mm / °) |\n"
      "|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n";
  for (const Row& r : rows)
  {
    const std::string tracked = r.total < 0 ? "–" : count(r.tracked) + " / " + count(r.total);
    const std::string chain = std::isfinite(r.chain_translation_m)
                                  ? format("%.1f", r.chain_translation_m * 1e3) + " / " +
                                        format("%.2f", r.chain_rotation_deg)
                                  : "–";
    md += "| " + r.input + " | " + r.method + " | " + r.setting + " | " + format("%.2f", r.ate_rmse_m * 100) + " | " +
          format("%.2f", r.ate_max_m * 100) + " | " + format("%.2f", r.rpe_translation_m * 100) + " | " +
          format("%.2f", r.rpe_rotation_deg) + " | " + format("%.1f", r.frames_per_second) + " | " +
          format("%.2f", r.drift_percent) + " | " + tracked + " | " + count(r.segments) + " | " + count(r.loops) +
          " | " + chain + " |\n";
  }
  return md;
}
}  // namespace accuracy
}  // namespace bench
}  // namespace kinect_mapping
