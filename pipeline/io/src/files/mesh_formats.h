#pragma once
// The per-format mesh readers behind readMesh (mesh_io.cpp). Each fills
// vertices (in the file's own units), triangles (indices not yet checked)
// and declared_space; mesh_io.cpp checks indices, converts units and sorts
// out degenerate triangles for all of them.

#include <cstdint>
#include <string>

#include "pivotal/io/mesh_io.h"

namespace pivotal::io::detail {

/// Our own strict STL reader (mesh_stl.cpp), ASCII and binary.
void readStl(const std::string& path, Mesh& mesh);
/// PLY and OBJ through PCL/VTK after our own checks (mesh_pcl.cpp).
void readPlyMesh(const std::string& path, Mesh& mesh);
void readObjMesh(const std::string& path, Mesh& mesh);
/// Our own strict VTK legacy POLYDATA reader (mesh_vtk.cpp): VTK's crashes.
void readVtkMesh(const std::string& path, Mesh& mesh);

/// The whole file (`size` its length); InputError when missing or empty.
std::string readWholeFile(const std::string& path, std::uintmax_t& size);

/// "LPS" or "RAS" when `text` holds Slicer's `SPACE=LPS` / `SPACE=RAS` tag.
std::string spaceTag(const std::string& text);

}  // namespace pivotal::io::detail
