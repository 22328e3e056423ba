#include <kinect_mapping/normals.h>

#include <cmath>

#include <pcl/features/normal_3d_omp.h>
#include <pcl/search/kdtree.h>

namespace kinect_mapping
{
CloudNormal::Ptr computeNormals(const Cloud& cloud, const NormalSettings& settings,
                                const Eigen::Vector3f& viewpoint)
{
  auto out = std::make_shared<CloudNormal>();
  out->header = cloud.header;
  if (cloud.empty()) return out;

  // PCL's estimators take shared pointers; this one is never freed because the cloud is borrowed.
  const Cloud::ConstPtr borrowed(&cloud, [](const Cloud*) {});
  pcl::NormalEstimationOMP<Point, pcl::Normal> estimator(settings.num_threads);
  estimator.setInputCloud(borrowed);
  estimator.setSearchMethod(std::make_shared<pcl::search::KdTree<Point>>(false));
  estimator.setKSearch(settings.neighbours);
  estimator.setViewPoint(viewpoint.x(), viewpoint.y(), viewpoint.z());
  pcl::PointCloud<pcl::Normal> normals;
  estimator.compute(normals);

  out->reserve(cloud.size());
  for (size_t i = 0; i < cloud.size(); ++i)
  {
    const pcl::Normal& n = normals.points[i];
    if (!std::isfinite(n.normal_x) || !std::isfinite(n.normal_y) || !std::isfinite(n.normal_z))
      continue;
    PointNormal p;
    p.getVector3fMap() = cloud.points[i].getVector3fMap();
    p.rgba = cloud.points[i].rgba;
    p.getNormalVector3fMap() = n.getNormalVector3fMap();
    p.curvature = n.curvature;
    out->push_back(p);
  }
  out->is_dense = true;
  return out;
}
}  // namespace kinect_mapping
