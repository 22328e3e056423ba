#pragma once
// bench_registration's command line.
#include <string>

namespace kinect_mapping
{
namespace bench
{
namespace registration
{
struct Options
{
  std::string data = "../shared/data";
  std::string out;
  bool quick = false;
  double room_voxel = 0.01;
  std::string only;  // comma-separated set names; empty = all
  int frames = 0;    // of the odometry path; 0 = the default for the run
};

/// The flags of argv (--iterations sets g_max_iterations); throws UsageError on a bad command line.
Options parseOptions(int argc, char** argv);
}  // namespace registration
}  // namespace bench
}  // namespace kinect_mapping
