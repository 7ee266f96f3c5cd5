#pragma once
// Helpers for the io tests: writing small files, reading a whole source, and
// checking that an error names the file and line at fault.

#include <gtest/gtest.h>

#include <fstream>
#include <functional>
#include <string>
#include <vector>

#include "pivotal/io/error.h"
#include "pivotal/io/frame_source.h"

namespace pivotal::test {

inline void writeFile(const std::string& path, const std::string& content) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(content.data(), static_cast<std::streamsize>(content.size()));
  ASSERT_TRUE(out.good()) << "cannot write " << path;
}

inline std::string readFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

inline std::vector<io::Frame> readAll(io::FrameSource& source) {
  std::vector<io::Frame> frames;
  io::Frame frame;
  while (source.next(frame)) frames.push_back(frame);
  return frames;
}

/// The message of the InputError `action` throws ("" and a test failure when
/// it throws none).
inline std::string inputErrorOf(const std::function<void()>& action) {
  try {
    action();
  } catch (const io::InputError& e) {
    return e.what();
  }
  ADD_FAILURE() << "expected an InputError";
  return {};
}

/// Expects an InputError whose message starts with `where` ("file:7: ") and
/// contains `what`.
#define PIVOTAL_EXPECT_INPUT_ERROR(action, where, what)                             \
  do {                                                                              \
    const std::string message_ = ::pivotal::test::inputErrorOf([&] { action; });    \
    EXPECT_EQ(message_.rfind((where), 0), 0u) << "message: " << message_;           \
    EXPECT_NE(message_.find((what)), std::string::npos) << "message: " << message_; \
  } while (0)

inline std::size_t countStatus(const std::vector<io::Frame>& frames, std::size_t tool, PoseStatus status) {
  std::size_t n = 0;
  for (const io::Frame& f : frames)
    if (f.tools.at(tool).status == status) ++n;
  return n;
}

}  // namespace pivotal::test
