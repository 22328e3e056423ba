#pragma once
// What the rostests share: waiting on the wall clock, which keeps running when the simulated clock
// stops with a bag, asking the master who subscribes, and removing the files they wrote.
#include <filesystem>
#include <string>

#include <ros/ros.h>
#include <xmlrpcpp/XmlRpcValue.h>

namespace kinect_mapping
{
namespace test
{
/// Whether anyone subscribes to `topic`, from the master's system state.
inline bool hasSubscriber(const std::string& topic)
{
  XmlRpc::XmlRpcValue request, response, payload;
  request[0] = ros::this_node::getName();
  if (!ros::master::execute("getSystemState", request, response, payload, false)) return false;
  XmlRpc::XmlRpcValue& subscribers = payload[1];
  for (int i = 0; i < subscribers.size(); ++i)
    if (static_cast<std::string>(subscribers[i][0]) == topic) return subscribers[i][1].size() > 0;
  return false;
}

/// Whether the master knows a service of that name (without connecting to it).
inline bool hasService(const std::string& service)
{
  XmlRpc::XmlRpcValue request, response, payload;
  request[0] = ros::this_node::getName();
  request[1] = service;
  return ros::master::execute("lookupService", request, response, payload, false);
}

/// Polls `condition` until it holds or `seconds` of wall-clock time have passed.
template <typename Condition>
bool waitFor(Condition condition, double seconds)
{
  const ros::WallTime deadline = ros::WallTime::now() + ros::WallDuration(seconds);
  while (!condition())
  {
    if (ros::WallTime::now() > deadline) return false;
    ros::WallDuration(0.02).sleep();
  }
  return true;
}

/// Removes a file when the test ends, however it ends.
struct RemoveOnExit
{
  std::string path;
  ~RemoveOnExit() { std::filesystem::remove(path); }
};
}  // namespace test
}  // namespace kinect_mapping
