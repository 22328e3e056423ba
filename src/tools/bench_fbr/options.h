#pragma once
// bench_fbr's command line.
#include <string>

namespace kinect_mapping
{
namespace bench
{
namespace fbr
{
struct Options
{
  std::string data = "../shared/data";
  std::string out;
  bool quick = false;
  /// Only this section; -1 = all.
  int section = -1;
};

/// The flags of argv; throws UsageError on a bad command line (--help exits).
Options parseOptions(int argc, char** argv);
}  // namespace fbr
}  // namespace bench
}  // namespace kinect_mapping
