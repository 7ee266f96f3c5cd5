#pragma once
// Reading generic pose tables: one row per line, columns declared by the user
// or read from the table's own header row (docs/formats.md, "Pose tables").

#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "pivotal/io/frame_source.h"
#include "pivotal/io/units.h"

namespace pivotal::io {

/// The columns of one tool's pose in a table row: the column index of each
/// quantity, -1 when the layout does not have it.
struct TablePoseColumns {
  enum class Rotation { kQuaternion, kMatrix, kEuler };

  std::string group;           ///< the group's name in the layout ("" for unprefixed tokens)
  int x = -1, y = -1, z = -1;  ///< position
  int qw = -1, qx = -1, qy = -1, qz = -1;
  std::array<int, 9> r{-1, -1, -1, -1, -1, -1, -1, -1, -1};  ///< r11 r12 r13 r21 ... r33
  int azimuth = -1, elevation = -1, roll = -1;               ///< [deg], Polhemus R = Rz(az)·Ry(el)·Rx(roll)
  Rotation rotation = Rotation::kQuaternion;

  /// Every column of the pose (position, then rotation), for the "not seen" rules.
  [[nodiscard]] std::vector<int> fields() const;
};

/// A parsed `--columns` layout.
struct TableLayout {
  int columns = 0;                                            ///< fields per line
  std::vector<TablePoseColumns> poses;                        ///< one per tool group, in order of first appearance
  int time = -1;                                              ///< [s], or clock text HH:MM:SS[.fff] / ISO-8601
  int hour = -1, minute = -1, second = -1, ms = -1, us = -1;  ///< clock parts, summed
  int frame = -1;
  int station = -1;
  int trigger = -1;                 ///< a switch or pedal column (≠ 0: pressed)
  std::vector<std::string> tokens;  ///< each column's token as declared ("" for _/skip), groups stripped
  std::vector<std::string> groups;  ///< each column's group name ("" for none)
  /// The unit positions are in when the user names none: inches for a
  /// Polhemus (Euler) layout, millimetres otherwise (FORMATS.md).
  LengthUnit default_units = LengthUnit::kMillimetre;

  [[nodiscard]] bool hasClockParts() const { return hour >= 0 || minute >= 0 || second >= 0 || ms >= 0 || us >= 0; }
  [[nodiscard]] bool timed() const { return time >= 0 || hasClockParts(); }
};

/// Parses a comma-separated layout such as "x,y,z,qx,qy,qz,qw". Tokens: x y z,
/// qw qx qy qz (any order; q0 = qw), r11..r33, azimuth|az elevation|el roll|ro,
/// time|t (seconds, or a clock HH:MM:SS.fff or ISO-8601 text), hour minute
/// second ms us (clock parts), frame, station, trigger, and _ or skip for an
/// unused column. A pose token may carry a group, `Stylus:x`: each group is
/// one tool. Throws InputError, naming `where`, when the layout cannot give
/// one pose per group and line (at `line` of it, when the layout came from a
/// header row).
TableLayout parseTableLayout(const std::string& columns, const std::string& where, std::int64_t line = 0);

/// The layout token a header name stands for (case and punctuation ignored:
/// "Sample:" is frame, "Minutes" minute, "qoa" with group key "a" is qw of
/// group a), or "" when it names nothing pivotal knows. `groups` maps the
/// key a header name ends or starts with to a group name (`--tools`).
std::string tokenOfHeaderName(const std::string& name, const std::vector<std::pair<std::string, std::string>>& groups);

struct TableOptions {
  TableOptions() = default;
  explicit TableOptions(std::string layout, std::optional<LengthUnit> unit = std::nullopt, std::string tool = "Tool")
      : columns(std::move(layout)), units(unit), tool_name(std::move(tool)) {}

  std::string columns;              ///< the layout, see parseTableLayout; empty: from the header row (needs tools)
  std::optional<LengthUnit> units;  ///< nullopt: the layout's default
  std::string tool_name = "Tool";   ///< the tool of unprefixed pose tokens is `<tool_name>ToTracker`
  /// `a=Stylus,d=Reference`: a group key (a layout prefix, or the suffix of the
  /// header's names when `columns` is empty) and the tool it is.
  std::string tools;
  std::int64_t skip_lines = 0;    ///< lines skipped before anything else is looked at
  std::optional<double> rate_hz;  ///< without a time column: time = frame (or index) / rate
  /// A number (or nan) that marks a tool "not seen" when all of its position
  /// fields hold it; all-zero groups and empty fields are "not seen" always.
  std::string missing;
};

/// Streams a table whose lines are whitespace- or comma-separated fields;
/// blank lines and `#` comments are skipped, and so are the lines before a
/// header row whose names match the layout (a preamble), with a note in
/// describe(). Without a time column, a frame's time is its frame column or
/// else its index, divided by the rate when given, else in seconds (a
/// warning says so). With a station column holding more than one station,
/// each station is a tool `Station<N>ToTracker`, and consecutive lines of
/// distinct stations form one frame. With tool groups, each group is a tool.
class TableReader final : public FrameSource {
 public:
  TableReader(const std::string& path, const TableOptions& options);
  ~TableReader() override;

  [[nodiscard]] const std::vector<std::string>& tools() const override;
  bool next(Frame& frame) override;
  [[nodiscard]] std::vector<std::string> warnings() const override;
  [[nodiscard]] std::string describe() const override;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace pivotal::io
