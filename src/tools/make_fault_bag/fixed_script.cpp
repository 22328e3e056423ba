// The fixed fault script: bad images, bad stamps and bad motion among path frames, each announced
// with what the chain must do with it (test/rostest/test_faults.cpp checks the chain frame by frame
// against it, so its frames and their order are an interface).
#include "scripts.h"

#include <algorithm>
#include <limits>
#include <string>

#include <kinect_mapping/ros/simulated_frame_messages.h>

namespace kinect_mapping
{
namespace make_fault_bag
{
void writeFixedScript(FaultBagWriter* bag)
{
  int k = 0;
  // A good start: the odometry's origin and a first keyframe.
  bag->writePath("good", "tracked", "", bag->pathTime(k));
  for (k = 1; k < 4; ++k) bag->writePath("good", "tracked", "", bag->pathTime(k));

  // Bad images between path frames, at stamps of their own (a little after the last path frame).
  const RenderedFrame good = bag->render(scriptedCameraPose(bag->pathTime(k - 1)));
  const auto between = [&](int i) { return bag->header(bag->stampOf(bag->pathTime(k - 1) + 0.001 * (i + 1))); };
  int slot = 0;
  {
    RenderedFrame blank = good;
    std::fill(blank.depth_mm.begin(), blank.depth_mm.end(), 0);
    const std_msgs::Header h = between(slot++);
    bag->write("all-NaN depth", "dropped", "0 finite with a normal", toDepthMessage(blank, h), bag->info(h), nullptr);
  }
  {
    const std_msgs::Header h = between(slot++);
    auto nan = toMetresMessage(good, h, [](size_t, float) { return std::numeric_limits<float>::quiet_NaN(); });
    // The same problem as the frame before: its warning is throttled.
    bag->write("all-NaN 32FC1 depth", "dropped", "", nan, bag->info(h), nullptr);
  }
  {
    const std_msgs::Header h = between(slot++);
    auto info = bag->info(h);
    info->width = 320;
    info->height = 240;
    bag->write("depth size differs from camera_info", "dropped", "but camera_info says 320x240",
               toDepthMessage(good, h), info, nullptr);
  }
  for (const char* encoding : {"rgb8", "8UC1", "64FC1"})
  {
    const std_msgs::Header h = between(slot++);
    auto image = toDepthMessage(good, h);
    image->encoding = encoding;
    bag->write(std::string("unsupported encoding ") + encoding, "dropped",
               std::string("Unsupported depth encoding '") + encoding + "'", image, bag->info(h), nullptr);
  }
  {  // 16-bit data labelled 32FC1: each row is half as long as the label needs
    const std_msgs::Header h = between(slot++);
    auto image = toDepthMessage(good, h);
    image->encoding = "32FC1";
    bag->write("16-bit data labelled 32FC1", "dropped", "step < width", image, bag->info(h), nullptr);
  }
  {
    const std_msgs::Header h = between(slot++);
    auto image = toDepthMessage(good, h);
    image->data.resize(image->data.size() / 2);
    bag->write("truncated image data", "dropped", "height * step != size", image, bag->info(h), nullptr);
  }
  {
    const std_msgs::Header h = between(slot++);
    auto info = bag->info(h);
    info->K.fill(0.0);
    bag->write("zero intrinsics", "dropped", "invalid intrinsics fx 0.000000", toDepthMessage(good, h), info, nullptr);
  }
  {
    const std_msgs::Header h = between(slot++);
    auto info = bag->info(h);
    info->K[0] = -info->K[0];
    bag->write("negative focal length", "dropped", "invalid intrinsics fx -", toDepthMessage(good, h), info, nullptr);
  }
  {
    const std_msgs::Header h = between(slot++);
    auto info = bag->info(h);
    info->K[2] = std::numeric_limits<double>::infinity();
    bag->write("infinite principal point", "dropped", "cx inf", toDepthMessage(good, h), info, nullptr);
  }

  // Path frames that are partly bad: tracked from the rest.
  {
    const double t = bag->pathTime(k++);
    const Isometry truth = scriptedCameraPose(t);
    RenderedFrame frame = bag->render(truth);
    for (int v = 0; v < frame.height; ++v)
      std::fill(frame.depth_mm.begin() + v * frame.width, frame.depth_mm.begin() + v * frame.width + frame.width / 2, 0);
    const std_msgs::Header h = bag->header(bag->stampOf(t));
    bag->write("half-NaN depth", "tracked", "", toDepthMessage(frame, h), bag->info(h), &truth);
  }
  {
    const double t = bag->pathTime(k++);
    const Isometry truth = scriptedCameraPose(t);
    const RenderedFrame frame = bag->render(truth);
    const std_msgs::Header h = bag->header(bag->stampOf(t));
    // Every third pixel +Inf, -Inf, 1e30 m or negative in turn: none is a reading.
    auto image = toMetresMessage(frame, h, [](size_t i, float metres) {
      switch (i % 12)
      {
        case 0: return std::numeric_limits<float>::infinity();
        case 3: return -std::numeric_limits<float>::infinity();
        case 6: return 1e30f;
        case 9: return -metres;
        default: return metres;
      }
    });
    bag->write("Inf, huge and negative depth in a third of the pixels", "tracked", "", image, bag->info(h), &truth);
  }
  {  // as a big-endian machine's driver writes it: read with its bytes swapped back
    const double t = bag->pathTime(k++);
    const Isometry truth = scriptedCameraPose(t);
    const std_msgs::Header h = bag->header(bag->stampOf(t));
    auto image = toDepthMessage(bag->render(truth), h);
    image->is_bigendian = 1;
    for (size_t i = 0; i + 1 < image->data.size(); i += 2) std::swap(image->data[i], image->data[i + 1]);
    bag->write("big-endian depth", "tracked", "", image, bag->info(h), &truth);
  }

  // Stamps.
  {
    const RenderedFrame frame = bag->render(scriptedCameraPose(bag->pathTime(k - 1)));
    const std_msgs::Header zero = bag->header(ros::Time(0));
    bag->write("stamp 0", "dropped", "stamped 0", toDepthMessage(frame, zero), bag->info(zero), nullptr);
    const std_msgs::Header same = bag->header(bag->stampOf(bag->pathTime(k - 1)));
    bag->write("duplicate stamp", "dropped", "previous frame's stamp", toDepthMessage(frame, same), bag->info(same),
               nullptr);
    const std_msgs::Header late = bag->header(bag->stampOf(bag->pathTime(k - 3)));
    bag->write("stamp going back (a late frame)", "dropped", "out of order", toDepthMessage(frame, late),
               bag->info(late), nullptr);
  }
  bag->writePath("good", "tracked", "", bag->pathTime(k++));

  // A frame of pure wall at 1.5 m: nothing constrains the motion along it.
  {
    RenderedFrame wall = good;
    std::fill(wall.depth_mm.begin(), wall.depth_mm.end(), 1500);
    const std_msgs::Header h = bag->header(bag->stampOf(bag->pathTime(k - 1) + 0.03));
    bag->write("pure wall", "untracked", "not tracked", toDepthMessage(wall, h), bag->info(h), nullptr);
  }
  bag->writePath("good", "tracked", "", bag->pathTime(k++));
  bag->writePath("good", "tracked", "", bag->pathTime(k++));

  // One frame 1 m off the path (a glitch): rejected, the path frames after it tracked as before.
  {
    const double t = bag->pathTime(k - 1) + 0.03;
    Isometry teleported = scriptedCameraPose(t);
    teleported.translation() += Eigen::Vector3d(1.0, 0.0, 0.0);
    const RenderedFrame frame = bag->render(teleported);
    const std_msgs::Header h = bag->header(bag->stampOf(t));
    // Rejected as a jump, or as a registration without inliers when ICP finds nothing near its guess.
    bag->write("1 m teleport for one frame", "untracked", "not tracked", toDepthMessage(frame, h), bag->info(h),
               nullptr);
  }
  bag->writePath("good", "tracked", "", bag->pathTime(k++));
  bag->writePath("good", "tracked", "", bag->pathTime(k++));

  // Ten minutes without a frame, the camera still.
  bag->jumpForward(600.0);
  bag->writePath("10-minute jump forward", "tracked", "no frame for 600", bag->pathTime(k - 1));
  bag->writePath("good", "tracked", "", bag->pathTime(k++));
  bag->writePath("good", "tracked", "", bag->pathTime(k++));

  // The camera moved 1 m for good: lost for max_lost_frames (3), then the odometry goes on from
  // the last good pose; only the motion after that can be checked.
  const Eigen::Vector3d shift(1.0, 0.0, 0.0);
  for (int i = 0; i < 5; ++i)
  {
    const double t = bag->pathTime(k++);
    Isometry teleported = scriptedCameraPose(t);
    teleported.translation() += shift;
    // The glitch's warning a few seconds ago stands for this one too: it is throttled.
    bag->writePath(i == 0 ? "1 m teleport for good" : "after the teleport", i < 3 ? "untracked" : "steps", "", t,
                   &teleported);
  }

  // The bag loops: back to its first frames and their stamps.
  bag->jumpForward(-600.0);
  bag->writePath("bag loop: time goes back", "restart", "Time went backwards", bag->pathTime(0));
  for (int i = 1; i < 4; ++i) bag->writePath("good", "tracked", "", bag->pathTime(i));
}
}  // namespace make_fault_bag
}  // namespace kinect_mapping
