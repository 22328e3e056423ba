#include "interruption.h"

#include <cstring>

#include <signal.h>  // NOLINT(modernize-deprecated-headers): sigaction is POSIX, <csignal> has none

namespace kinect_mapping
{
namespace map_bag
{
volatile std::sig_atomic_t g_interrupted = 0;

namespace
{
void onInterrupt(int)
{
  g_interrupted = 1;
}
}  // namespace

// The first Ctrl-C asks for a clean stop; SA_RESETHAND makes a second one kill at once.
void installInterruptHandler()
{
  struct sigaction action;
  std::memset(&action, 0, sizeof(action));
  action.sa_handler = onInterrupt;
  action.sa_flags = SA_RESETHAND;
  sigemptyset(&action.sa_mask);
  sigaction(SIGINT, &action, nullptr);
  sigaction(SIGTERM, &action, nullptr);
}
}  // namespace map_bag
}  // namespace kinect_mapping
