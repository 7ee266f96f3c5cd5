#pragma once
// Shared by the fuzz targets: the readers take paths, so each input is
// written to a scratch file first (one per process, rewritten every run).

#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <string>

#include "pivotal/io/error.h"
#include "pivotal/io/frame_source.h"

namespace pivotal::fuzz {

inline std::string scratchFile(const char* extension) {
  return "/tmp/pivotal_fuzz_" + std::to_string(::getpid()) + extension;
}

inline void writeScratch(const std::string& path, const std::uint8_t* data, std::size_t size) {
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (f == nullptr) __builtin_trap();
  if (size > 0 && std::fwrite(data, 1, size, f) != size) __builtin_trap();
  std::fclose(f);
}

/// Reads every frame; bad input must surface as InputError and nothing else.
inline void drain(io::FrameSource& source) {
  io::Frame frame;
  std::size_t frames = 0;
  while (source.next(frame)) {
    // Every sample the reader calls OK must be a usable pose.
    for (const auto& t : frame.tools)
      if (t.status == PoseStatus::kOk && !t.tracker_from_tool.matrix().allFinite()) __builtin_trap();
    if (++frames > 10000000) __builtin_trap();
  }
  (void)source.warnings();
  (void)source.describe();
}

}  // namespace pivotal::fuzz
