#pragma once
/// The simulated Kinect v1 as a sensor: its settings and its depth error model.
#include <kinect_mapping/types.h>

namespace kinect_mapping
{
/// The simulated camera: intrinsics, working range, error model and threads.
struct SimulatedCameraSettings
{
  CameraIntrinsics intrinsics;
  /// Kinect v1 working range (m); depth outside it reads 0.
  double min_depth = 0.5;
  double max_depth = 4.5;
  /// Kinect v1 errors: Gaussian depth noise growing with z^2, disparity quantization (1/8 px),
  /// no depth at grazing incidence or just behind depth discontinuities, and pixel noise on color.
  bool noise = true;
  /// Noise is a pure function of (seed, frame index, pixel): runs repeat exactly.
  unsigned seed = 1;
  /// Rate at which a driver should publish frames (Hz); rendering itself has no clock.
  double rate_hz = 30.0;
  /// Depth dropped where the ray meets the surface at more than this angle from its normal (deg).
  double max_incidence_deg = 78.0;
  /// OpenMP threads over image rows; 0 = OpenMP default.
  int num_threads = 2;
};

/// Standard deviation (m) of the simulated depth noise at depth z (m), before quantization
/// (Nguyen et al. 2012 axial model for Kinect v1).
double kinectDepthSigma(double z);
/// Depth step (m) of the 1/8-pixel disparity quantization at depth z (m).
double kinectDepthQuantum(double z);
}  // namespace kinect_mapping
