// The one translation unit that includes PCL's cloud io (slow to compile: keep
// everything else out of it). Clouds are laid out as a PCLPointCloud2 and
// written by PCL's PCD and PLY writers; reading goes
// through PCL after cloud_check has vetted the header, and picks the fields
// out of the generic PCLPointCloud2 so that a foreign cloud with only x, y, z
// (of any numeric type) reads as well as our own.
#include "pivotal/io/cloud_io.h"

#include <fcntl.h>
#include <pcl/PCLPointCloud2.h>
#include <pcl/io/pcd_io.h>
#include <pcl/io/ply_io.h>
#include <sys/statvfs.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <exception>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <ostream>
#include <streambuf>

#include "cloud_check.h"
#include "cloud_text.h"
#include "pivotal/io/atomic_file.h"
#include "pivotal/io/error.h"
#include "pivotal/io/huge_pages.h"
#include "pivotal/io/input_file.h"

namespace pivotal::io {

namespace {

// The fields of a written cloud, packed: 32 bytes a point (a PCL point type
// pads to 48, which a binary PCD carries as `_` fields). `frame` is a
// double, not an int64: PLY has no 64-bit integer type and older PCL (as in
// CloudCompare builds) has no 8-byte integer PCD fields; a double holds
// every frame index below 2^53 exactly.
struct FieldSpec {
  const char* name;
  std::uint32_t offset;
  std::uint8_t type;
};
constexpr FieldSpec kFields[] = {
    {"x", 0, pcl::PCLPointField::FLOAT32},      {"y", 4, pcl::PCLPointField::FLOAT32},
    {"z", 8, pcl::PCLPointField::FLOAT32},      {"timestamp", 12, pcl::PCLPointField::FLOAT64},
    {"frame", 20, pcl::PCLPointField::FLOAT64}, {"distance", 28, pcl::PCLPointField::FLOAT32}};
constexpr std::uint32_t kPointStep = 32;
// A PLY also carries the per-point fields under the names CloudCompare loads
// as scalar fields by itself (its PLY reader takes a property as one without
// asking only when the name holds "scalar" or "intensity"; it shows them
// without the prefix). CloudCompare keeps scalar fields as float32, which
// cannot hold an epoch timestamp (steps of 2 minutes at 1.7e9 s) or a large
// frame counter (steps of 64 at 6.5e8): time and frame count from the
// cloud's first point.
constexpr FieldSpec kScalarFields[] = {{"scalar_time_from_first_s", 32, pcl::PCLPointField::FLOAT32},
                                       {"scalar_frames_from_first", 36, pcl::PCLPointField::FLOAT32},
                                       {"scalar_distance", 40, pcl::PCLPointField::FLOAT32}};
constexpr std::uint32_t kPlyPointStep = 44;

pcl::PCLPointCloud2 blobOf(const std::vector<CloudPoint>& points, bool scalar_fields) {
  pcl::PCLPointCloud2 blob;
  const auto add = [&blob](const FieldSpec& f) {
    pcl::PCLPointField field;
    field.name = f.name;
    field.offset = f.offset;
    field.datatype = f.type;
    field.count = 1;
    blob.fields.push_back(field);
  };
  for (const FieldSpec& f : kFields) add(f);
  if (scalar_fields)
    for (const FieldSpec& f : kScalarFields) add(f);
  const std::uint32_t step = scalar_fields ? kPlyPointStep : kPointStep;
  blob.width = static_cast<std::uint32_t>(points.size());
  blob.height = 1;
  blob.point_step = step;
  blob.row_step = step * blob.width;
  blob.is_dense = false;  // distance may be NaN
  blob.data.reserve(std::size_t{step} * points.size());
  detail::adviseHugePages(blob.data.data(), blob.data.capacity());
  blob.data.resize(std::size_t{step} * points.size());
  std::uint8_t* at = blob.data.data();
  const double t0 = detail::firstTime(points);
  const double f0 = points.empty() ? 0.0 : static_cast<double>(points.front().frame);
  for (const CloudPoint& p : points) {
    const float xyz[3] = {static_cast<float>(p.position_mm.x()), static_cast<float>(p.position_mm.y()),
                          static_cast<float>(p.position_mm.z())};
    const double frame = static_cast<double>(p.frame);
    std::memcpy(at, xyz, sizeof xyz);
    std::memcpy(at + 12, &p.timestamp_s, 8);
    std::memcpy(at + 20, &frame, 8);
    std::memcpy(at + 28, &p.distance_mm, 4);
    if (scalar_fields) {
      const float scalars[3] = {static_cast<float>(p.timestamp_s - t0), static_cast<float>(frame - f0), p.distance_mm};
      std::memcpy(at + 32, scalars, sizeof scalars);
    }
    at += step;
  }
  return blob;
}

// PCL has no place for our metadata line: it goes into the header as it
// passes through this buffer on its way to the atomic file (PCD: a `#`
// comment after the first line; PLY: a `comment` after the format line;
// readers skip both). Errors are kept and rethrown by finish(), so that
// none crosses PCL's code.
class MetadataInserter final : public std::streambuf {
 public:
  MetadataInserter(AtomicFileWriter& out, std::string line, int after_lines)
      : out_(out), line_(std::move(line)), lines_left_(after_lines), buffer_(std::size_t{1} << 20) {
    setp(buffer_.data(), buffer_.data() + buffer_.size());
  }
  /// Flushes, then throws what went wrong (also a header without the line).
  void finish(const std::string& path) {
    flush();
    if (error_) std::rethrow_exception(error_);
    if (lines_left_ > 0) throwInputError(path, 0, "PCL wrote an unexpected header");
  }

 protected:
  int_type overflow(int_type c) override {
    if (!flush()) return traits_type::eof();
    if (!traits_type::eq_int_type(c, traits_type::eof())) {
      *pptr() = traits_type::to_char_type(c);
      pbump(1);
    }
    return traits_type::not_eof(c);
  }
  int sync() override { return flush() ? 0 : -1; }

 private:
  bool flush() {
    if (error_) return false;
    const char* p = pbase();
    std::size_t n = static_cast<std::size_t>(pptr() - pbase());
    try {
      while (lines_left_ > 0 && n > 0) {
        const auto* nl = static_cast<const char*>(std::memchr(p, '\n', n));
        if (nl == nullptr) break;
        const std::size_t head = static_cast<std::size_t>(nl - p) + 1;
        out_.append(p, head);
        p += head;
        n -= head;
        if (--lines_left_ == 0) out_.append(line_.data(), line_.size());
      }
      out_.append(p, n);
    } catch (...) {
      error_ = std::current_exception();
      return false;
    }
    setp(buffer_.data(), buffer_.data() + buffer_.size());
    return true;
  }

  AtomicFileWriter& out_;
  std::string line_;
  int lines_left_;
  std::vector<char> buffer_;
  std::exception_ptr error_;
};

// PCL's file writers do not report a full disk: their stream just stops,
// and what reaches us is a file cut short (a header cut short reads as an
// unexpected header). The free space of the file's disk tells it, so that a
// full disk is said as one.
bool diskIsFull(const std::string& file) {
  struct statvfs st {};
  const std::string folder = std::filesystem::path(file).parent_path().string();
  return ::statvfs(folder.empty() ? "." : folder.c_str(), &st) == 0 && st.f_bavail == 0;
}

[[noreturn]] void failPclWrite(const std::string& path, const std::string& tmp) {
  const bool full = diskIsFull(tmp);
  std::remove(tmp.c_str());
  throwInputError(path, 0,
                  full ? std::string(std::strerror(ENOSPC)) + " (PCL's temporary file " + tmp + " was cut short)"
                       : "PCL could not write the cloud");
}

std::string metadataLine(bool pcd, const CloudMetadata& meta) {
  return (pcd ? "# pivotal " : "comment pivotal ") + detail::metadataJson(meta) + "\n";
}

// PCL's writers that only take a path write a temporary file; it streams
// through the inserter into the target.
void copyWithMetadata(const std::string& path, const std::string& tmp, bool pcd, const CloudMetadata& meta) {
  std::ifstream in(tmp, std::ios::binary);
  AtomicFileWriter out(path);
  MetadataInserter buf(out, metadataLine(pcd, meta), pcd ? 1 : 2);
  std::ostream os(&buf);
  os << in.rdbuf();
  in.close();
  std::remove(tmp.c_str());
  buf.finish(path);
  if (!os) throwInputError(path, 0, "cannot read back what PCL wrote");
  out.commit();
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

std::vector<CloudPoint> readPoints(const std::string& path, const std::string& open_as, bool pcd,
                                   std::uint64_t declared) {
  pcl::PCLPointCloud2 c;
  const int rc = pcd ? pcl::PCDReader().read(open_as, c) : pcl::PLYReader().read(open_as, c);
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
  const bool pcd = ext == ".pcd";
  const pcl::PCLPointCloud2 blob = blobOf(points, !pcd);
  if (pcd && points.empty()) {
    // PCL's writers refuse a cloud without points, yet "nothing digitized" is
    // a valid answer: PCL's own header, and no data.
    std::string header =
        pcl::PCDWriter().generateHeaderBinary(blob, Eigen::Vector4f::Zero(), Eigen::Quaternionf::Identity());
    if (header.find("DATA ") == std::string::npos) header += "DATA binary\n";
    const std::size_t at = header.find('\n');
    header.insert(at + 1, metadataLine(true, meta));
    writeFileAtomic(path, header);
    return;
  }
  if (pcd && encoding == CloudEncoding::kBinary) {
    // PCL's binary PCD writer maps the file into memory: on a full disk the
    // copy into the mapping dies of SIGBUS. Its header, then the points as
    // they lie in the blob (which is what that writer copies), go through the
    // atomic writer instead, which says "No space left on device".
    AtomicFileWriter out(path);
    MetadataInserter buf(out, metadataLine(true, meta), 1);
    std::ostream os(&buf);
    std::string header =
        pcl::PCDWriter().generateHeaderBinary(blob, Eigen::Vector4f::Zero(), Eigen::Quaternionf::Identity());
    if (header.find("DATA ") == std::string::npos) header += "DATA binary\n";
    os << header;
    os.write(reinterpret_cast<const char*>(blob.data.data()), static_cast<std::streamsize>(blob.data.size()));
    buf.finish(path);
    if (!os) throwInputError(path, 0, "PCL could not write the cloud");
    out.commit();
    return;
  }
  if (pcd && encoding == CloudEncoding::kBinaryCompressed) {
    // The default: PCL compresses into a stream, straight into the target.
    AtomicFileWriter out(path);
    MetadataInserter buf(out, metadataLine(true, meta), 1);
    std::ostream os(&buf);
    const int rc =
        pcl::PCDWriter().writeBinaryCompressed(os, blob, Eigen::Vector4f::Zero(), Eigen::Quaternionf::Identity());
    buf.finish(path);
    if (rc != 0 || !os) throwInputError(path, 0, "PCL could not write the cloud");
    out.commit();
    return;
  }
  // PCL writes a file of its own by name: beside the real target, under a
  // temporary name that a later write removes if this process dies.
  const std::string target = outputTarget(path);
  removeStaleTemporaries(target);
  const std::string tmp = temporaryPathFor(target);
  int rc = 0;
  if (pcd) {
    pcl::PCDWriter w;
    // 17 significant digits: doubles (epoch timestamps) survive ASCII exactly.
    rc = w.writeASCII(tmp, blob, Eigen::Vector4f::Zero(), Eigen::Quaternionf::Identity(), 17);
  } else {
    pcl::PLYWriter w;  // binary: PCL writes double properties exactly
    rc = w.writeBinary(tmp, blob, Eigen::Vector4f::Zero(), Eigen::Quaternionf::Identity(), false);
  }
  if (rc != 0 || diskIsFull(tmp)) failPclWrite(path, tmp);
  copyWithMetadata(path, tmp, pcd, meta);
}

// The file as it is when opened: its header is checked and its points read by
// two readers (ours, then PCL's), each opening it by name, so a writer that
// replaces it in between (a live capture's checkpoint, renamed over it) would
// pair one version's header with another's points. Both open the same
// inode through /proc/self/fd instead; without /proc, the path itself.
class PinnedFile {
 public:
  explicit PinnedFile(const std::string& path) : fd_(::open(path.c_str(), O_RDONLY | O_CLOEXEC)) {
    const std::string proc = "/proc/self/fd/" + std::to_string(fd_);
    std::error_code ec;
    name_ = fd_ >= 0 && std::filesystem::exists(proc, ec) ? proc : path;
  }
  ~PinnedFile() {
    if (fd_ >= 0) ::close(fd_);
  }
  PinnedFile(const PinnedFile&) = delete;
  PinnedFile& operator=(const PinnedFile&) = delete;
  [[nodiscard]] const std::string& name() const { return name_; }

 private:
  int fd_;
  std::string name_;
};

std::vector<CloudPoint> readCloud(const std::string& path, CloudMetadata* meta) {
  const std::string ext = outputExtension(path);
  if (ext != ".pcd" && ext != ".ply")
    throwInputError(path, 0, "unknown cloud extension '" + ext + "' (use .pcd or .ply)");
  requireRegularFile(path, "a point cloud file");
  const PinnedFile file(path);
  const detail::CloudHeader header =
      ext == ".pcd" ? detail::checkPcdFile(path, file.name()) : detail::checkPlyFile(path, file.name());
  std::vector<CloudPoint> out;
  if (header.points > 0) out = readPoints(path, file.name(), ext == ".pcd", header.points);  // PCL refuses empty clouds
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
