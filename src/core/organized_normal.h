#pragma once
// The normal of one pixel of an organized cloud, shared by the normal image and the fused
// normals + voxel grid, so both give the same normals.
#include <cmath>

#include <kinect_mapping/normals.h>

namespace kinect_mapping
{
class OrganizedNormalEstimator
{
public:
  OrganizedNormalEstimator(const Cloud& organized, const OrganizedNormalSettings& settings)
    : cloud_(organized)
    , width_(static_cast<int>(organized.width))
    , height_(static_cast<int>(organized.height))
    , step_(std::max(1, settings.pixel_step))
    , max_change_(static_cast<float>(settings.max_depth_change))
  {
  }

  /// The unit normal at pixel (u, v) of the finite point p there, facing the camera; false where
  /// the neighbours give no plane.
  bool normalAt(int u, int v, const Eigen::Vector3f& p, Eigen::Vector3f* normal) const
  {
    Eigen::Vector3f du, dv;
    if (!difference(p, u - step_, v, u + step_, v, &du) || !difference(p, u, v - step_, u, v + step_, &dv))
      return false;
    const Eigen::Vector3f n = dv.cross(du);
    // Tested on the squared norm so that the branch does not wait for the square root.
    const float squared_norm = n.squaredNorm();
    if (!(squared_norm > 1e-24f)) return false;
    const float scale = (n.dot(p) > 0.0f ? -1.0f : 1.0f) / std::sqrt(squared_norm);
    *normal = n * scale;
    return true;
  }

private:
  // The neighbour at (u, v) if it is usable: in the image, finite, and on the same side of a depth
  // edge; null if not.
  const Point* usable(int u, int v, const Eigen::Vector3f& p) const
  {
    if (u < 0 || v < 0 || u >= width_ || v >= height_) return nullptr;
    const Point& q = cloud_.points[v * width_ + u];
    return q.getVector3fMap().allFinite() && std::abs(q.z - p.z()) < max_change_ * p.z() ? &q : nullptr;
  }

  // The difference across p, or to one side when the other neighbour is missing or across an edge.
  bool difference(const Eigen::Vector3f& p, int u0, int v0, int u1, int v1, Eigen::Vector3f* d) const
  {
    const Point* a = usable(u0, v0, p);
    const Point* b = usable(u1, v1, p);
    if (a && b) *d = b->getVector3fMap() - a->getVector3fMap();
    else if (b) *d = b->getVector3fMap() - p;
    else if (a) *d = p - a->getVector3fMap();
    else return false;
    return true;
  }

  const Cloud& cloud_;
  int width_, height_, step_;
  float max_change_;
};
}  // namespace kinect_mapping
