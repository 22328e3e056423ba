#pragma once
// Ctrl-C and SIGTERM as a request to stop after the current frame.
#include <csignal>

namespace kinect_mapping
{
namespace map_bag
{
/// Set by the first SIGINT or SIGTERM once installInterruptHandler() ran.
extern volatile std::sig_atomic_t g_interrupted;

/// The first Ctrl-C asks for a clean stop; a second one kills at once.
void installInterruptHandler();
}  // namespace map_bag
}  // namespace kinect_mapping
