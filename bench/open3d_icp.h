#pragma once
// Open3D 0.16's point-to-plane RegistrationICP behind an Eigen-only
// interface: its headers stay in open3d_icp.cpp, apart from PCL's.

#include <Eigen/Geometry>
#include <vector>

namespace pivotal::bench {

/// Open3D's point-to-plane ICP of `source` onto the target cloud (points
/// with normals) from `init`, correspondences within `max_distance_mm`,
/// convergence as PCL's rows get it (relative change 1e-10, at most
/// `max_iterations`). Open3D builds its KD-tree of the target inside the
/// call, so the call's time includes it.
Eigen::Matrix4d open3dPointToPlane(const std::vector<Eigen::Vector3d>& target_points,
                                   const std::vector<Eigen::Vector3d>& target_normals,
                                   const std::vector<Eigen::Vector3d>& source, const Eigen::Matrix4d& init,
                                   double max_distance_mm, int max_iterations);

}  // namespace pivotal::bench
