#include "pivotal/io/units.h"

#include "pivotal/cal/names.h"
#include "pivotal/io/error.h"
#include "text_scan.h"

namespace pivotal::io {

const char* toString(LengthUnit unit) { return cal::nameIn(kLengthUnits, unit); }

double millimetresPer(LengthUnit unit) {
  for (const LengthUnitRow& row : kLengthUnits)
    if (row.value == unit) return row.millimetres_per_unit;
  return 0.0;
}

std::optional<LengthUnit> parseLengthUnit(std::string_view name) { return cal::valueIn(kLengthUnits, name); }

LengthUnit parseLengthUnit(const std::string& name, const std::string& where) {
  if (const auto unit = parseLengthUnit(detail::toLower(name))) return *unit;
  throwInputError(where, 0, "unknown units '" + name + "' (" + cal::joinNames(lengthUnitNames(), ", ", " or ") + ")");
}

std::vector<std::string> lengthUnitNames() { return cal::namesIn(kLengthUnits); }

}  // namespace pivotal::io
