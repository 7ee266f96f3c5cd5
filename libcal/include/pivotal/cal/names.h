#pragma once
// Names of enumerations as the CLI, the config and the outputs spell them:
// one table per enumeration, rows of {value, name}, read both ways. A table
// may be any range of rows with members `value` and `name` (the format table
// of io carries more per row).

#include <iterator>
#include <optional>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

namespace pivotal::cal {

template <typename E>
struct EnumName {
  E value;
  const char* name;
};

/// The name of `value` in `table`; "" when the table has no row for it.
template <typename Table, typename E>
const char* nameIn(const Table& table, E value) {
  for (const auto& row : table)
    if (row.value == value) return row.name;
  return "";
}

/// The value named `name` (exactly) in `table`; nullopt for any other name.
template <typename Table>
auto valueIn(const Table& table, std::string_view name)
    -> std::optional<std::decay_t<decltype(std::begin(table)->value)>> {
  for (const auto& row : table)
    if (name == row.name) return row.value;
  return std::nullopt;
}

/// The names in table order.
template <typename Table>
std::vector<std::string> namesIn(const Table& table) {
  std::vector<std::string> names;
  for (const auto& row : table) names.emplace_back(row.name);
  return names;
}

/// "a, b or c" (separator ", ", last " or "); "a|b|c" (both "|").
std::string joinNames(const std::vector<std::string>& names, std::string_view separator, std::string_view last);

}  // namespace pivotal::cal
