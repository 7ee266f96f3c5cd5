#pragma once
// Reading generic pose tables: one pose per line, columns declared by the user
// (FORMATS.md, "Generic tables").

#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "pivotal/io/frame_source.h"
#include "pivotal/io/units.h"

namespace pivotal::io {

/// A parsed `--columns` layout: the column index of each quantity, -1 when the
/// layout does not have it.
struct TableLayout {
  enum class Rotation { kQuaternion, kMatrix, kEuler };

  int columns = 0;             ///< numbers per line
  int x = -1, y = -1, z = -1;  ///< position
  int qw = -1, qx = -1, qy = -1, qz = -1;
  std::array<int, 9> r{-1, -1, -1, -1, -1, -1, -1, -1, -1};  ///< r11 r12 r13 r21 ... r33
  int azimuth = -1, elevation = -1, roll = -1;               ///< [deg], Polhemus R = Rz(az)·Ry(el)·Rx(roll)
  int time = -1;                                             ///< [s]
  int frame = -1;
  int station = -1;
  int trigger = -1;  ///< a switch or pedal column (≠ 0: pressed)
  Rotation rotation = Rotation::kQuaternion;
  /// The unit positions are in when the user names none: inches for a
  /// Polhemus (Euler) layout, millimetres otherwise (FORMATS.md).
  LengthUnit default_units = LengthUnit::kMillimetre;
};

/// Parses a comma-separated layout such as "x,y,z,qx,qy,qz,qw". Tokens: x y z,
/// qw qx qy qz (any order; q0 = qw), r11..r33, azimuth|az elevation|el roll|ro,
/// time|t, frame, station, trigger, and _ or skip for an unused column. Throws
/// InputError, naming `where`, when the layout cannot give one pose per line.
TableLayout parseTableLayout(const std::string& columns, const std::string& where);

struct TableOptions {
  std::string columns;              ///< the layout, see parseTableLayout
  std::optional<LengthUnit> units;  ///< nullopt: the layout's default
  std::string tool_name = "Tool";   ///< the tool is `<tool_name>ToTracker`
};

/// Streams a table whose lines are whitespace- or comma-separated numbers;
/// blank lines and `#` comments are skipped. Without a time column, a frame's
/// time is its frame column or else its index, in seconds (describe() says
/// so). With a station column holding more than one station, each station is
/// a tool `Station<N>ToTracker`, and consecutive lines of distinct stations
/// form one frame.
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
