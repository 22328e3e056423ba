#include <kinect_mapping/thread_priority.h>

#include <cerrno>
#include <cstring>

#ifdef __linux__
#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>
#endif

namespace kinect_mapping
{
bool lowerThreadPriority(int increment, std::string* error)
{
#ifdef __linux__
  // On Linux PRIO_PROCESS with a thread id sets that thread's nice value alone.
  const auto thread = static_cast<id_t>(syscall(SYS_gettid));
  errno = 0;
  const int current = getpriority(PRIO_PROCESS, thread);
  if (errno == 0 && setpriority(PRIO_PROCESS, thread, current + increment) == 0) return true;
  if (error) *error = std::strerror(errno);
  return false;
#else
  (void)increment;
  if (error) *error = "no per-thread priority on this system";
  return false;
#endif
}
}  // namespace kinect_mapping
