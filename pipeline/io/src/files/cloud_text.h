#pragma once
// The parts of cloud writing that need no PCL: the metadata line and the
// PLY files pivotal writes itself (see cloud_text.cpp for why).

#include <string>
#include <vector>

#include "pivotal/io/cloud_io.h"

namespace pivotal::io::detail {

/// One line of JSON: frame, tip_radius_mm, tool, source.
std::string metadataJson(const CloudMetadata& meta);

/// A whole PLY file: ASCII (17 significant digits for doubles), or binary
/// with no points (header only).
std::string plyOfOurOwn(const std::vector<CloudPoint>& points, const CloudMetadata& meta, bool ascii);
/// The first finite timestamp of the points (0 when none): the origin of a
/// PLY's scalar_time_from_first_s.
double firstTime(const std::vector<CloudPoint>& points);

}  // namespace pivotal::io::detail
