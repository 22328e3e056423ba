#pragma once
// A camera_calibration file's contents (include/kinect_mapping/capture_device.h) as camera_info.
#include <algorithm>

#include <sensor_msgs/CameraInfo.h>
#include <std_msgs/Header.h>

#include <kinect_mapping/capture_device.h>

namespace kinect_mapping
{
/// The camera_info of `calibration`, with `header`.
inline sensor_msgs::CameraInfoPtr toCameraInfo(const CameraCalibration& calibration, const std_msgs::Header& header)
{
  auto info = boost::make_shared<sensor_msgs::CameraInfo>();
  info->header = header;
  info->width = calibration.width;
  info->height = calibration.height;
  info->distortion_model = calibration.distortion_model;
  info->D = calibration.D;
  std::copy(calibration.K.begin(), calibration.K.end(), info->K.begin());
  std::copy(calibration.R.begin(), calibration.R.end(), info->R.begin());
  std::copy(calibration.P.begin(), calibration.P.end(), info->P.begin());
  return info;
}
}  // namespace kinect_mapping
