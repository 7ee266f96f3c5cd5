// The one translation unit that includes PCL's cloud io (slow to compile: keep
// everything else out of it). Clouds go through a project point type
// registered with PCL, written by PCL's PCD and PLY writers; reading goes
// through PCL after cloud_check has vetted the header, and picks the fields
// out of the generic PCLPointCloud2 so that a foreign cloud with only x, y, z
// (of any numeric type) reads as well as our own.
#include "pivotal/io/cloud_io.h"

#include <pcl/PCLPointCloud2.h>
#include <pcl/io/pcd_io.h>
#include <pcl/io/ply_io.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/register_point_struct.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>

#include "cloud_check.h"
#include "cloud_text.h"
#include "pivotal/io/atomic_file.h"
#include "pivotal/io/error.h"

namespace pivotal::io::pcl_types {
/// A digitized tip point as PCL sees it. `frame` is a double, not an int64:
/// PLY has no 64-bit integer type and older PCL (as in CloudCompare builds)
/// has no 8-byte integer PCD fields; a double holds every frame index below
/// 2^53 exactly.
struct EIGEN_ALIGN16 DigitizedPoint {
  PCL_ADD_POINT4D;
  double timestamp;
  double frame;
  float distance;
  PCL_MAKE_ALIGNED_OPERATOR_NEW
};
}  // namespace pivotal::io::pcl_types

POINT_CLOUD_REGISTER_POINT_STRUCT(pivotal::io::pcl_types::DigitizedPoint,
                                  (float, x, x)(float, y, y)(float, z, z)(double, timestamp,
                                                                          timestamp)(double, frame,
                                                                                     frame)(float, distance, distance))

namespace pivotal::io {

namespace {

using pcl_types::DigitizedPoint;

// PCL writes to a path, and has no place for our metadata: it writes a
// temporary file, the metadata line goes into its header (PCD `#` comment
// after the first line, PLY `comment` after the format line; readers skip
// both), and the result is written atomically over the target.
void finishWithMetadata(const std::string& path, const std::string& tmp, bool pcd, const CloudMetadata& meta) {
  std::ifstream in(tmp, std::ios::binary);
  std::string content((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  in.close();
  std::remove(tmp.c_str());
  std::size_t at = content.find('\n');
  if (!pcd && at != std::string::npos) at = content.find('\n', at + 1);  // after "format ..."
  if (at == std::string::npos) throwInputError(path, 0, "PCL wrote an unexpected header");
  const std::string line = (pcd ? "# pivotal " : "comment pivotal ") + detail::metadataJson(meta) + "\n";
  content.insert(at + 1, line);
  writeFileAtomic(path, content);
}

double fieldValue(const std::uint8_t* at, std::uint8_t type) {
  switch (type) {
    case pcl::PCLPointField::INT8: {
      std::int8_t v;
      std::memcpy(&v, at, 1);
      return v;
    }
    case pcl::PCLPointField::UINT8: {
      std::uint8_t v;
      std::memcpy(&v, at, 1);
      return v;
    }
    case pcl::PCLPointField::INT16: {
      std::int16_t v;
      std::memcpy(&v, at, 2);
      return v;
    }
    case pcl::PCLPointField::UINT16: {
      std::uint16_t v;
      std::memcpy(&v, at, 2);
      return v;
    }
    case pcl::PCLPointField::INT32: {
      std::int32_t v;
      std::memcpy(&v, at, 4);
      return v;
    }
    case pcl::PCLPointField::UINT32: {
      std::uint32_t v;
      std::memcpy(&v, at, 4);
      return v;
    }
    case pcl::PCLPointField::INT64: {
      std::int64_t v;
      std::memcpy(&v, at, 8);
      return static_cast<double>(v);
    }
    case pcl::PCLPointField::UINT64: {
      std::uint64_t v;
      std::memcpy(&v, at, 8);
      return static_cast<double>(v);
    }
    case pcl::PCLPointField::FLOAT32: {
      float v;
      std::memcpy(&v, at, 4);
      return v;
    }
    case pcl::PCLPointField::FLOAT64: {
      double v;
      std::memcpy(&v, at, 8);
      return v;
    }
    default:
      return std::nan("");
  }
}

std::size_t typeSize(std::uint8_t type) {
  switch (type) {
    case pcl::PCLPointField::INT8:
    case pcl::PCLPointField::UINT8:
      return 1;
    case pcl::PCLPointField::INT16:
    case pcl::PCLPointField::UINT16:
      return 2;
    case pcl::PCLPointField::INT32:
    case pcl::PCLPointField::UINT32:
    case pcl::PCLPointField::FLOAT32:
      return 4;
    case pcl::PCLPointField::INT64:
    case pcl::PCLPointField::UINT64:
    case pcl::PCLPointField::FLOAT64:
      return 8;
    default:
      return 0;
  }
}

const pcl::PCLPointField* findField(const pcl::PCLPointCloud2& c, const char* name, const std::string& path) {
  for (const auto& f : c.fields)
    if (f.name == name) {
      const std::size_t size = typeSize(f.datatype);
      if (size == 0 || f.offset + size > c.point_step)
        throwInputError(path, 0, std::string("field ") + name + " is malformed");
      return &f;
    }
  return nullptr;
}

std::vector<CloudPoint> readPoints(const std::string& path, bool pcd, std::uint64_t declared) {
  pcl::PCLPointCloud2 c;
  const int rc = pcd ? pcl::PCDReader().read(path, c) : pcl::PLYReader().read(path, c);
  if (rc < 0) throwInputError(path, 0, "PCL could not read the cloud (malformed data)");
  const std::uint64_t n = std::uint64_t{c.width} * c.height;
  if (n != declared || c.data.size() < n * c.point_step)
    throwInputError(path, 0, "cloud holds fewer points than its header declares");
  const auto* fx = findField(c, "x", path);
  const auto* fy = findField(c, "y", path);
  const auto* fz = findField(c, "z", path);
  if (fx == nullptr || fy == nullptr || fz == nullptr) throwInputError(path, 0, "cloud has no x, y, z fields");
  const auto* ft = findField(c, "timestamp", path);
  const auto* ff = findField(c, "frame", path);
  const auto* fd = findField(c, "distance", path);
  std::vector<CloudPoint> out(n);
  for (std::size_t i = 0; i < n; ++i) {
    const std::uint8_t* p = c.data.data() + i * c.point_step;
    out[i].position_mm = {fieldValue(p + fx->offset, fx->datatype), fieldValue(p + fy->offset, fy->datatype),
                          fieldValue(p + fz->offset, fz->datatype)};
    if (ft != nullptr) out[i].timestamp_s = fieldValue(p + ft->offset, ft->datatype);
    if (ff != nullptr) {
      const double f = fieldValue(p + ff->offset, ff->datatype);
      out[i].frame = std::isfinite(f) && std::abs(f) < 9e15 ? static_cast<std::int64_t>(std::llround(f)) : -1;
    }
    if (fd != nullptr) out[i].distance_mm = static_cast<float>(fieldValue(p + fd->offset, fd->datatype));
  }
  return out;
}

}  // namespace

void writeCloud(const std::string& path, const std::vector<CloudPoint>& points, const CloudMetadata& meta,
                CloudEncoding encoding) {
  const std::string ext = outputExtension(path);
  if (ext != ".pcd" && ext != ".ply")
    throwInputError(path, 0, "unknown cloud extension '" + ext + "' (use .pcd or .ply)");
  if (ext == ".ply" && (encoding == CloudEncoding::kAscii || points.empty())) {
    writeFileAtomic(path, detail::plyOfOurOwn(points, meta, encoding == CloudEncoding::kAscii));
    return;
  }
  pcl::PointCloud<DigitizedPoint> cloud;
  cloud.resize(points.size());
  for (std::size_t i = 0; i < points.size(); ++i) {
    DigitizedPoint& d = cloud[i];
    d.x = static_cast<float>(points[i].position_mm.x());
    d.y = static_cast<float>(points[i].position_mm.y());
    d.z = static_cast<float>(points[i].position_mm.z());
    d.data[3] = 1.0F;
    d.timestamp = points[i].timestamp_s;
    d.frame = static_cast<double>(points[i].frame);
    d.distance = points[i].distance_mm;
  }
  cloud.width = static_cast<std::uint32_t>(points.size());
  cloud.height = 1;
  cloud.is_dense = false;  // distance may be NaN
  std::error_code ec;
  const std::filesystem::path target(path);
  if (target.has_parent_path()) std::filesystem::create_directories(target.parent_path(), ec);
  const std::string tmp =
      path + ".pcl." + std::to_string(::getpid()) + "." + std::to_string(std::random_device{}() & 0xffffu);
  int rc = 0;
  pcl::PCLPointCloud2 blob;
  pcl::toPCLPointCloud2(cloud, blob);
  if (ext == ".pcd" && points.empty()) {
    // PCL's writers refuse a cloud without points, yet "nothing digitized" is
    // a valid answer: PCL's own header, and no data.
    std::string header =
        pcl::PCDWriter().generateHeaderBinary(blob, Eigen::Vector4f::Zero(), Eigen::Quaternionf::Identity());
    if (header.find("DATA ") == std::string::npos) header += "DATA binary\n";
    const std::size_t at = header.find('\n');
    header.insert(at + 1, "# pivotal " + detail::metadataJson(meta) + "\n");
    writeFileAtomic(path, header);
    return;
  }
  if (ext == ".pcd") {
    pcl::PCDWriter w;
    // 17 significant digits: doubles (epoch timestamps) survive ASCII exactly.
    if (encoding == CloudEncoding::kAscii)
      rc = w.writeASCII(tmp, blob, Eigen::Vector4f::Zero(), Eigen::Quaternionf::Identity(), 17);
    else if (encoding == CloudEncoding::kBinary || points.empty())
      rc = w.writeBinary(tmp, blob);
    else
      rc = w.writeBinaryCompressed(tmp, blob);
  } else {
    pcl::PLYWriter w;  // binary: PCL writes double properties exactly
    rc = w.writeBinary(tmp, blob, Eigen::Vector4f::Zero(), Eigen::Quaternionf::Identity(), false);
  }
  if (rc != 0) {
    std::remove(tmp.c_str());
    throwInputError(path, 0, "PCL could not write the cloud");
  }
  finishWithMetadata(path, tmp, ext == ".pcd", meta);
}

std::vector<CloudPoint> readCloud(const std::string& path, CloudMetadata* meta) {
  const std::string ext = outputExtension(path);
  detail::CloudHeader header;
  if (ext == ".pcd")
    header = detail::checkPcdFile(path);
  else if (ext == ".ply")
    header = detail::checkPlyFile(path);
  else
    throwInputError(path, 0, "unknown cloud extension '" + ext + "' (use .pcd or .ply)");
  std::vector<CloudPoint> out;
  if (header.points > 0) out = readPoints(path, ext == ".pcd", header.points);  // PCL refuses empty clouds
  if (meta != nullptr) {
    *meta = CloudMetadata{};
    const auto j = nlohmann::json::parse(detail::pivotalComment(header), nullptr, false);
    if (j.is_object()) {
      try {
        meta->frame = j.value("frame", meta->frame);
        meta->tip_radius_mm = j.value("tip_radius_mm", meta->tip_radius_mm);
        meta->tool = j.value("tool", meta->tool);
        meta->source = j.value("source", meta->source);
      } catch (const nlohmann::json::exception&) {
        throwInputError(path, 0, "the pivotal metadata comment has a key of the wrong type");
      }
    }
  }
  return out;
}

}  // namespace pivotal::io
