#pragma once
/// The simulated Kinect v1 as a sensor: its settings and its depth error model.
#include <string>

#include <kinect_mapping/types.h>

namespace kinect_mapping
{
/// How much of a real Kinect v1's imperfection the simulated camera reproduces.
enum class NoiseModel
{
  /// Exact depth and color.
  ideal,
  /// Gaussian depth noise growing with z^2 (kinectDepthSigma), 1/8 px disparity quantization, no
  /// depth at grazing incidence or just behind depth discontinuities, pixel noise on color.
  basic,
  /// The Kinect v1 of KinectSensorSettings: basic's effects as measured on real sensors plus
  /// projector shadows, lateral edge noise, dark surface loss, a fixed depth bias field, rolling
  /// shutter and a color image taken off the depth image's time.
  kinect
};

/// Parses "ideal", "basic" or "kinect"; false (and `model` unchanged) for anything else.
bool parseNoiseModel(const std::string& text, NoiseModel* model);
/// "ideal", "basic" or "kinect".
const char* noiseModelName(NoiseModel model);

/// The effects of NoiseModel::kinect, each with Kinect v1's published size; zero (or false)
/// turns an effect off.
struct KinectSensorSettings
{
  /// Axial noise sigma_z = axial_sigma * z^2 (m at 1 m): 1.5 mm at 1 m, 2.4 cm at 4 m
  /// (Khoshelham & Elberink 2012).
  double axial_sigma = 0.0015;
  /// Growth of the axial noise with the angle theta between ray and normal, added to it:
  /// angle_sigma / sqrt(z) * theta^2 / (pi/2 - theta)^2 (m; Nguyen et al. 2012).
  double angle_sigma = 0.0001;
  /// The axial noise is not independent from pixel to pixel: the Kinect matches its speckle over
  /// a window, so neighbours share their error. A Gaussian kernel of this sigma (px) along the rows
  /// (u) and the columns (v) correlates it, its variance kept: pixels 1 / 2 / 4 apart correlate
  /// by 0.96 / 0.85 / 0.53 along the rows, 0.93 / 0.73 / 0.29 along the columns; about a 32x32
  /// plane fit, as a real Kinect v1's do (sensor_model_report, docs/simulation.md). 0 and 0 =
  /// independent noise.
  double noise_correlation_u_px = 2.5;
  double noise_correlation_v_px = 1.8;
  /// Disparity resolution 1 / disparity_subpixel px (the Kinect's 1/8 px); 0 = continuous depth.
  double disparity_subpixel = 8.0;
  /// Pixels on a depth discontinuity read the depth of a neighbour offset by a normal sample of
  /// this sigma (px) in u and v: ragged object edges (Nguyen et al. 2012: 0.8 px).
  double lateral_sigma_px = 0.8;
  /// Chance that a pixel on a depth discontinuity has no reading (mixed speckle).
  double edge_dropout = 0.3;
  /// The IR projector sits this far (m) along +x from the IR camera: background points it cannot
  /// light (just left of a foreground edge) read 0. Kinect v1: 7.5 cm.
  double projector_baseline = 0.075;
  /// No depth past SimulatedCameraSettings::max_incidence_deg, a ramp of loss over the 6 degrees
  /// before it.
  bool grazing_dropout = true;
  /// Surfaces darker than this mean RGB albedo reflect too little of the speckle: depth lost
  /// with chance dark_dropout * (1 - albedo / dark_albedo).
  double dark_albedo = 0.25;
  double dark_dropout = 0.9;
  /// Smooth fixed depth bias of the uncalibrated sensor, an error in disparity and hence
  /// growing with z^2: up to this much (m) at 2 m in the image corners (1 mm at 1 m, 9 mm at
  /// 3 m), about a third of it in the middle; one field per camera seed (kinectDepthBias).
  double depth_bias = 0.004;
  /// Rolling shutter: rows are exposed one after another over this time (s), the middle row at
  /// the frame's stamp. Needs the pose as a function of time (renderFrame with a PoseAtTime).
  double readout_time = 0.03;
  /// The color image is taken this long (s) after the depth image: Kinect v1's streams are not
  /// synchronised (10-30 ms apart).
  double color_offset = 0.02;
  /// Pixel noise on color (levels RMS).
  double color_noise = 2.0;
};

/// Sets the field of KinectSensorSettings called `name` ("depth_bias", ...; grazing_dropout takes 0
/// or 1) to `value`; false, and nothing changed, for an unknown name or a negative value.
bool setKinectSetting(const std::string& name, double value, KinectSensorSettings* settings);
/// The field names setKinectSetting knows, comma-separated.
std::string kinectSettingNames();

/// The simulated camera: intrinsics, working range, error model and threads.
struct SimulatedCameraSettings
{
  CameraIntrinsics intrinsics;
  /// Kinect v1 working range (m); depth outside it reads 0.
  double min_depth = 0.5;
  double max_depth = 4.5;
  /// Which errors the camera makes.
  NoiseModel noise_model = NoiseModel::kinect;
  /// The effects of NoiseModel::kinect.
  KinectSensorSettings kinect;
  /// Noise is a pure function of (seed, frame index, pixel): runs repeat exactly.
  unsigned seed = 1;
  /// Rate at which a driver should publish frames (Hz); rendering itself has no clock.
  double rate_hz = 30.0;
  /// Depth dropped where the ray meets the surface at more than this angle from its normal (deg).
  double max_incidence_deg = 78.0;
  /// OpenMP threads over image rows; 0 = OpenMP default.
  int num_threads = 2;
};

/// Standard deviation (m) of NoiseModel::basic's depth noise at depth z (m), before quantization
/// (Nguyen et al. 2012 axial model for Kinect v1).
double kinectDepthSigma(double z);
/// Depth step (m) of the 1/8-pixel disparity quantization at depth z (m).
double kinectDepthQuantum(double z);
/// Standard deviation (m) of NoiseModel::kinect's axial noise at depth z (m) on a surface whose
/// normal makes `incidence_rad` with the ray, before quantization.
double kinectAxialSigma(const KinectSensorSettings& settings, double z, double incidence_rad);
/// NoiseModel::kinect's fixed depth bias (m, added to the depth) at pixel (u, v) and depth z (m).
double kinectDepthBias(const SimulatedCameraSettings& settings, double u, double v, double z);
}  // namespace kinect_mapping
