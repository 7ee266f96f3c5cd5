#include "pivotal/io/plus_writer.h"

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <stdexcept>

#include "pivotal/io/atomic_file.h"
#include "pivotal/io/error.h"
#include "text_scan.h"

namespace pivotal::io {

namespace {

// The header PLUS and 3D Slicer accept for a tracking-only sequence: an image
// of 0 x 0 pixels per frame, so no image bytes follow ElementDataFile.
constexpr const char* kHeaderStart =
    "ObjectType = Image\n"
    "NDims = 3\n"
    "AnatomicalOrientation = RAI\n"
    "BinaryData = True\n"
    "BinaryDataByteOrderMSB = False\n"
    "CenterOfRotation = 0 0 0\n"
    "CompressedData = False\n"
    "DimSize = 0 0 ";
constexpr const char* kHeaderEnd =
    "Kinds = domain domain list\n"
    "ElementNumberOfChannels = 1\n"
    "ElementSpacing = 1 1 1\n"
    "ElementType = MET_UCHAR\n"
    "Offset = 0 0 0\n"
    "TransformMatrix = 1 0 0 0 1 0 0 0 1\n"
    "UltrasoundImageOrientation = XX\n"
    "UltrasoundImageType = XX\n";
// Room for any frame count, so DimSize is rewritten in place (as PLUS does).
constexpr int kCountWidth = 20;

bool hasToBeforeCapital(const std::string& name) {
  for (std::size_t i = 1; i + 2 < name.size(); ++i)
    if (name[i] == 'T' && name[i + 1] == 'o' && name[i + 2] >= 'A' && name[i + 2] <= 'Z') return true;
  return false;
}

}  // namespace

std::string plusTransformField(const std::string& pose_name) {
  return hasToBeforeCapital(pose_name) ? pose_name + "Transform" : pose_name + "ToTrackerTransform";
}

PlusSequenceWriter::PlusSequenceWriter(std::string path, std::vector<std::string> pose_names)
    : path_(std::move(path)), fail_after_(writeFaultForTesting()) {
  for (const std::string& name : pose_names) fields_.push_back(plusTransformField(name));
  // Through a symbolic link to its target; never a FIFO or a device (an
  // open of a FIFO without a reader would block for ever).
  out_.open(outputTarget(path_), std::ios::binary | std::ios::trunc);
  if (!out_) throwInputError(path_, 0, std::string("cannot open for writing: ") + std::strerror(errno));
  open_ = true;
  dimsize_offset_ = static_cast<std::streamoff>(std::strlen(kHeaderStart));
  append(kHeaderStart + std::string(kCountWidth, ' ') + '\n' + kHeaderEnd);
  check("write");
  rewriteDimSize();
}

PlusSequenceWriter::~PlusSequenceWriter() {
  try {
    close();
  } catch (...) {  // NOLINT(bugprone-empty-catch): a destructor must not throw; close() reports
  }
}

void PlusSequenceWriter::check(const char* what) {
  if (out_) return;
  const int err = errno;
  failed_ = true;
  throwInputError(path_, 0, std::string(what) + " failed: " + std::strerror(err));
}

void PlusSequenceWriter::append(const std::string& bytes) {
  if (fail_after_ >= 0 && appended_ + static_cast<std::int64_t>(bytes.size()) > fail_after_) {
    // The simulated full disk: what fits reaches the file, then ENOSPC.
    const auto room = static_cast<std::size_t>(std::max<std::int64_t>(0, fail_after_ - appended_));
    out_.write(bytes.data(), static_cast<std::streamsize>(room));
    out_.flush();
    appended_ += static_cast<std::int64_t>(room);
    out_.setstate(std::ios::badbit);
    errno = ENOSPC;
    return;
  }
  out_.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  appended_ += static_cast<std::int64_t>(bytes.size());
}

void PlusSequenceWriter::write(const Frame& frame) {
  if (!open_) throw std::logic_error("PlusSequenceWriter::write after close");
  if (frame.tools.size() != fields_.size())
    throw std::invalid_argument("PlusSequenceWriter::write: frame has " + std::to_string(frame.tools.size()) +
                                " tools, the writer " + std::to_string(fields_.size()));
  char prefix[48];
  std::snprintf(prefix, sizeof(prefix), "Seq_Frame%04lld_", static_cast<long long>(frames_));
  char number[32];
  text_.clear();
  for (std::size_t t = 0; t < fields_.size(); ++t) {
    const ToolSample& s = frame.tools[t];
    text_ += prefix;
    text_ += fields_[t];
    text_ += " =";
    for (int r = 0; r < 4; ++r)
      for (int c = 0; c < 4; ++c) {
        text_ += ' ';
        text_ += detail::formatDouble(s.tracker_from_tool.matrix()(r, c), number);
      }
    text_ += '\n';
    text_ += prefix;
    text_ += fields_[t];
    text_ += s.status == PoseStatus::kOk ? "Status = OK\n" : "Status = INVALID\n";
  }
  text_ += prefix;
  text_ += "Timestamp = ";
  text_ += detail::formatDouble(frame.timestamp_s, number);
  text_ += '\n';
  text_ += prefix;
  text_ += "ImageStatus = INVALID\n";
  append(text_);
  check("write");
  ++frames_;
}

void PlusSequenceWriter::rewriteDimSize() {
  const std::streamoff end = out_.tellp();
  std::string count = std::to_string(frames_);
  count.resize(kCountWidth, ' ');
  out_.seekp(dimsize_offset_);
  out_.write(count.data(), kCountWidth);
  out_.seekp(end);
}

void PlusSequenceWriter::flush() {
  if (!open_) return;
  // A file cut short after this point still declares the frames it holds.
  rewriteDimSize();
  out_.flush();
  check("flush");
}

void PlusSequenceWriter::close() {
  if (!open_) return;
  open_ = false;
  if (failed_) {
    // Cut short by a failed write: it stays without its closing line, which
    // marks it as such to the reader.
    out_.close();
    return;
  }
  rewriteDimSize();
  append("ElementDataFile = LOCAL\n");
  out_.close();
  check("close");
}

void writeRecordingAtomic(const std::string& path, const std::vector<std::string>& pose_names,
                          const std::function<void(PlusSequenceWriter&)>& write) {
  const std::string target = outputTarget(path);
  removeStaleTemporaries(target);
  const std::string tmp = temporaryPathFor(target);
  try {
    PlusSequenceWriter writer(tmp, pose_names);
    write(writer);
    writer.close();
  } catch (...) {
    std::remove(tmp.c_str());
    throw;
  }
  if (std::rename(tmp.c_str(), target.c_str()) != 0) {
    const int err = errno;
    std::remove(tmp.c_str());
    throwInputError(path, 0, std::string("cannot write: ") + std::strerror(err));
  }
}

}  // namespace pivotal::io
