#pragma once
// Reference meshes: STL (ASCII and binary), PLY, OBJ and VTK legacy, with
// case-insensitive extensions, their declared coordinate space and units.

#include <Eigen/Core>
#include <cstddef>
#include <string>
#include <vector>

#include "pivotal/cal/settings_check.h"
#include "pivotal/io/units.h"

namespace pivotal::io {

struct Mesh {
  std::vector<Eigen::Vector3d> vertices;   ///< [mm] after unit conversion
  std::vector<Eigen::Vector3i> triangles;  ///< indices into vertices
  /// "LPS" or "RAS" when the file declares it (3D Slicer writes `SPACE=` in the
  /// header comment since 4.11), else empty.
  std::string declared_space;
  std::string path;
  /// Zero-area triangles (repeated or collinear vertices) found in the file:
  /// counted and left out of `triangles`, never crashed on.
  std::size_t degenerate_triangles = 0;
};

struct MeshReadOptions {
  LengthUnit units = LengthUnit::kMillimetre;  ///< the unit the file's numbers are in

  [[nodiscard]] cal::SettingProblems check() const;  ///< every setting out of range (empty when usable)
};

/// Largest extent of the axis-aligned bounding box [mm] (0 for no vertices).
double boundingBoxExtent(const Mesh& mesh);

/// True when the mesh is less than 1 mm across: almost certainly a model in
/// metres read as millimetres. The caller warns (and suggests --units m).
bool probablyWrongUnits(const Mesh& mesh);

/// Writes a binary STL (84 + 50 n bytes) atomically, in mm; `header_note`
/// goes into the 80-byte header (e.g. "SPACE=LPS"). Throws InputError.
void writeMeshStl(const std::string& path, const Mesh& mesh, const std::string& header_note = "");

/// Reads a mesh; throws InputError naming the file (and line where there is
/// one) for unreadable, empty (no triangles) or hostile input. Never trusts a
/// header count beyond what the file size can hold.
Mesh readMesh(const std::string& path, const MeshReadOptions& options = {});

}  // namespace pivotal::io
