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
#include <unordered_map>

#include "mesh_formats.h"
#include "pivotal/io/atomic_file.h"
#include "pivotal/io/error.h"

namespace pivotal::io::detail {

namespace {

// Merges the copies of a vertex that STL repeats in every triangle, so the
// mesh has shared vertices (and vertex normals make sense downstream).
class VertexMerger {
 public:
  explicit VertexMerger(Mesh& mesh) : mesh_(mesh) {}
  int add(const Eigen::Vector3d& v) {
    const Key key{v.x() + 0.0, v.y() + 0.0, v.z() + 0.0};  // + 0.0 folds -0 into 0
    const auto it = index_.find(key);
    if (it != index_.end()) return it->second;
    const int id = static_cast<int>(mesh_.vertices.size());
    mesh_.vertices.push_back(v);
    index_.emplace(key, id);
    return id;
  }

 private:
  using Key = std::array<double, 3>;
  struct Hash {
    std::size_t operator()(const Key& k) const {
      std::size_t h = 0;
      for (double d : k) {
        std::uint64_t bits = 0;
        std::memcpy(&bits, &d, sizeof bits);
        h = h * 1000003u ^ std::hash<std::uint64_t>{}(bits);
      }
      return h;
    }
  };
  Mesh& mesh_;
  std::unordered_map<Key, int, Hash> index_;
};

void readBinary(const std::string& path, const std::string& bytes, Mesh& mesh) {
  mesh.declared_space = spaceTag(bytes.substr(0, 80));
  std::uint32_t n = 0;
  std::memcpy(&n, bytes.data() + 80, 4);
  VertexMerger merge(mesh);
  mesh.triangles.reserve(n);
  for (std::uint32_t t = 0; t < n; ++t) {
    const char* rec = bytes.data() + 84 + std::size_t{50} * t;
    float f[12];
    std::memcpy(f, rec, sizeof f);  // normal, then three vertices
    Eigen::Vector3i tri;
    for (int k = 0; k < 3; ++k) {
      const Eigen::Vector3d v(f[3 + 3 * k], f[4 + 3 * k], f[5 + 3 * k]);
      if (!v.allFinite()) throwInputError(path, 0, "triangle " + std::to_string(t) + " has a non-finite vertex");
      tri[k] = merge.add(v);
    }
    mesh.triangles.push_back(tri);
  }
}

void readAscii(const std::string& path, std::istream& in, Mesh& mesh) {
  VertexMerger merge(mesh);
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
      Eigen::Vector3d v;
      if (in_facet < 0 || in_facet > 2 || !(s >> v.x() >> v.y() >> v.z()))
        throwInputError(path, line_no, in_facet > 2 ? "facet with more than 3 vertices" : "malformed 'vertex' line");
      if (!v.allFinite()) throwInputError(path, line_no, "non-finite vertex");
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
    // Exact size: binary. The file is read whole; its size, not its header, bounds the memory.
    std::string bytes(static_cast<std::size_t>(size), '\0');
    in.seekg(0);
    in.read(bytes.data(), static_cast<std::streamsize>(size));
    if (static_cast<std::uintmax_t>(in.gcount()) != size) throwInputError(path, 0, "cannot read the whole file");
    readBinary(path, bytes, mesh);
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
