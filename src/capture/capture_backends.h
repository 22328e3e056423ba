#pragma once
// The backends' constructors, each compiled only when its library was found.
#include <memory>

#include <kinect_mapping/capture_device.h>

namespace kinect_mapping
{
std::unique_ptr<CaptureDevice> makeOpenNI2Device();
std::unique_ptr<CaptureDevice> makeFreenectDevice();

/// What to check when a backend finds no device.
constexpr const char* kOpenNI2Hint =
    "check that the camera is plugged in and powered, that its OpenNI2 driver is installed (Xtion / PrimeSense: "
    "Debian's libopenni2-0 ships libPS1080.so in /usr/lib/x86_64-linux-gnu/OpenNI2/Drivers; a Kinect v1 needs "
    "libfreenect's OpenNI2 driver there, which Debian does not ship: use backend libfreenect instead), and that "
    "your user may open the USB device (udev rule /lib/udev/rules.d/60-libopenni2-0.rules; replug after installing)";
constexpr const char* kFreenectHint =
    "check that the Kinect v1 is plugged in with its power adapter, that libfreenect0.5 is installed and that your "
    "user may open the USB device (udev rule /lib/udev/rules.d/60-libfreenect0.5.rules, group plugdev; replug "
    "after installing), and that no other program holds the Kinect";
}  // namespace kinect_mapping
