#include <algorithm>
#include <string_view>

#include "pivotal/io/error.h"
#include "pivotal/io/table_reader.h"
#include "text_scan.h"

namespace pivotal::io {

namespace {

constexpr const char* kTokens =
    "x y z, qw qx qy qz (q0 = qw), r11..r33, azimuth|az elevation|el roll|ro, time|t, frame, station, trigger, _|skip";

// The slot a layout token fills, or nullptr for an unused column.
int* slotOf(TableLayout& l, const std::string& token, bool& known) {
  known = true;
  if (token == "_" || token == "skip") return nullptr;
  if (token == "x") return &l.x;
  if (token == "y") return &l.y;
  if (token == "z") return &l.z;
  if (token == "qw" || token == "q0") return &l.qw;
  if (token == "qx") return &l.qx;
  if (token == "qy") return &l.qy;
  if (token == "qz") return &l.qz;
  if (token == "azimuth" || token == "az") return &l.azimuth;
  if (token == "elevation" || token == "el") return &l.elevation;
  if (token == "roll" || token == "ro") return &l.roll;
  if (token == "time" || token == "t") return &l.time;
  if (token == "frame") return &l.frame;
  if (token == "station") return &l.station;
  if (token == "trigger") return &l.trigger;
  if (token.size() == 3 && token[0] == 'r' && token[1] >= '1' && token[1] <= '3' && token[2] >= '1' && token[2] <= '3')
    return &l.r[static_cast<std::size_t>((token[1] - '1') * 3 + (token[2] - '1'))];
  known = false;
  return nullptr;
}

int countSet(std::initializer_list<int> slots) {
  return static_cast<int>(std::count_if(slots.begin(), slots.end(), [](int s) { return s >= 0; }));
}

}  // namespace

TableLayout parseTableLayout(const std::string& columns, const std::string& where) {
  const auto fail = [&](const std::string& what) {
    throwInputError(where, 0, "column layout '" + columns + "': " + what);
  };
  TableLayout l;
  std::string_view rest = columns;
  for (;;) {
    const std::size_t comma = rest.find(',');
    const std::string token = detail::toLower(detail::trim(rest.substr(0, comma)));
    rest = comma == std::string_view::npos ? std::string_view() : rest.substr(comma + 1);
    if (token.empty()) fail("empty column name (tokens: " + std::string(kTokens) + ")");
    bool known = false;
    int* slot = slotOf(l, token, known);
    if (!known) fail("unknown column '" + token + "' (tokens: " + kTokens + ")");
    if (slot != nullptr && *slot >= 0) fail("column '" + token + "' given twice");
    if (slot != nullptr) *slot = l.columns;
    if (++l.columns > 64) fail("more than 64 columns");
    if (comma == std::string_view::npos) break;
  }
  if (countSet({l.x, l.y, l.z}) != 3) fail("needs all of x,y,z");
  const int q = countSet({l.qw, l.qx, l.qy, l.qz});
  const int r = countSet({l.r[0], l.r[1], l.r[2], l.r[3], l.r[4], l.r[5], l.r[6], l.r[7], l.r[8]});
  const int e = countSet({l.azimuth, l.elevation, l.roll});
  if ((q != 0 && q != 4) || (r != 0 && r != 9) || (e != 0 && e != 3))
    fail(
        "incomplete rotation: a quaternion needs qw,qx,qy,qz, a matrix r11..r33, Euler angles "
        "azimuth,elevation,roll");
  if ((q != 0) + (r != 0) + (e != 0) != 1)
    fail(
        "give the rotation exactly one way: quaternion (qw,qx,qy,qz), matrix (r11..r33) or Euler angles "
        "(azimuth,elevation,roll)");
  l.rotation = q != 0   ? TableLayout::Rotation::kQuaternion
               : r != 0 ? TableLayout::Rotation::kMatrix
                        : TableLayout::Rotation::kEuler;
  // FORMATS.md: a Polhemus layout defaults to inches, every other to mm.
  l.default_units = e != 0 ? LengthUnit::kInch : LengthUnit::kMillimetre;
  return l;
}

}  // namespace pivotal::io
