#include "pivotal/cal/names.h"

namespace pivotal::cal {

std::string joinNames(const std::vector<std::string>& names, std::string_view separator, std::string_view last) {
  std::string s;
  for (std::size_t i = 0; i < names.size(); ++i) {
    if (i > 0) s += i + 1 == names.size() ? last : separator;
    s += names[i];
  }
  return s;
}

}  // namespace pivotal::cal
