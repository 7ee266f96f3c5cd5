#include "plus_frames.h"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "pivotal/io/error.h"
#include "text_scan.h"

namespace pivotal::io::detail {

namespace {

constexpr std::size_t kMaxLine = LineReader::kDefaultMaxLine;

/// Checks an OK pose. The 4x4 must be rigid: its last row 0 0 0 1 (which
/// sanitizePose would silently overwrite) and its rotation orthonormal.
PoseStatus checkPose(Pose& pose) {
  const auto row = pose.matrix().row(3);
  if (!row.allFinite()) return PoseStatus::kNonFinite;
  if (std::abs(row(0)) + std::abs(row(1)) + std::abs(row(2)) + std::abs(row(3) - 1.0) > 1e-6)
    return PoseStatus::kNotOrthonormal;
  return sanitizePose(pose);
}

}  // namespace

std::vector<FieldSpec> classifyFields(const std::vector<HeldField>& held, std::vector<std::string>& tools) {
  const auto toolIndex = [&tools](std::string_view name) {
    const auto it = std::find(tools.begin(), tools.end(), name);
    if (it != tools.end()) return static_cast<std::size_t>(it - tools.begin());
    tools.emplace_back(name);
    return tools.size() - 1;
  };
  std::vector<FieldSpec> fields;
  std::vector<std::size_t> old_status;  // `XStatus` fields, resolved once all tools are known
  for (const HeldField& h : held) {
    const std::string_view name = h.name;
    FieldSpec f{h.name, FieldKind::kIgnored, 0};
    double v[16];
    if (detail::endsWith(name, "TransformStatus")) {
      f = {h.name, FieldKind::kStatus, toolIndex(name.substr(0, name.size() - 15))};
    } else if (detail::endsWith(name, "Transform")) {
      f = {h.name, FieldKind::kTransform, toolIndex(name.substr(0, name.size() - 9))};
    } else if (name == "Timestamp") {
      f.kind = FieldKind::kTimestamp;
    } else if (name == "FrameNumber" || name == "UnfilteredTimestamp" || name == "ImageStatus") {
      // Known per-frame fields pivotal has no use for.
    } else if (const auto n = detail::parseNumbers(h.value, v, 16, false); n.bad.empty() && n.count == 16) {
      f = {h.name, FieldKind::kTransform, toolIndex(name)};
    } else if (detail::endsWith(name, "Status")) {
      old_status.push_back(fields.size());
    }
    fields.push_back(std::move(f));
  }
  for (const std::size_t i : old_status) {
    const std::string_view base = std::string_view(fields[i].name).substr(0, fields[i].name.size() - 6);
    const auto it = std::find(tools.begin(), tools.end(), base);
    if (it != tools.end())
      fields[i] = {fields[i].name, FieldKind::kStatus, static_cast<std::size_t>(it - tools.begin())};
  }
  return fields;
}

void PlusFrameAssembler::startFrame(std::int64_t number, std::int64_t line_no) {
  number_ = number;
  frame_.line = line_no;
  frame_.tools.resize(tools_);  // every pose is overwritten or reset in finish()
  cursor_ = fields_seen_ = 0;
  have_time_ = false;
  seen_.assign(fields_->size(), 0);
  have_pose_.assign(tools_, 0);
  source_ok_.assign(tools_, 1);  // a missing status field means OK
}

std::size_t PlusFrameAssembler::findField(std::string_view name) const {
  // Fields repeat in frame 0's order, so the expected one is tried first.
  const std::vector<FieldSpec>& fields = *fields_;
  if (cursor_ < fields.size() && fields[cursor_].name.size() == name.size() &&
      std::memcmp(fields[cursor_].name.data(), name.data(), name.size()) == 0)
    return cursor_;
  for (std::size_t i = 0; i < fields.size(); ++i)
    if (fields[i].name == name) return i;
  return fields.size();
}

void PlusFrameAssembler::field(const FrameFieldLine& f, std::int64_t line_no) {
  const std::size_t i = findField(f.name);
  if (i == fields_->size()) {
    for (const UnknownField& u : unknown_)
      if (u.name == f.name) return;
    unknown_.push_back({std::string(f.name), line_no});
    return;
  }
  const FieldSpec& spec = (*fields_)[i];
  if (seen_[i] != 0)
    throw LineError(line_no, "field " + spec.name + " appears twice in frame " + std::to_string(f.number));
  seen_[i] = 1;
  ++fields_seen_;
  cursor_ = i + 1;
  if (spec.kind == FieldKind::kTransform) {
    double v[16];
    const NumberList n = parseNumbers(f.value, v, 16, false);
    if (!n.bad.empty()) throw LineError(line_no, spec.name + ": '" + std::string(n.bad) + "' is not a number");
    if (n.count != 16)
      throw LineError(line_no, spec.name + ": expected 16 numbers (a 4x4 matrix, row by row), found " +
                                   (n.count > 16 ? std::string("more") : std::to_string(n.count)));
    Eigen::Matrix4d& m = frame_.tools[spec.tool].tracker_from_tool.matrix();
    for (int r = 0; r < 4; ++r)
      for (int c = 0; c < 4; ++c) m(r, c) = v[4 * r + c];
    have_pose_[spec.tool] = 1;
  } else if (spec.kind == FieldKind::kStatus) {
    // PLUS writes OK or INVALID; old files add a trailing space (trimmed).
    source_ok_[spec.tool] = f.value.size() == 2 && (f.value[0] | 0x20) == 'o' && (f.value[1] | 0x20) == 'k';
  } else if (spec.kind == FieldKind::kTimestamp) {
    double t = 0.0;
    const NumberList n = parseNumbers(f.value, &t, 1, false);
    if (!n.bad.empty() || n.count != 1)
      throw LineError(line_no, "Timestamp: expected one number, found '" + std::string(f.value) + "'");
    frame_.timestamp_s = t;
    have_time_ = true;
  }
}

bool PlusFrameAssembler::feed(std::string_view line, std::int64_t line_no) {
  FrameFieldLine f;
  const SplitResult split = splitFrameField(line, f);
  if (split == SplitResult::kMalformed)
    throw LineError(line_no, "malformed frame field (expected Seq_FrameNNNN_Name = value)");
  if (split == SplitResult::kNotFrameField) {
    // Header keys between frames carry nothing for us; ElementDataFile ends the data.
    std::string_view key, value;
    return !(splitKeyValue(line, key, value) && key == "ElementDataFile");
  }
  feedField(f, line_no);
  return true;
}

void PlusFrameAssembler::feedField(const FrameFieldLine& f, std::int64_t line_no) {
  if (number_ < 0) {
    startFrame(f.number, line_no);
  } else if (f.number < number_) {
    throw LineError(line_no, "frame numbers go backwards (frame " + std::to_string(f.number) + " after frame " +
                                 std::to_string(number_) + ")");
  } else if (f.number > number_) {
    finish(false);
    startFrame(f.number, line_no);
  }
  field(f, line_no);
}

bool PlusFrameAssembler::feedBlock(std::string_view text, std::int64_t first_line) {
  const char* p = text.data();
  const char* const end = p + text.size();
  std::int64_t line_no = first_line;
  while (p < end) {
    const void* nl = std::memchr(p, '\n', static_cast<std::size_t>(end - p));
    const char* stop = nl != nullptr ? static_cast<const char*>(nl) : end;
    const char* next = nl != nullptr ? stop + 1 : end;
    while (stop > p && (stop[-1] == '\r' || isBlank(stop[-1]))) --stop;
    ++lines_fed_;
    if (static_cast<std::size_t>(stop - p) > kMaxLine) throw LineError(line_no, longLineMessage(kMaxLine));
    if (!feed(std::string_view(p, static_cast<std::size_t>(stop - p)), line_no)) return false;
    p = next;
    ++line_no;
  }
  return true;
}

bool PlusFrameAssembler::finish(bool require_all) {
  if (number_ < 0) return true;
  number_ = -1;
  if (require_all && fields_seen_ < fields_->size()) return false;
  for (std::size_t t = 0; t < tools_; ++t) {
    ToolSample& s = frame_.tools[t];
    if (have_pose_[t] == 0) {
      s = ToolSample{};
    } else if (source_ok_[t] == 0) {
      s.status = PoseStatus::kInvalid;
    } else {
      s.status = checkPose(s.tracker_from_tool);
    }
  }
  if (count_ == out_.size()) {
    out_.emplace_back();
    out_timed_.push_back(0);
  }
  std::swap(out_[count_], frame_);  // the output slot's old storage is reused next
  out_timed_[count_] = have_time_ ? 1 : 0;
  ++count_;
  return true;
}

void PieceFrames::takeUnknown(PlusFrameAssembler& a, std::int64_t offset) {
  for (const UnknownField& u : a.unknownFields()) {
    const auto same = [&u](const UnknownField& v) { return v.name == u.name; };
    if (std::none_of(unknown.begin(), unknown.end(), same)) unknown.push_back({u.name, u.line + offset});
  }
  a.clearUnknown();
}

void PieceFrames::startBody(PlusFrameAssembler& current, std::int64_t number, std::int64_t line,
                            const std::string& path) const {
  if (current.inFrame() && number < current.frameNumber())
    throwInputError(path, line,
                    "frame numbers go backwards (frame " + std::to_string(number) + " after frame " +
                        std::to_string(current.frameNumber()) + ")");
  current.finish(false);
}

void PieceFrames::queueBody(std::unique_ptr<PlusFrameAssembler>& body, std::int64_t offset) {
  takeUnknown(*body, offset);
  std::swap(next, body);
  next_offset = offset;
  switch_pending = true;
}

bool PieceFrames::switchTo(std::unique_ptr<PlusFrameAssembler>& current) {
  if (!switch_pending) return false;
  std::swap(current, next);
  current_offset = next_offset;
  switch_pending = false;
  return true;
}

void PieceFrames::unknownWarnings(const std::string& path, const PlusFrameAssembler& current,
                                  std::vector<std::string>& out) const {
  const auto say = [&](const UnknownField& u, std::int64_t offset) {
    out.push_back(path + ":" + std::to_string(u.line + offset) + ": field " + u.name +
                  " is not in the first frame; ignored");
  };
  for (const UnknownField& u : unknown) say(u, 0);
  for (const UnknownField& u : current.unknownFields()) say(u, current_offset);
}

}  // namespace pivotal::io::detail
