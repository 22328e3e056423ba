#include <kinect_mapping/depth_correction.h>

#include <algorithm>
#include <cmath>
#include <fstream>

#include <Eigen/Dense>
#include <opencv2/core.hpp>

#include "depth_image_access.h"

namespace kinect_mapping
{
namespace
{
// Position of pixel coordinate `p` of an image `size` wide in cell units, cell centres at
// integers: the first cell's centre is half a cell in from the edge.
double cellCoordinate(double p, int size, int cells) { return (p + 0.5) * cells / size - 0.5; }

// An affine function of the image position, a + b x + c y with x, y in [-1, 1] over the image.
Eigen::Vector3d affineBasis(double u, double v, int width, int height)
{
  return {1.0, 2.0 * (u + 0.5) / width - 1.0, 2.0 * (v + 0.5) / height - 1.0};
}

double median(std::vector<double> values)
{
  if (values.empty()) return 0.0;
  const auto middle = values.begin() + values.size() / 2;
  std::nth_element(values.begin(), middle, values.end());
  return *middle;
}
}  // namespace

bool isValid(const DepthCorrection& c)
{
  if (c.image_width <= 0 || c.image_height <= 0 || c.grid_columns <= 0 || c.grid_rows <= 0) return false;
  if (c.inverse_depth_offset.size() != static_cast<size_t>(c.grid_columns) * c.grid_rows) return false;
  return std::all_of(c.inverse_depth_offset.begin(), c.inverse_depth_offset.end(),
                     [](float value) { return std::isfinite(value); });
}

double inverseDepthOffset(const DepthCorrection& c, double u, double v, int width, int height)
{
  const double gx = std::clamp(cellCoordinate(u, width, c.grid_columns), 0.0, c.grid_columns - 1.0);
  const double gy = std::clamp(cellCoordinate(v, height, c.grid_rows), 0.0, c.grid_rows - 1.0);
  const int x0 = std::min(static_cast<int>(gx), c.grid_columns - 1);
  const int y0 = std::min(static_cast<int>(gy), c.grid_rows - 1);
  const int x1 = std::min(x0 + 1, c.grid_columns - 1), y1 = std::min(y0 + 1, c.grid_rows - 1);
  const double fx = gx - x0, fy = gy - y0;
  auto at = [&c](int x, int y) {
    return static_cast<double>(c.inverse_depth_offset[static_cast<size_t>(y) * c.grid_columns + x]);
  };
  return (1 - fy) * ((1 - fx) * at(x0, y0) + fx * at(x1, y0)) + fy * ((1 - fx) * at(x0, y1) + fx * at(x1, y1));
}

std::vector<float> pixelOffsets(const DepthCorrection& correction, int width, int height)
{
  std::vector<float> offsets(static_cast<size_t>(width) * height);
  for (int v = 0; v < height; ++v)
    for (int u = 0; u < width; ++u)
      offsets[static_cast<size_t>(v) * width + u] =
          static_cast<float>(inverseDepthOffset(correction, u, v, width, height));
  return offsets;
}

const float* DepthCorrectionTable::offsetsFor(int width, int height) const
{
  if (width == correction.image_width && height == correction.image_height) return pixel_offsets.data();
  std::lock_guard<std::mutex> lock(mutex_);
  std::vector<float>& offsets = other_sizes_[{width, height}];
  if (offsets.empty()) offsets = pixelOffsets(correction, width, height);
  return offsets.data();
}

std::shared_ptr<const DepthCorrectionTable> makeDepthCorrectionTable(const DepthCorrection& correction)
{
  auto table = std::make_shared<DepthCorrectionTable>();
  table->correction = correction;
  table->pixel_offsets = pixelOffsets(correction, correction.image_width, correction.image_height);
  return table;
}

bool writeDepthCorrection(const std::string& path, const DepthCorrection& correction, std::string* error)
{
  auto fail = [error](const std::string& why) {
    if (error) *error = why;
    return false;
  };
  if (!isValid(correction)) return fail("the depth correction is empty or malformed");
  try
  {
    cv::FileStorage file(path, cv::FileStorage::WRITE);
    if (!file.isOpened()) return fail("cannot write " + path);
    file << "model" << "inverse_depth_offset";
    file << "image_width" << correction.image_width << "image_height" << correction.image_height;
    cv::Mat grid(correction.grid_rows, correction.grid_columns, CV_32F,
                 const_cast<float*>(correction.inverse_depth_offset.data()));
    file << "inverse_depth_offset" << grid;
  }
  catch (const cv::Exception& e)
  {
    return fail("cannot write " + path + ": " + e.what());
  }
  return true;
}

bool readDepthCorrection(const std::string& path, DepthCorrection* correction, std::string* error)
{
  auto fail = [error, &path](const std::string& why) {
    if (error) *error = "depth correction " + path + " " + why;
    return false;
  };
  // Checked first: OpenCV logs its own error for a missing file.
  if (!std::ifstream(path).good()) return fail("cannot be read");
  try
  {
    cv::FileStorage file(path, cv::FileStorage::READ);
    if (!file.isOpened()) return fail("cannot be read");
    if (static_cast<std::string>(file["model"]) != "inverse_depth_offset")
      return fail("is not a depth correction (no 'model: inverse_depth_offset'; calibrate_depth writes one)");
    DepthCorrection read;
    read.image_width = static_cast<int>(file["image_width"]);
    read.image_height = static_cast<int>(file["image_height"]);
    cv::Mat grid;
    file["inverse_depth_offset"] >> grid;
    if (grid.empty() || grid.channels() != 1) return fail("has no inverse_depth_offset matrix");
    grid.convertTo(grid, CV_32F);
    read.grid_rows = grid.rows;
    read.grid_columns = grid.cols;
    read.inverse_depth_offset.assign(grid.begin<float>(), grid.end<float>());
    if (!isValid(read)) return fail("has a non-positive size or a non-finite offset");
    *correction = std::move(read);
  }
  catch (const cv::Exception& e)
  {
    return fail("is not an OpenCV FileStorage file (YAML, XML or JSON; calibrate_depth writes YAML): " + e.err);
  }
  return true;
}

DepthCalibration::DepthCalibration(const DepthCalibrationSettings& settings) : settings_(settings)
{
  settings_.grid_columns = std::max(settings_.grid_columns, 1);
  settings_.grid_rows = std::max(settings_.grid_rows, 1);
  settings_.pixel_step = std::max(settings_.pixel_step, 1);
  cell_sum_.assign(static_cast<size_t>(settings_.grid_columns) * settings_.grid_rows, 0.0);
  cell_count_.assign(cell_sum_.size(), 0.0);
}

DepthCalibrationFrame DepthCalibration::addFrame(const DepthImageView& depth, const CameraIntrinsics& intrinsics)
{
  DepthCalibrationFrame frame;
  auto leave_out = [&frame](const std::string& why) {
    frame.reason = why;
    return frame;
  };
  if (!depth.data || depth.width <= 0 || depth.height <= 0) return leave_out("empty depth image");
  if (depth.width != intrinsics.width || depth.height != intrinsics.height)
    return leave_out("depth image and camera_info differ in size");
  if (width_ == 0)
  {
    width_ = depth.width;
    height_ = depth.height;
  }
  else if (depth.width != width_ || depth.height != height_)
  {
    return leave_out("depth image size differs from the first frame's");
  }

  struct Sample
  {
    int u, v;
    double inverse_depth;
  };
  std::vector<Sample> samples;
  size_t pixels = 0;
  for (int v = 0; v < depth.height; v += settings_.pixel_step)
    for (int u = 0; u < depth.width; u += settings_.pixel_step, ++pixels)
    {
      const float z = depthAt(depth, u, v);
      if (z >= settings_.min_depth && z <= settings_.max_depth) samples.push_back({u, v, 1.0 / z});
    }
  if (samples.size() < settings_.min_plane_fraction * pixels)
    return leave_out("readings cover too little of the image (" +
                     std::to_string(100 * samples.size() / std::max<size_t>(pixels, 1)) +
                     " %) for a view of a wall");

  // A plane is affine over the image in inverse depth: fitted by least squares, then refitted to
  // the readings within a robust band around it (MAD), so objects before the wall do not bend it.
  std::vector<char> inlier(samples.size(), 1);
  Eigen::Vector3d plane = Eigen::Vector3d::Zero();
  double band = std::numeric_limits<double>::infinity();
  for (int round = 0; round < 4; ++round)
  {
    Eigen::Matrix3d normal = Eigen::Matrix3d::Zero();
    Eigen::Vector3d rhs = Eigen::Vector3d::Zero();
    for (size_t i = 0; i < samples.size(); ++i)
      if (inlier[i])
      {
        const Eigen::Vector3d a = affineBasis(samples[i].u, samples[i].v, depth.width, depth.height);
        normal += a * a.transpose();
        rhs += a * samples[i].inverse_depth;
      }
    plane = normal.ldlt().solve(rhs);
    std::vector<double> deviations(samples.size());
    for (size_t i = 0; i < samples.size(); ++i)
      deviations[i] = std::abs(samples[i].inverse_depth -
                               plane.dot(affineBasis(samples[i].u, samples[i].v, depth.width, depth.height)));
    band = std::min(settings_.outlier_sigmas * 1.4826 * median(deviations), settings_.max_plane_distance);
    for (size_t i = 0; i < samples.size(); ++i) inlier[i] = deviations[i] <= band;
  }

  // The residual's sign: the offset that brings the reading onto the plane.
  std::vector<double> residuals(samples.size());
  for (size_t i = 0; i < samples.size(); ++i)
    residuals[i] = plane.dot(affineBasis(samples[i].u, samples[i].v, depth.width, depth.height)) -
                   samples[i].inverse_depth;
  size_t inliers = 0;
  double squares = 0.0;
  std::vector<double> depths;
  for (size_t i = 0; i < samples.size(); ++i)
    if (inlier[i])
    {
      squares += residuals[i] * residuals[i];
      depths.push_back(1.0 / samples[i].inverse_depth);
      ++inliers;
    }
  frame.plane_fraction = static_cast<double>(inliers) / samples.size();
  frame.rms_residual = inliers ? std::sqrt(squares / inliers) : 0.0;
  frame.median_depth = median(depths);
  if (frame.plane_fraction < settings_.min_plane_fraction)
    return leave_out("one plane explains only " + std::to_string(static_cast<int>(100 * frame.plane_fraction)) +
                     " % of the readings: not a view of a flat wall");

  for (size_t i = 0; i < samples.size(); ++i)
    if (inlier[i])
    {
      const int cx = std::min(static_cast<int>((samples[i].u + 0.5) * settings_.grid_columns / depth.width),
                              settings_.grid_columns - 1);
      const int cy = std::min(static_cast<int>((samples[i].v + 0.5) * settings_.grid_rows / depth.height),
                              settings_.grid_rows - 1);
      const size_t cell = static_cast<size_t>(cy) * settings_.grid_columns + cx;
      cell_sum_[cell] += residuals[i];
      cell_count_[cell] += 1.0;
    }
  ++frames_used_;
  frame.used = true;
  return frame;
}

bool DepthCalibration::result(DepthCorrection* correction, std::string* error) const
{
  auto fail = [error](const std::string& why) {
    if (error) *error = why;
    return false;
  };
  if (frames_used_ < static_cast<size_t>(std::max(settings_.min_frames, 1)))
    return fail(std::to_string(frames_used_) + " wall views used, " + std::to_string(settings_.min_frames) +
                " needed");
  const int columns = settings_.grid_columns, rows = settings_.grid_rows;
  std::vector<float> grid(cell_sum_.size());
  for (size_t cell = 0; cell < grid.size(); ++cell)
  {
    if (cell_count_[cell] == 0.0)
      return fail("grid cell " + std::to_string(cell % columns) + ", " + std::to_string(cell / columns) +
                  " never had a reading: show the wall to every part of the image");
    grid[cell] = static_cast<float>(cell_sum_[cell] / cell_count_[cell]);
  }
  // Remove the affine part, which no wall view observes, weighing each cell by its readings.
  Eigen::Matrix3d normal = Eigen::Matrix3d::Zero();
  Eigen::Vector3d rhs = Eigen::Vector3d::Zero();
  auto basis = [&](int x, int y) {
    return affineBasis((x + 0.5) * width_ / columns - 0.5, (y + 0.5) * height_ / rows - 0.5, width_, height_);
  };
  for (int y = 0; y < rows; ++y)
    for (int x = 0; x < columns; ++x)
    {
      const size_t cell = static_cast<size_t>(y) * columns + x;
      const Eigen::Vector3d a = basis(x, y);
      normal += cell_count_[cell] * a * a.transpose();
      rhs += cell_count_[cell] * a * grid[cell];
    }
  const Eigen::Vector3d affine = normal.ldlt().solve(rhs);
  for (int y = 0; y < rows; ++y)
    for (int x = 0; x < columns; ++x)
      grid[static_cast<size_t>(y) * columns + x] -= static_cast<float>(affine.dot(basis(x, y)));

  correction->image_width = width_;
  correction->image_height = height_;
  correction->grid_columns = columns;
  correction->grid_rows = rows;
  correction->inverse_depth_offset = std::move(grid);
  return true;
}
}  // namespace kinect_mapping
