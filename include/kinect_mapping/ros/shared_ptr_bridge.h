#pragma once
/// roscpp hands out boost::shared_ptr, PCL >= 1.11 takes std::shared_ptr. These helpers wrap one in
/// the other without copying the pointee: the new pointer's deleter owns a copy of the old one.
#include <memory>
#include <type_traits>

#include <boost/shared_ptr.hpp>
#include <pcl/pcl_config.h>
#if PCL_VERSION_COMPARE(>=, 1, 11, 0)
#include <pcl/memory.h>
#endif

namespace kinect_mapping
{
/// The shared pointer type PCL's setInputCloud() and friends take (std on PCL >= 1.11, boost before).
#if PCL_VERSION_COMPARE(>=, 1, 11, 0)
template <typename T>
using PclPtr = pcl::shared_ptr<T>;
#else
template <typename T>
using PclPtr = boost::shared_ptr<T>;
#endif

/// What roscpp hands to subscriber callbacks.
template <typename T>
using RosConstPtr = boost::shared_ptr<const T>;

template <typename T>
PclPtr<T> toPcl(const boost::shared_ptr<T>& p)
{
  if constexpr (std::is_same<PclPtr<T>, boost::shared_ptr<T>>::value)
    return p;
  else
  {
    if (!p) return nullptr;
    return PclPtr<T>(p.get(), [keep = p](T*) mutable { keep.reset(); });
  }
}

template <typename T>
boost::shared_ptr<T> toBoost(const std::shared_ptr<T>& p)
{
  if (!p) return nullptr;
  return boost::shared_ptr<T>(p.get(), [keep = p](T*) mutable { keep.reset(); });
}

template <typename T>
const boost::shared_ptr<T>& toBoost(const boost::shared_ptr<T>& p)
{
  return p;
}
}  // namespace kinect_mapping
