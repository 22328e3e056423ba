// Writes a test bag of bad input for the mapping chain: the simulated Kinect's frames along the
// scripted path with faults in between, each frame announced by a /fault message that says what
// it is and what the chain must do with it, so that a test (test/rostest/test_faults.cpp) or a
// person replaying it (replay.launch) can check the outcome frame by frame.
//
// Bag written (stamps of the path in whole microseconds from t = 1000 s):
//   /fault                      std_msgs/String "name;expect;warning", before the frame it describes:
//                               expect = tracked (odometry tracked, pose as the ground truth's from the
//                               run's first frame), steps (tracked, only the motion from the previous
//                               frame as the truth's), untracked (odometry with a huge covariance),
//                               dropped (no odometry at its stamp), restart (time went back: the
//                               odometry restarts at the identity), either (tracked or untracked:
//                               the camera moved on too long unseen, the frames after it are steps);
//                               warning = text a warning on /rosout must contain (empty: none
//                               required)
//   /camera/depth/camera_info   sensor_msgs/CameraInfo
//   /camera/depth/image_raw     sensor_msgs/Image, 16UC1 mm (some faults: other encodings)
//   /tf                         ground truth world -> camera_groundtruth at each path frame
// Message times in the bag are increasing even where the header stamps are 0, repeated or go back.
//
// With any of --blackout, --wall, --swap-stamps, --drop or --pause the bag is instead the clean
// path at 15 Hz (--rate) for --seconds with only those faults on it, in the same layout and stamp
// scheme; its messages are received at their frame's path time (from 1000 s), so that rosbag play
// shows a pause or a drop as the gap it is. Frame k's noise is the k-th sample whatever comes
// before it, and each frame's /tf is the pose its image was rendered at, stamped as the image (a
// swapped pair's /tf stamps are swapped with them). A warning is announced where it first
// occurs in the bag only: the chain throttles each kind for 5 s of wall time.
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <stdexcept>
#include <string>
#include <vector>

#include "command_line.h"
#include "make_fault_bag/scripts.h"

using namespace kinect_mapping;
using namespace kinect_mapping::make_fault_bag;

namespace
{
const char* const kUsage =
    "Usage: make_fault_bag --output OUT.bag [options]\n"
    "\n"
    "Writes the simulated Kinect's frames along the scripted path with bad input in between\n"
    "(all-NaN, half-NaN and Inf / huge depth, wrong sizes, encodings and intrinsics, stamps 0,\n"
    "repeated, out of order, a 10-minute jump forward and a loop back to the start, a frame of pure\n"
    "wall, a 1 m teleport), each announced on /fault with what the chain must do with it.\n"
    "\n"
    "With any of --blackout, --wall, --swap-stamps, --drop or --pause, it writes instead the clean\n"
    "path (path frames at 15 Hz from path frame 0, stamps from 1000 s) with only those faults, the\n"
    "faults of a real recording; each flag may be given more than once, two faults on one frame are\n"
    "refused. Same topics, ground truth and /fault announcements.\n"
    "\n"
    "Options:\n";

struct Options
{
  std::string output;
  WriterSettings writer;
  PathFaults faults;
  std::vector<PathFrame> path;  // planned from `faults` when it has any
};

Options parseOptions(int argc, char** argv)
{
  Options options;
  PathFaults& faults = options.faults;
  bool rate_given = false, seconds_given = false;
  const CommandLine command_line(
      kUsage,
      {Flag::text("--output", "OUT.bag", "bag to write (required)", &options.output),
       Flag::integer("--seed", "N", "room and noise seed (default 1)", &options.writer.seed, 0),
       Flag::toggle("--no-noise", "exact depth (no Kinect noise model)", &options.writer.noise, false),
       Flag::text("--frame-id", "ID", "frame of the images (default camera_depth_optical_frame)",
                  &options.writer.frame_id),
       Flag::custom("--blackout", "START:N",
                    "path frames START to START+N-1 carry no depth at all (all-zero 16UC1:\n"
                    "a cable glitch); expect: dropped",
                    [&](const char* value) { faults.blackouts.push_back(parseFrameRun("--blackout", value)); }),
       Flag::custom("--wall", "START:N",
                    "path frames START to START+N-1 see a blank flat wall 1.5 m ahead,\n"
                    "perpendicular to the optical axis; expect: untracked",
                    [&](const char* value) { faults.walls.push_back(parseFrameRun("--wall", value)); }),
       Flag::custom("--swap-stamps", "T",
                    "the path frame nearest path time T (s) and the next one swap their\n"
                    "header stamps, written in path order; expect: tracked, then dropped\n"
                    "(out of order)",
                    [&](const char* value) { faults.swaps.push_back(numberFlag("--swap-stamps", value)); }),
       Flag::custom("--drop", "START:N", "path frames START to START+N-1 are not written (dropped upstream)",
                    [&](const char* value) { faults.drops.push_back(parseFrameRun("--drop", value)); }),
       Flag::custom("--pause", "START:SECONDS",
                    "no frame for SECONDS before path frame START while the camera goes on\n"
                    "along the path: frame START and the ones after it come SECONDS later",
                    [&](const char* value) { faults.pauses.push_back(parsePause(value)); }),
       Flag::custom("--seconds", "S",
                    "path time to write (default: 2 s past the last fault, at least 12 s)",
                    [&](const char* value) {
                      faults.seconds = numberFlag("--seconds", value);
                      seconds_given = true;
                    }),
       Flag::custom("--rate", "HZ", "path frames per second (default 15)",
                    [&](const char* value) {
                      faults.rate = numberFlag("--rate", value);
                      rate_given = true;
                    })},
      "\nPath frame k is at path time k / HZ plus the pauses before it, stamped and received at\n"
      "1000 s + its path time. After more than 0.75 s without the room in view the next frame and\n"
      "the two after it are announced 'either' (the odometry may lose track), the rest 'steps'.\n"
      "--seconds and --rate take effect with the faults above only.\n"
      "\nExit status: 0 success, 1 failure (cannot write), 2 bad command line.\n",
      26);
  command_line.parse(argc, argv);
  if (options.output.empty()) throw UsageError("--output OUT.bag is required");
  if (seconds_given && !(faults.seconds > 0.0)) throw UsageError("--seconds must be positive");
  if (faults.any())
    options.path = planPath(faults);
  else if (seconds_given || rate_given)
    throw UsageError("--seconds and --rate shape the path of --blackout, --wall, --swap-stamps, --drop or "
                     "--pause; the fixed script has its own");
  return options;
}
}  // namespace

int main(int argc, char** argv)
{
  Options options;
  if (!parseCommandLine("make_fault_bag", argc, argv, parseOptions, &options)) return 2;
  const std::string temporary = options.output + ".tmp";
  try
  {
    FaultBagWriter bag(options.writer, temporary);
    if (options.faults.any())
      writePathFaults(options.path, &bag);
    else
      writeFixedScript(&bag);
    bag.close();
    if (std::rename(temporary.c_str(), options.output.c_str()) != 0)
      throw std::runtime_error("cannot rename " + temporary + ": " + std::strerror(errno));
    if (options.faults.any())
      std::printf("%s: %zu frames of %zu path frames (%g s at %g Hz), announced on /fault\n", options.output.c_str(),
                  bag.frames(), options.path.size(), options.path.back().path_time + 1.0 / options.faults.rate,
                  options.faults.rate);
    else
      std::printf("%s: %zu frames (good ones and faults), announced on /fault\n", options.output.c_str(), bag.frames());
  }
  catch (const std::exception& error)
  {
    std::remove(temporary.c_str());
    std::fprintf(stderr, "make_fault_bag: %s\n", error.what());
    return 1;
  }
  return 0;
}
