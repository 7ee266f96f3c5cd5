#pragma once
// Checks of PCD and PLY headers before any PCL reader sees the file. PCL 1.13's
// readers are not safe on hostile input (PCDReader::read segfaults on an empty
// file; both readers size their buffers from the header's counts; PLYReader is
// known to abort on some malformed list properties), so
// every count in the header is checked against the file's size here, and the
// field lists against what the formats allow.

#include <cstdint>
#include <string>
#include <vector>

namespace pivotal::io::detail {

struct PlyProperty {
  std::string name;
  std::string type;        ///< scalar type, or the item type of a list
  std::string list_count;  ///< count type of a list; empty for a scalar
};

struct PlyElement {
  std::string name;
  std::uint64_t count = 0;
  std::vector<PlyProperty> properties;
};

/// What a checked header says.
struct CloudHeader {
  std::uint64_t points = 0;           ///< vertices (PLY) or POINTS (PCD)
  std::vector<std::string> comments;  ///< PCD `#` lines / PLY `comment` lines, without the marker
  std::vector<std::string> fields;    ///< PCD FIELDS / PLY vertex properties
  std::vector<PlyElement> elements;   ///< PLY only
  std::string format;                 ///< PCD DATA kind or PLY format
};

/// Throws InputError naming the path for an empty, truncated or malformed
/// file, or a header whose counts the file's size cannot hold. Requires x, y, z.
/// `open_as`, when given, is what is opened (a pinned /proc/self/fd path of
/// `path`, see readCloud); messages name `path`.
CloudHeader checkPcdFile(const std::string& path, const std::string& open_as = {});
/// As above for PLY: requires a vertex element with scalar x, y, z first
/// (clouds and meshes both need it); list properties only outside it.
CloudHeader checkPlyFile(const std::string& path, const std::string& open_as = {});

/// The `pivotal {json}` comment pivotal writes into its clouds, or "".
std::string pivotalComment(const CloudHeader& header);

/// Size of a PLY scalar type in bytes, 0 when the name is not a PLY type.
std::size_t plyTypeSize(const std::string& type);

}  // namespace pivotal::io::detail
