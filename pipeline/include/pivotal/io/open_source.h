#pragma once
// Opening a recording by format name or by looking at it.

#include <memory>
#include <string>

#include "pivotal/io/frame_source.h"

namespace pivotal::io {

/// What the user said about a source on the command line or in a config.
struct SourceSpec {
  std::string path;                 ///< file or folder
  std::string format = "auto";      ///< auto | plus | table | matrix
  std::string columns;              ///< table layout, e.g. "x,y,z,qx,qy,qz,qw" (table only)
  std::string units;                ///< mm | cm | m | in; empty: the layout's default (mm)
  std::string tool_name = "Tool";   ///< name given to the single tool of a table or matrix source
};

/// Opens the source. `picked`, when given, receives a one-line note of what
/// `auto` chose and why ("PLUS sequence metafile (extension .mha)").
/// Throws InputError when the path is missing or the format cannot be told.
std::unique_ptr<FrameSource> openSource(const SourceSpec& spec, std::string* picked = nullptr);

}  // namespace pivotal::io
