// readMesh: picks the reader by extension (case-insensitive), then applies
// what every format shares: index checks, unit conversion, degenerate
// triangles counted and left out, and the refusal of a mesh with no triangles.
#include "pivotal/io/mesh_io.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cctype>
#include <cstdio>
#include <filesystem>

#include "mesh_formats.h"
#include "pivotal/cal/names.h"
#include "pivotal/io/error.h"
#include "pivotal/io/input_file.h"

namespace pivotal::io {

namespace detail {

std::string spaceTag(const std::string& text) {
  if (text.find("SPACE=LPS") != std::string::npos) return "LPS";
  if (text.find("SPACE=RAS") != std::string::npos) return "RAS";
  return {};
}

}  // namespace detail

namespace {

std::string lowerExtension(const std::string& path) {
  std::string ext = std::filesystem::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return ext;
}

// Relative to the mesh's size: a triangle whose area is below this fraction
// of its longest edge squared has (near-)collinear vertices.
constexpr double kDegenerateRatio = 1e-12;

// No anatomy or phantom pivotal registers lies a kilometre from its origin:
// a vertex beyond this is a corrupt file (or units far off), refused here so
// that every closest-point backend sees the same mesh.
constexpr double kMaxVertexMm = 1e6;

std::string vertexText(const Mesh& mesh, std::size_t i, const Eigen::Vector3d& v) {
  std::string where = "vertex " + std::to_string(i);
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t)
    if ((mesh.triangles[t].array() == static_cast<int>(i)).any()) {
      where += " (of triangle " + std::to_string(t) + ")";
      break;
    }
  char text[160];
  std::snprintf(text, sizeof text, " at (%.6g, %.6g, %.6g)", v.x(), v.y(), v.z());
  return where + text;
}

void finish(const std::string& path, Mesh& mesh, double scale) {
  const auto nv = static_cast<long long>(mesh.vertices.size());
  for (std::size_t i = 0; i < mesh.vertices.size(); ++i) {
    Eigen::Vector3d& v = mesh.vertices[i];
    if (!v.allFinite()) throwInputError(path, 0, "mesh " + vertexText(mesh, i, v) + " is not finite");
    if (scale != 1.0) v *= scale;
    if (!(v.cwiseAbs().maxCoeff() <= kMaxVertexMm))
      throwInputError(path, 0,
                      "mesh " + vertexText(mesh, i, v) +
                          " mm lies more than 10^6 mm (1 km) from the origin: not a model (a corrupt file, or the "
                          "wrong --mesh-units)");
  }
  // Degenerate triangles are squeezed out in place (a second array of 1M
  // triangles was 12 MB of fresh pages).
  std::size_t kept = 0;
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    const Eigen::Vector3i tri = mesh.triangles[t];
    for (int k = 0; k < 3; ++k)
      if (tri[k] < 0 || tri[k] >= nv)
        throwInputError(path, 0,
                        "triangle " + std::to_string(t) + " refers to vertex " + std::to_string(tri[k]) + " of " +
                            std::to_string(nv));
    const Eigen::Vector3d& a = mesh.vertices[static_cast<std::size_t>(tri[0])];
    const Eigen::Vector3d& b = mesh.vertices[static_cast<std::size_t>(tri[1])];
    const Eigen::Vector3d& c = mesh.vertices[static_cast<std::size_t>(tri[2])];
    const double longest = std::max({(b - a).squaredNorm(), (c - b).squaredNorm(), (a - c).squaredNorm()});
    const double area2 = (b - a).cross(c - a).norm();
    if (tri[0] == tri[1] || tri[1] == tri[2] || tri[0] == tri[2] || !(area2 > kDegenerateRatio * longest)) {
      ++mesh.degenerate_triangles;
      continue;
    }
    mesh.triangles[kept++] = tri;
  }
  mesh.triangles.resize(kept);
  if (mesh.triangles.empty())
    throwInputError(
        path, 0,
        mesh.degenerate_triangles > 0
            ? "mesh has no usable triangles (" + std::to_string(mesh.degenerate_triangles) + " degenerate ones only)"
            : std::string("mesh has no triangles"));
}

}  // namespace

cal::SettingProblems MeshReadOptions::check() const {
  cal::SettingProblems p;
  if (millimetresPer(units) == 0.0)
    p.push_back({"units", "must be one of " + cal::joinNames(lengthUnitNames(), ", ", ", ")});
  return p;
}

Mesh readMesh(const std::string& path, const MeshReadOptions& options) {
  if (const cal::SettingProblems problems = options.check(); !problems.empty())
    throwInputError(path, 0, cal::describe(problems));
  requireRegularFile(path, "a mesh file");
  Mesh mesh;
  mesh.path = path;
  const std::string ext = lowerExtension(path);
  if (ext == ".stl")
    detail::readStl(path, mesh);
  else if (ext == ".ply")
    detail::readPlyMesh(path, mesh);
  else if (ext == ".obj")
    detail::readObjMesh(path, mesh);
  else if (ext == ".vtk")
    detail::readVtkMesh(path, mesh);
  else
    throwInputError(path, 0, "unknown mesh extension '" + ext + "' (use .stl, .ply, .obj or .vtk)");
  finish(path, mesh, millimetresPer(options.units));
  return mesh;
}

double boundingBoxExtent(const Mesh& mesh) {
  if (mesh.vertices.empty()) return 0.0;
  Eigen::Vector3d lo = mesh.vertices.front(), hi = lo;
  for (const auto& v : mesh.vertices) {
    lo = lo.cwiseMin(v);
    hi = hi.cwiseMax(v);
  }
  return (hi - lo).maxCoeff();
}

bool probablyWrongUnits(const Mesh& mesh) { return boundingBoxExtent(mesh) < 1.0; }

}  // namespace pivotal::io
