#pragma once
// The per-format mesh readers behind readMesh (mesh_io.cpp). Each fills
// vertices (in the file's own units), triangles (indices not yet checked)
// and declared_space; mesh_io.cpp checks indices, converts units and sorts
// out degenerate triangles for all of them.

#include <string>

#include "pivotal/io/mesh_io.h"

namespace pivotal::io::detail {

/// Our own strict STL reader (mesh_stl.cpp), ASCII and binary.
void readStl(const std::string& path, Mesh& mesh);
/// PLY, OBJ and VTK legacy through PCL/VTK after our own checks (mesh_pcl.cpp).
void readPlyMesh(const std::string& path, Mesh& mesh);
void readObjMesh(const std::string& path, Mesh& mesh);
void readVtkMesh(const std::string& path, Mesh& mesh);

/// "LPS" or "RAS" when `text` holds Slicer's `SPACE=LPS` / `SPACE=RAS` tag.
std::string spaceTag(const std::string& text);

}  // namespace pivotal::io::detail
