#pragma once
// The row grammar of NDI Track CSV exports (FORMATS.md): the header's tool
// group layout, and one row taken apart into its tool groups.

#include <array>
#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "pivotal/cal/pose.h"

namespace pivotal::io::detail {

/// Column offsets within one tool group, counted from its port label (0);
/// -1 when the export does not have the column.
struct NdiGroupLayout {
  int frame = -1, time = -1, state = -1;
  int q0 = -1, qx = -1, qy = -1, qz = -1;
  int tx = -1, ty = -1, tz = -1;
  int markers = -1;  ///< the marker count; State,Tx,Ty,Tz per marker follow
  int fixed = 0;     ///< fields of a group before its marker fields
};

/// A row's parse error; `column` is 1-based (0: the row as a whole).
struct NdiRowError : std::runtime_error {
  explicit NdiRowError(const std::string& what) : std::runtime_error(what) {}
};

/// Reads the header line `Tools,Port ...,Frame,[Time [sec],]Face,State,Q0,...`.
/// Throws NdiRowError saying what is wrong.
NdiGroupLayout parseNdiHeader(std::string_view line);

/// One tool group of a row.
struct NdiGroup {
  std::string_view label;  ///< `Port 0x01: JJH Probe  s/n:3E4C880C`, trimmed
  bool has_time = false;
  double time_s = 0.0;
  bool has_frame = false;
  double frame_number = 0.0;
  PoseStatus status = PoseStatus::kInvalid;
  Pose tracker_from_tool = Pose::Identity();  ///< meaningful when status is kOk
};

/// Splits a data row into its groups (views into `line`), reusing `groups`.
/// Throws NdiRowError for a row that does not follow the layout.
void parseNdiRow(std::string_view line, const NdiGroupLayout& layout, std::vector<NdiGroup>& groups);

/// The parts of a port label: `Port 0x01: JJH Probe  s/n:3E4C880C` gives
/// port "0x01", name "JJH Probe", serial "3E4C880C"; `Port 1` gives port "1".
struct NdiPortLabel {
  std::string port, name, serial;
};
NdiPortLabel splitPortLabel(std::string_view label);

}  // namespace pivotal::io::detail
