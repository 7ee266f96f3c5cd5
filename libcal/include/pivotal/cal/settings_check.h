#pragma once
// Checking settings, the same way for every settings struct: its check()
// lists every problem it finds, each naming its field (the setting's key in
// the `pivotal run` config), and requireValid() turns the list into one
// error. The config reader turns each problem into an issue at its section's
// JSON pointer; the CLI turns the list into a usage error naming the options.

#include <string>
#include <utility>
#include <vector>

namespace pivotal::cal {

/// One setting out of range.
struct SettingProblem {
  SettingProblem(std::string field_key, std::string must, std::string in_words = {})
      : field(std::move(field_key)), rule(std::move(must)), label(std::move(in_words)) {}

  /// The setting's config key (its field's name), e.g. "dwell_tolerance_mm"; a
  /// field of a nested struct carries the struct's key first: "surface/trim_fraction".
  std::string field;
  std::string rule;  ///< what it must be: "must be > 0 mm"
  /// The setting in words where the message says it so ("dwell tolerance");
  /// empty: the message names the key.
  std::string label;

  [[nodiscard]] std::string key() const;      ///< the field's last part: "trim_fraction"
  [[nodiscard]] std::string section() const;  ///< the part before it: "surface" ("" for the struct's own fields)
  /// "dwell tolerance must be > 0 mm", "trim_fraction must be in [0, 0.9)".
  [[nodiscard]] std::string text() const;
};

using SettingProblems = std::vector<SettingProblem>;

/// Appends the problems of a nested struct, its fields under `section`.
void addNested(SettingProblems& out, const std::string& section, const SettingProblems& nested);

/// Every problem's text, joined by "; ".
std::string describe(const SettingProblems& problems);

/// Returns when there is no problem; else throws std::invalid_argument
/// listing all of them: "CONTEXT: a; b" ("a; b" without a context).
void requireValid(const SettingProblems& problems, const std::string& context = {});

}  // namespace pivotal::cal
