#pragma once
// The line grammar of PLUS sequence metafiles (FORMATS.md): `Key = Value`
// header lines and `Seq_FrameNNNN_<Field> = Value` frame fields, and what a
// frame field means.

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

#include "text_scan.h"

namespace pivotal::io::detail {

inline constexpr std::string_view kFramePrefix = "Seq_Frame";

inline bool startsWith(std::string_view s, std::string_view prefix) {
  return s.size() >= prefix.size() && s.compare(0, prefix.size(), prefix) == 0;
}
inline bool endsWith(std::string_view s, std::string_view suffix) {
  return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

/// A `Key = Value` line split in two (both trimmed); false without '='.
inline bool splitKeyValue(std::string_view line, std::string_view& key, std::string_view& value) {
  const std::size_t eq = line.find('=');
  if (eq == std::string_view::npos) return false;
  key = trim(line.substr(0, eq));
  value = trim(line.substr(eq + 1));
  return true;
}

/// A frame field line taken apart.
struct FrameFieldLine {
  std::int64_t number = 0;  ///< NNNN
  std::string_view name;    ///< <Field>
  std::string_view value;   ///< right of '=', trimmed
};

enum class SplitResult { kNotFrameField, kOk, kMalformed };

/// Splits `Seq_FrameNNNN_<Field> = Value`. Lines not starting with the prefix
/// are kNotFrameField; a prefix followed by anything else is kMalformed. This
/// runs once per line of a recording, hence the hand-written scan.
/// The `NNNN_` after the prefix at `p`: the position after the '_', or
/// nullptr when there is none.
inline const char* frameNumberOf(const char* p, const char* end, std::int64_t& number) {
  number = 0;
  const char* digits = p;
  while (p < end && *p >= '0' && *p <= '9' && p - digits < 18) number = number * 10 + (*p++ - '0');
  if (p == digits || p == end || *p != '_') return nullptr;
  return p + 1;
}

inline SplitResult splitFrameField(std::string_view line, FrameFieldLine& out) {
  if (!startsWith(line, kFramePrefix)) return SplitResult::kNotFrameField;
  const char* const end = line.data() + line.size();
  std::int64_t number = 0;
  const char* p = frameNumberOf(line.data() + kFramePrefix.size(), end, number);
  if (p == nullptr) return SplitResult::kMalformed;
  const char* name = p;
  while (p < end && *p != '=' && !isBlank(*p)) ++p;
  const char* name_end = p;
  while (p < end && isBlank(*p)) ++p;
  if (name_end == name || p == end || *p != '=') return SplitResult::kMalformed;
  ++p;
  while (p < end && isBlank(*p)) ++p;
  out.number = number;
  out.name = std::string_view(name, static_cast<std::size_t>(name_end - name));
  out.value = std::string_view(p, static_cast<std::size_t>(end - p));
  return SplitResult::kOk;
}

/// splitFrameField of the line `KEY = VALUE` (a .seq.nrrd `KEY:=VALUE`
/// field, both sides trimmed, KEY starting with the prefix) without writing
/// that line: when KEY holds neither '=' nor a blank, its name is the rest of
/// KEY and its value VALUE; else the line is written into `scratch` (which
/// `out` then points into) and split.
inline SplitResult splitFrameField(std::string_view key, std::string_view value, FrameFieldLine& out,
                                   std::string& scratch) {
  const char* const end = key.data() + key.size();
  std::int64_t number = 0;
  const char* p = startsWith(key, kFramePrefix) ? frameNumberOf(key.data() + kFramePrefix.size(), end, number) : end;
  if (p != nullptr && p < end) {
    const char* name = p;
    while (p < end && *p != '=' && !isBlank(*p)) ++p;
    if (p == end) {
      out.number = number;
      out.name = std::string_view(name, static_cast<std::size_t>(end - name));
      out.value = value;
      return SplitResult::kOk;
    }
  }
  scratch.assign(key);
  scratch += " = ";
  scratch += value;
  return splitFrameField(scratch, out);
}

/// What a frame field carries, decided from frame 0.
enum class FieldKind : std::uint8_t { kTransform, kStatus, kTimestamp, kIgnored };

struct FieldSpec {
  std::string name;  ///< the field name as in the file
  FieldKind kind = FieldKind::kIgnored;
  std::size_t tool = 0;  ///< index into the tool list (transform and status)
};

}  // namespace pivotal::io::detail
