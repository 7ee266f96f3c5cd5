// Open3D's ICP for bench_register (see open3d_icp.h); compiled only when
// CMake finds Open3D.
#include "open3d_icp.h"

#include <open3d/geometry/PointCloud.h>
#include <open3d/pipelines/registration/Registration.h>
#include <open3d/pipelines/registration/TransformationEstimation.h>

namespace pivotal::bench {

Eigen::Matrix4d open3dPointToPlane(const std::vector<Eigen::Vector3d>& target_points,
                                   const std::vector<Eigen::Vector3d>& target_normals,
                                   const std::vector<Eigen::Vector3d>& source, const Eigen::Matrix4d& init,
                                   double max_distance_mm, int max_iterations) {
  namespace reg = open3d::pipelines::registration;
  open3d::geometry::PointCloud target(target_points);
  target.normals_ = target_normals;
  const open3d::geometry::PointCloud src(source);
  const auto result =
      reg::RegistrationICP(src, target, max_distance_mm, init, reg::TransformationEstimationPointToPlane(),
                           reg::ICPConvergenceCriteria(1e-10, 1e-10, max_iterations));
  return result.transformation_;
}

}  // namespace pivotal::bench
