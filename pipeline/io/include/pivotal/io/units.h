#pragma once
// Units of length at the program's edge (inside, everything is in mm): one
// table of names and factors that the readers, the CLI, the config and the
// outputs all use.

#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace pivotal::io {

enum class LengthUnit { kMillimetre, kCentimetre, kMetre, kInch };

struct LengthUnitRow {
  LengthUnit value;
  const char* name;             ///< as the CLI, the config and the outputs spell it
  double millimetres_per_unit;  ///< its length in mm
};

/// Every unit pivotal reads, in the order messages list them.
inline constexpr LengthUnitRow kLengthUnits[] = {{LengthUnit::kMillimetre, "mm", 1.0},
                                                 {LengthUnit::kCentimetre, "cm", 10.0},
                                                 {LengthUnit::kMetre, "m", 1000.0},
                                                 {LengthUnit::kInch, "in", 25.4}};

const char* toString(LengthUnit unit);  ///< "mm", "cm", "m", "in"
/// Millimetres per unit (0 for a value outside the table).
double millimetresPer(LengthUnit unit);
/// The unit named exactly `name`; nullopt for any other name.
std::optional<LengthUnit> parseLengthUnit(std::string_view name);
/// The same for a unit a user typed, in any case: throws InputError naming
/// `where`, "unknown units 'furlong' (mm, cm, m or in)".
LengthUnit parseLengthUnit(const std::string& name, const std::string& where);
/// The names in table order ("mm", "cm", "m", "in").
std::vector<std::string> lengthUnitNames();

}  // namespace pivotal::io
