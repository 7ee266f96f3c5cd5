// The mesh-loading path (readMesh: our checks, our STL reader, PCL behind the
// checks for PLY/OBJ/VTK) on arbitrary bytes; the first byte picks the format.
#include "fuzz_util.h"
#include "pivotal/io/mesh_io.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const char* const kExtensions[] = {".stl", ".ply", ".obj", ".vtk"};
  if (size == 0) return 0;
  const std::string path = pivotal::fuzz::scratchFile(kExtensions[data[0] % 4]);
  pivotal::fuzz::writeScratch(path, data + 1, size - 1);
  try {
    const pivotal::io::Mesh mesh = pivotal::io::readMesh(path);
    if (mesh.triangles.empty()) __builtin_trap();  // documented: no triangles is an error
    const auto n = static_cast<int>(mesh.vertices.size());
    for (const auto& t : mesh.triangles)
      if (t.minCoeff() < 0 || t.maxCoeff() >= n) __builtin_trap();
    for (const auto& v : mesh.vertices)
      if (!v.allFinite()) __builtin_trap();
  } catch (const pivotal::io::InputError&) {
  }
  return 0;
}
