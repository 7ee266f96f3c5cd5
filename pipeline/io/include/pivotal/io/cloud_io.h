#pragma once
// Point clouds on disk (PCD v0.7 and PLY) without PCL in the header: the
// digitizing and registration stages work on these Eigen-typed points, and
// only cloud_io.cpp sees PCL.

#include <Eigen/Core>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

namespace pivotal::io {

/// One digitized tip point.
struct CloudPoint {
  Eigen::Vector3d position_mm = Eigen::Vector3d::Zero();  ///< in CloudMetadata::frame
  double timestamp_s = 0.0;                               ///< source time (double: epoch times)
  std::int64_t frame = -1;                                ///< frame index in the recording, -1 unknown
  /// Signed distance to a reference surface [mm] (registration stage), NaN
  /// when not computed.
  float distance_mm = std::numeric_limits<float>::quiet_NaN();
};

/// What travels with a cloud so later stages can use it.
struct CloudMetadata {
  std::string frame = "tracker";  ///< "tracker" or the reference tool's name
  double tip_radius_mm = 0.0;     ///< from the tool file: points lie one radius off the surface
  std::string tool;               ///< tool name
  std::string source;             ///< where the points came from
};

enum class CloudEncoding { kBinaryCompressed, kBinary, kAscii };

/// Writes `.pcd` (binary_compressed by default, or ASCII/binary) or `.ply`
/// (binary little-endian by default, or ASCII), by extension, atomically.
/// Fields: x y z (float), timestamp (double), frame (int64 or double), distance (float).
/// Throws InputError naming the path on failure or an unknown extension.
void writeCloud(const std::string& path, const std::vector<CloudPoint>& points, const CloudMetadata& meta,
                CloudEncoding encoding = CloudEncoding::kBinaryCompressed);

/// Reads any PCD or PLY with x, y, z; the other fields are optional (missing
/// ones keep their defaults). Checks the file before handing it to PCL (PCL's
/// readers are not safe on hostile files). Throws InputError naming the path.
std::vector<CloudPoint> readCloud(const std::string& path, CloudMetadata* meta = nullptr);

}  // namespace pivotal::io
