#include "config_fields.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "pivotal/io/json_util.h"

namespace pivotal::pipeline {

std::size_t editDistance(const std::string& a, const std::string& b) {
  std::vector<std::size_t> row(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t diag = row[0];
    row[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diag + (a[i - 1] == b[j - 1] ? 0u : 1u)});
      diag = up;
    }
  }
  return row[b.size()];
}

std::string closestMatch(const std::string& word, const std::vector<std::string>& candidates) {
  std::string best;
  std::size_t best_d = std::numeric_limits<std::size_t>::max();
  for (const auto& c : candidates) {
    const std::size_t d = editDistance(word, c);
    if (d < best_d) {
      best_d = d;
      best = c;
    }
  }
  // A long key with a wrong unit suffix (`_cm` for `_mm`) is 2 edits away; a
  // short word that shares nothing with any key has no suggestion.
  if (best.empty() || best_d > 3 || 2 * best_d > std::max(word.size(), best.size())) return {};
  return best;
}

std::string ConfigIssue::text() const {
  std::string s = file;
  if (!pointer.empty()) s += (s.empty() ? "" : ": ") + pointer;
  return s + (s.empty() ? "" : ": ") + message;
}

namespace {
std::string joinIssues(const std::vector<ConfigIssue>& issues) {
  if (issues.empty()) return "invalid config";
  std::string s = issues.front().text();
  if (issues.size() > 1) s += " (and " + std::to_string(issues.size() - 1) + " more)";
  return s;
}
}  // namespace

ConfigError::ConfigError(std::vector<ConfigIssue> issues)
    : io::InputError(joinIssues(issues)), issues_(std::move(issues)) {}

namespace config {

std::string childPointer(const std::string& pointer, const std::string& key) {
  std::string k;
  for (char c : key) {
    if (c == '~')
      k += "~0";
    else if (c == '/')
      k += "~1";
    else
      k += c;
  }
  return pointer + "/" + k;
}

std::string childPointer(const std::string& pointer, std::size_t index) {
  return pointer + "/" + std::to_string(index);
}

std::string describeValue(const json& v) {
  if (v.is_string()) return "string " + io::dumpJson(v);
  if (v.is_boolean()) return std::string("boolean ") + (v.get<bool>() ? "true" : "false");
  if (v.is_number()) return "number " + io::dumpJson(v);
  if (v.is_null()) return "null";
  if (v.is_array()) return "an array";
  return "an object";
}

Reader::Reader(const json& object, std::string pointer, Issues& issues)
    : pointer_(std::move(pointer)), issues_(issues) {
  if (object.is_object())
    object_ = &object;
  else
    issues_.add(pointer_.empty() ? "/" : pointer_, "expected an object, got " + describeValue(object));
}

const json* Reader::child(const std::string& key) {
  known_.insert(key);
  if (object_ == nullptr) return nullptr;
  const auto it = object_->find(key);
  return it == object_->end() ? nullptr : &*it;
}

void Reader::num(const char* key, double& out, const char* unit) {
  const json* v = child(key);
  if (v == nullptr) return;
  if (v->is_number()) {
    out = v->get<double>();
    return;
  }
  const std::string u = unit[0] != '\0' ? std::string(" in ") + unit + " (the unit is part of the key's name)" : "";
  issues_.add(at(key), "expected a number" + u + ", got " + describeValue(*v));
}

void Reader::optionalNum(const char* key, double& out, const char* unit) {
  const json* v = child(key);
  if (v != nullptr && v->is_null()) {
    out = std::nan("");
    return;
  }
  if (v != nullptr) num(key, out, unit);
}

namespace {
// An integer that fits an int.
bool intValue(const json& v, int& out) {
  if (!v.is_number_integer() || v.get<long long>() < std::numeric_limits<int>::min() ||
      v.get<long long>() > std::numeric_limits<int>::max())
    return false;
  out = v.get<int>();
  return true;
}
}  // namespace

void Reader::integer(const char* key, int& out) {
  const json* v = child(key);
  if (v != nullptr && !intValue(*v, out)) issues_.add(at(key), "expected an integer, got " + describeValue(*v));
}

void Reader::integers(const char* key, std::vector<int>& out) {
  const json* v = child(key);
  if (v == nullptr) return;
  if (!v->is_array()) {
    issues_.add(at(key), "expected an array of integers, got " + describeValue(*v));
    return;
  }
  std::vector<int> r;
  for (std::size_t i = 0; i < v->size(); ++i) {
    int n = 0;
    if (!intValue((*v)[i], n)) {
      issues_.add(childPointer(at(key), i), "expected an integer, got " + describeValue((*v)[i]));
      return;
    }
    r.push_back(n);
  }
  out = r;
}

void Reader::unsignedInteger(const char* key, std::uint64_t& out) {
  const json* v = child(key);
  if (v == nullptr) return;
  if (v->is_number_unsigned() || (v->is_number_integer() && v->get<long long>() >= 0)) {
    out = v->get<std::uint64_t>();
    return;
  }
  issues_.add(at(key), "expected a non-negative integer, got " + describeValue(*v));
}

void Reader::flag(const char* key, bool& out) {
  const json* v = child(key);
  if (v == nullptr) return;
  if (v->is_boolean()) {
    out = v->get<bool>();
    return;
  }
  issues_.add(at(key), "expected true or false, got " + describeValue(*v));
}

const std::string* Reader::stringAt(const char* key) {
  const json* v = child(key);
  if (v == nullptr) return nullptr;
  if (v->is_string()) return &v->get_ref<const std::string&>();
  issues_.add(at(key), "expected a string, got " + describeValue(*v));
  return nullptr;
}

void Reader::text(const char* key, std::string& out) {
  if (const std::string* s = stringAt(key)) out = *s;
}

void Reader::texts(const char* key, std::vector<std::string>& out) {
  const json* v = child(key);
  if (v == nullptr) return;
  if (!v->is_array()) {
    issues_.add(at(key), "expected an array of strings, got " + describeValue(*v));
    return;
  }
  std::vector<std::string> r;
  for (std::size_t i = 0; i < v->size(); ++i) {
    if (!(*v)[i].is_string()) {
      issues_.add(childPointer(at(key), i), "expected a string, got " + describeValue((*v)[i]));
      return;
    }
    r.push_back((*v)[i].get<std::string>());
  }
  out = r;
}

void Reader::sourceFormat(const char* key, io::SourceFormat& out) {
  const std::string* name = stringAt(key);
  if (name == nullptr) return;
  if (const auto format = io::findSourceFormat(*name))
    out = *format;
  else
    issues_.add(at(key),
                "expected one of " + cal::joinNames(io::sourceFormatNames(), ", ", ", ") + ", got \"" + *name + "\"");
}

void Reader::lengthUnit(const char* key, std::optional<io::LengthUnit>& out) { unit(key, out, true); }

void Reader::lengthUnit(const char* key, io::LengthUnit& out) {
  std::optional<io::LengthUnit> given = out;
  unit(key, given, false);
  if (given) out = *given;
}

void Reader::unit(const char* key, std::optional<io::LengthUnit>& out, bool empty_means_none) {
  const std::string* name = stringAt(key);
  if (name == nullptr) return;
  if (name->empty() && empty_means_none)
    out = std::nullopt;
  else if (const auto parsed = io::parseLengthUnit(std::string_view(*name)))
    out = *parsed;
  else
    issues_.add(at(key), "expected a unit of length: " + cal::joinNames(io::lengthUnitNames(), ", ", " or ") +
                             ", got \"" + *name + "\"");
}

void Reader::ranges(const char* key, std::vector<std::pair<double, double>>& out, const char* unit) {
  const json* v = child(key);
  if (v == nullptr) return;
  if (!v->is_array()) {
    issues_.add(at(key), std::string("expected an array of [from, to] pairs (") + unit + "), got " + describeValue(*v));
    return;
  }
  std::vector<std::pair<double, double>> r;
  for (std::size_t i = 0; i < v->size(); ++i) {
    const json& e = (*v)[i];
    if (!e.is_array() || e.size() != 2 || !e[0].is_number() || !e[1].is_number()) {
      issues_.add(childPointer(at(key), i), std::string("expected [from, to], two numbers (") + unit + "), got " +
                                                (e.is_array() ? io::dumpJson(e) : describeValue(e)));
      return;
    }
    r.emplace_back(e[0].get<double>(), e[1].get<double>());
  }
  out = r;
}

void Reader::finish() {
  if (object_ == nullptr) return;
  const std::vector<std::string> keys(known_.begin(), known_.end());
  for (auto it = object_->begin(); it != object_->end(); ++it) {
    if (known_.count(it.key()) != 0) continue;
    const std::string near = closestMatch(it.key(), keys);
    issues_.add(at(it.key()), "unknown key" + (near.empty() ? std::string() : "; did you mean '" + near + "'?"));
  }
}

}  // namespace config
}  // namespace pivotal::pipeline
