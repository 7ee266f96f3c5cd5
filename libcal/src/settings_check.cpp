#include "pivotal/cal/settings_check.h"

#include <stdexcept>

namespace pivotal::cal {

std::string SettingProblem::key() const {
  const std::size_t slash = field.rfind('/');
  return slash == std::string::npos ? field : field.substr(slash + 1);
}

std::string SettingProblem::section() const {
  const std::size_t slash = field.rfind('/');
  return slash == std::string::npos ? std::string() : field.substr(0, slash);
}

std::string SettingProblem::text() const { return (label.empty() ? key() : label) + " " + rule; }

void addNested(SettingProblems& out, const std::string& section, const SettingProblems& nested) {
  for (SettingProblem p : nested) {
    p.field = section + "/" + p.field;
    out.push_back(std::move(p));
  }
}

std::string describe(const SettingProblems& problems) {
  std::string s;
  for (const SettingProblem& p : problems) s += (s.empty() ? "" : "; ") + p.text();
  return s;
}

void requireValid(const SettingProblems& problems, const std::string& context) {
  if (problems.empty()) return;
  throw std::invalid_argument((context.empty() ? std::string() : context + ": ") + describe(problems));
}

}  // namespace pivotal::cal
