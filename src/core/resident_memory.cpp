#include <kinect_mapping/resident_memory.h>

#include <fstream>
#include <string>

#ifdef __GLIBC__
#include <malloc.h>
#endif

namespace kinect_mapping
{
size_t residentBytes()
{
  std::ifstream status("/proc/self/status");
  std::string line;
  while (std::getline(status, line))
    if (line.compare(0, 6, "VmRSS:") == 0) return std::stoull(line.substr(6)) * 1024;
  return 0;
}

void releaseFreeMemory()
{
#ifdef __GLIBC__
  malloc_trim(0);
#endif
}
}  // namespace kinect_mapping
