// PLY and OBJ meshes through PCL (and the VTK reader it wraps for OBJ),
// after our own checks: PCL and VTK trust the counts in a header and allocate
// what it claims, so every count is first checked against the file's size.
// The only translation unit that includes PCL's mesh io.
#include <pcl/PolygonMesh.h>
#include <pcl/conversions.h>
#include <pcl/io/ply_io.h>
#include <pcl/io/vtk_lib_io.h>  // OBJ
#include <pcl/point_types.h>

#include <algorithm>
#include <cctype>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "cloud_check.h"
#include "mesh_formats.h"
#include "pivotal/io/error.h"
#include "pivotal/io/input_file.h"

namespace pivotal::io::detail {

namespace {

void fromPolygonMesh(const std::string& path, const pcl::PolygonMesh& in, Mesh& mesh) {
  pcl::PointCloud<pcl::PointXYZ> cloud;
  pcl::fromPCLPointCloud2(in.cloud, cloud);
  mesh.vertices.reserve(cloud.size());
  for (const auto& p : cloud) mesh.vertices.emplace_back(p.x, p.y, p.z);
  for (const auto& poly : in.polygons) {
    // Polygons with more than 3 corners (OBJ quads) become fans.
    for (std::size_t k = 2; k < poly.vertices.size(); ++k)
      mesh.triangles.emplace_back(static_cast<int>(poly.vertices[0]), static_cast<int>(poly.vertices[k - 1]),
                                  static_cast<int>(poly.vertices[k]));
  }
  if (mesh.triangles.empty()) throwInputError(path, 0, "mesh has no triangles");
}

}  // namespace

std::string readWholeFile(const std::string& path, std::uintmax_t& size) {
  std::error_code ec;
  size = std::filesystem::file_size(path, ec);
  if (ec) throwInputError(path, 0, "cannot read: " + ec.message());
  if (size == 0) throwInputError(path, 0, "file is empty");
  std::ifstream in(path, std::ios::binary);
  std::string bytes(static_cast<std::size_t>(size), '\0');
  in.read(bytes.data(), static_cast<std::streamsize>(size));
  if (static_cast<std::uintmax_t>(in.gcount()) != size) throwInputError(path, 0, "cannot read the whole file");
  return bytes;
}

void readPlyMesh(const std::string& path, Mesh& mesh) {
  const CloudHeader h = checkPlyFile(path);
  const bool has_faces = std::any_of(h.elements.begin(), h.elements.end(), [](const PlyElement& e) {
    return e.name == "face" && e.count > 0 && !e.properties.empty() && !e.properties.front().list_count.empty();
  });
  if (!has_faces) throwInputError(path, 0, "PLY has no face element: a point cloud, not a mesh");
  for (const auto& c : h.comments)
    if (mesh.declared_space.empty()) mesh.declared_space = spaceTag(c);
  pcl::PolygonMesh pm;
  pcl::PLYReader reader;
  if (reader.read(path, pm) < 0) throwInputError(path, 0, "PCL could not read the PLY mesh");
  fromPolygonMesh(path, pm, mesh);
}

void readObjMesh(const std::string& path, Mesh& mesh) {
  // Streamed twice rather than held whole: a sparse or binary file is refused
  // at its first NUL, and a real OBJ costs no copy of its text beside the
  // mesh the reader builds.
  requireTextLines(path, "an OBJ (text) file", std::size_t{1} << 20);
  std::ifstream in(path, std::ios::binary);
  if (!in) throwInputError(path, 0, "cannot open");
  std::size_t v = 0, f = 0;
  std::int64_t line_no = 0;
  for (std::string line; std::getline(in, line);) {
    ++line_no;
    if (line.rfind("v ", 0) == 0)
      ++v;
    else if (line.rfind("f ", 0) == 0) {
      ++f;
      // Our check of the indices: VTK's reader does not range-check them all.
      std::istringstream s(line.substr(2));
      for (std::string corner; s >> corner;) {
        const long long idx = std::atoll(corner.c_str());
        if (idx == 0 || (idx > 0 && static_cast<std::size_t>(idx) > v) ||
            (idx < 0 && static_cast<std::size_t>(-idx) > v))
          throwInputError(path, line_no, "face refers to vertex " + corner + " of " + std::to_string(v) + " so far");
      }
    } else if (line.rfind('#', 0) == 0 && mesh.declared_space.empty() && v == 0) {
      mesh.declared_space = spaceTag(line);
    }
  }
  if (v == 0 || f == 0) throwInputError(path, 0, "OBJ has no vertices or no faces");
  pcl::PolygonMesh pm;
  if (pcl::io::loadPolygonFileOBJ(path, pm) <= 0) throwInputError(path, 0, "could not read the OBJ mesh");
  fromPolygonMesh(path, pm, mesh);
}

}  // namespace pivotal::io::detail
