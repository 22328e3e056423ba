#pragma once
// replay.launch with pause:=true, as the replay rostests start it: the bag waits until the chain
// listens and the camera mount is in tf, so no frame of it is lost.
#include <string>

#include <gtest/gtest.h>
#include <ros/ros.h>
#include <std_srvs/SetBool.h>
#include <tf2_eigen/tf2_eigen.h>
#include <tf2_ros/buffer.h>

#include <kinect_mapping/types.h>

#include "ros_test_support.h"

namespace kinect_mapping
{
namespace test
{
/// Waits for the chain to subscribe to its depth topic (the player plays the bag's depth images
/// there) and for base_link -> `camera` in `buffer` (returned in `T_base_camera`), then resumes
/// the paused player.
inline ::testing::AssertionResult resumePausedReplay(const tf2_ros::Buffer& buffer, const std::string& camera,
                                                     Isometry* T_base_camera)
{
  if (!waitFor([] { return hasSubscriber("/camera/depth/image_raw"); }, 40))
    return ::testing::AssertionFailure() << "the chain of replay.launch did not subscribe to the bag's depth images";
  std::string error;
  if (!waitFor([&] { return buffer.canTransform("base_link", camera, ros::Time(0), &error); }, 10))
    return ::testing::AssertionFailure() << "no tf base_link -> " << camera << ": " << error;
  *T_base_camera = tf2::transformToEigen(buffer.lookupTransform("base_link", camera, ros::Time(0)));
  if (!ros::service::waitForService("/player/pause_playback", 10000))
    return ::testing::AssertionFailure() << "no /player/pause_playback service";
  std_srvs::SetBool resume;
  resume.request.data = false;
  if (!ros::service::call("/player/pause_playback", resume))
    return ::testing::AssertionFailure() << "cannot resume the player";
  return ::testing::AssertionSuccess();
}
}  // namespace test
}  // namespace kinect_mapping
