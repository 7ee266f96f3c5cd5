// STL, read by a strict reader of our own: PCL's loadPolygonFileSTL (VTK's
// vtkSTLReader) sizes its arrays from a binary header's triangle count, so a
// hostile header claiming 10^9 triangles asks for gigabytes, and it cannot be
// pre-checked away because VTK also guesses ASCII vs binary on its own. Here a binary STL must be exactly
// 84 + 50 n bytes; anything else that starts with "solid" is parsed as ASCII,
// line by line, with the line named in every error. Writing binary STL is 50
// bytes a triangle, simpler than bringing VTK into the phantom generator.
#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <type_traits>
#include <vector>

#include "mesh_formats.h"
#include "pivotal/io/atomic_file.h"
#include "pivotal/io/error.h"
#include "pivotal/io/huge_pages.h"

namespace pivotal::io::detail {

namespace {

// Welds the copies of a vertex that STL repeats in every triangle (equal
// coordinates, -0 taken as 0), so the mesh has shared vertices (and vertex
// normals make sense downstream); ids in order of first appearance. A flat
// table with linear probing, written here because welding is a third of
// reading a large binary STL: std::unordered_map spent a node allocation per
// vertex and a pointer chase per lookup, this is one cache line a lookup.
// `Scalar` is the file's type: float for binary STL, double for ASCII.
template <class Scalar>
class VertexWelder {
 public:
  VertexWelder(Mesh& mesh, std::size_t expected_vertices) : mesh_(mesh) {
    std::size_t capacity = 1024;
    while (capacity < 2 * expected_vertices) capacity *= 2;
    rehash(capacity);
  }
  int add(const Scalar (&xyz)[3]) {
    Slot key;
    for (int k = 0; k < 3; ++k) {
      const Scalar c = xyz[k] + Scalar(0);  // + 0 folds -0 into 0
      std::memcpy(&key.bits[k], &c, sizeof c);
    }
    for (std::size_t i = home(key);; i = (i + 1) & mask_) {
      Slot& slot = slots_[i];
      if (slot.id == kEmpty) {
        const int id = static_cast<int>(mesh_.vertices.size());
        slot = key;
        slot.id = id;
        mesh_.vertices.emplace_back(double{xyz[0]}, double{xyz[1]}, double{xyz[2]});
        if (10 * mesh_.vertices.size() > 7 * slots_.size()) rehash(2 * slots_.size());
        return id;
      }
      if (slot.bits == key.bits) return slot.id;
    }
  }

 private:
  using Bits = std::conditional_t<sizeof(Scalar) == 4, std::uint32_t, std::uint64_t>;
  static constexpr int kEmpty = -1;
  struct Slot {
    std::array<Bits, 3> bits{};
    int id = kEmpty;
  };
  std::size_t home(const Slot& s) const {
    const std::uint64_t h = (std::uint64_t{s.bits[0]} * 0x9E3779B97F4A7C15ull) ^
                            (std::uint64_t{s.bits[1]} * 0xC2B2AE3D27D4EB4Full) ^
                            (std::uint64_t{s.bits[2]} * 0x165667B19E3779F9ull);
    return static_cast<std::size_t>((h ^ (h >> 31)) * 0x9E3779B97F4A7C15ull >> shift_);
  }
  void rehash(std::size_t capacity) {
    std::vector<Slot, HugePageAllocator<Slot>> old(capacity);
    old.swap(slots_);
    mask_ = capacity - 1;
    shift_ = 64;
    for (std::size_t c = capacity; c > 1; c /= 2) --shift_;
    for (const Slot& s : old)
      if (s.id != kEmpty) {
        std::size_t i = home(s);
        while (slots_[i].id != kEmpty) i = (i + 1) & mask_;
        slots_[i] = s;
      }
  }
  Mesh& mesh_;
  std::vector<Slot, HugePageAllocator<Slot>> slots_;
  std::size_t mask_ = 0;
  int shift_ = 64;
};

// `in` stands after the 84-byte header; the size check has made sure the
// file holds all `n` records. Read in chunks that stay in the cache, rather
// than the whole file into a fresh buffer (50 MB of first-touch faults and
// a copy for a 1M-triangle mesh).
void readBinary(const std::string& path, std::ifstream& in, std::uint32_t n, Mesh& mesh) {
  constexpr std::size_t kRecord = 50;
  constexpr std::size_t kChunk = 16384;  // records per read: 800 kB
  mesh.triangles.reserve(n);
  adviseHugePages(mesh.triangles.data(), mesh.triangles.capacity() * sizeof(Eigen::Vector3i));
  // A closed mesh has about n / 2 vertices; more only grows the vector.
  mesh.vertices.reserve(n / 2 + 16);
  adviseHugePages(mesh.vertices.data(), mesh.vertices.capacity() * sizeof(Eigen::Vector3d));
  VertexWelder<float> weld(mesh, n / 2 + 16);
  std::vector<char> buffer(kChunk * kRecord);
  for (std::uint32_t first = 0; first < n;) {
    const auto count = static_cast<std::uint32_t>(std::min<std::size_t>(kChunk, n - first));
    in.read(buffer.data(), static_cast<std::streamsize>(count * kRecord));
    if (static_cast<std::size_t>(in.gcount()) != count * kRecord)
      throwInputError(path, 0, "cannot read the whole file");
    for (std::uint32_t r = 0; r < count; ++r) {
      float f[3][3];
      std::memcpy(f, buffer.data() + r * kRecord + 12, sizeof f);  // after the normal: three vertices
      Eigen::Vector3i tri;
      for (int k = 0; k < 3; ++k) {
        if (!(std::isfinite(f[k][0]) && std::isfinite(f[k][1]) && std::isfinite(f[k][2])))
          throwInputError(path, 0, "triangle " + std::to_string(first + r) + " has a non-finite vertex");
        tri[k] = weld.add(f[k]);
      }
      mesh.triangles.push_back(tri);
    }
    first += count;
  }
}

void readAscii(const std::string& path, std::istream& in, Mesh& mesh) {
  VertexWelder<double> merge(mesh, 0);
  std::string line, word;
  std::int64_t line_no = 0;
  int in_facet = -1;  // vertices seen in the current facet, -1 outside a facet
  Eigen::Vector3i tri;
  bool solid = false;
  while (std::getline(in, line)) {
    ++line_no;
    std::istringstream s(line);
    if (!(s >> word)) continue;
    if (word == "solid") {
      if (line_no == 1 || !solid) mesh.declared_space = spaceTag(line);
      solid = true;
    } else if (!solid) {
      throwInputError(path, line_no, "ASCII STL must start with 'solid'");
    } else if (word == "facet") {
      if (in_facet >= 0) throwInputError(path, line_no, "'facet' inside a facet");
      in_facet = 0;
    } else if (word == "vertex") {
      double v[3];
      if (in_facet < 0 || in_facet > 2 || !(s >> v[0] >> v[1] >> v[2]))
        throwInputError(path, line_no, in_facet > 2 ? "facet with more than 3 vertices" : "malformed 'vertex' line");
      if (!(std::isfinite(v[0]) && std::isfinite(v[1]) && std::isfinite(v[2])))
        throwInputError(path, line_no, "non-finite vertex");
      tri[in_facet++] = merge.add(v);
    } else if (word == "endfacet") {
      if (in_facet != 3) throwInputError(path, line_no, "facet without 3 vertices");
      mesh.triangles.push_back(tri);
      in_facet = -1;
    } else if (word == "outer" || word == "endloop") {
      continue;
    } else if (word == "endsolid") {
      if (in_facet >= 0) throwInputError(path, line_no, "'endsolid' inside a facet");
      solid = false;
    } else {
      throwInputError(path, line_no, "not an STL line: '" + line.substr(0, 60) + "'");
    }
  }
  if (in_facet >= 0) throwInputError(path, line_no, "file ends inside a facet (truncated)");
}

}  // namespace

void readStl(const std::string& path, Mesh& mesh) {
  std::error_code ec;
  const std::uintmax_t size = std::filesystem::file_size(path, ec);
  if (ec) throwInputError(path, 0, "cannot read: " + ec.message());
  if (size == 0) throwInputError(path, 0, "file is empty");
  std::ifstream in(path, std::ios::binary);
  if (!in) throwInputError(path, 0, "cannot open");
  char head[84] = {};
  in.read(head, 84);
  const auto got = static_cast<std::uintmax_t>(in.gcount());
  std::uint32_t n = 0;
  if (got == 84) std::memcpy(&n, head + 80, 4);
  if (got == 84 && size == 84 + 50 * std::uintmax_t{n}) {
    // Exact size: binary. Its size, not its header, bounds the memory.
    mesh.declared_space = spaceTag(std::string(head, 80));
    readBinary(path, in, n, mesh);
    return;
  }
  std::string start(head, static_cast<std::size_t>(got));
  const std::size_t first = start.find_first_not_of(" \t\r\n");
  if (first != std::string::npos && start.compare(first, 5, "solid") == 0 && start.find('\0') == std::string::npos) {
    in.clear();
    in.seekg(0);
    readAscii(path, in, mesh);
    return;
  }
  if (got < 84) throwInputError(path, 0, "too short for a binary STL (" + std::to_string(size) + " bytes)");
  throwInputError(path, 0,
                  "binary STL header declares " + std::to_string(n) + " triangles (" +
                      std::to_string(84 + 50 * std::uintmax_t{n}) + " bytes), the file has " + std::to_string(size) +
                      " bytes (truncated or not an STL)");
}

}  // namespace pivotal::io::detail

namespace pivotal::io {

void writeMeshStl(const std::string& path, const Mesh& mesh, const std::string& header_note) {
  std::string bytes(84 + 50 * mesh.triangles.size(), '\0');
  std::string note = header_note.empty() ? std::string("pivotal binary STL, mm") : header_note;
  std::memcpy(bytes.data(), note.data(), std::min<std::size_t>(note.size(), 80));
  const auto n = static_cast<std::uint32_t>(mesh.triangles.size());
  std::memcpy(bytes.data() + 80, &n, 4);
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    const Eigen::Vector3i& tri = mesh.triangles[t];
    const Eigen::Vector3d& a = mesh.vertices.at(static_cast<std::size_t>(tri[0]));
    const Eigen::Vector3d& b = mesh.vertices.at(static_cast<std::size_t>(tri[1]));
    const Eigen::Vector3d& c = mesh.vertices.at(static_cast<std::size_t>(tri[2]));
    const Eigen::Vector3d normal = (b - a).cross(c - a).normalized();
    float f[12];
    for (int k = 0; k < 3; ++k) {
      f[k] = static_cast<float>(normal[k]);
      f[3 + k] = static_cast<float>(a[k]);
      f[6 + k] = static_cast<float>(b[k]);
      f[9 + k] = static_cast<float>(c[k]);
    }
    std::memcpy(bytes.data() + 84 + 50 * t, f, sizeof f);
  }
  writeFileAtomic(path, bytes);
}

}  // namespace pivotal::io
