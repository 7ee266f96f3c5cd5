// The parallel parse of large text recordings (pipeline/io/src/common/
// chunk_pipeline.h): with io::setParallelReadForTesting, small files are cut
// into pieces of a few bytes and parsed by the worker threads. Every result
// must be the one of the reader alone: frames bit for bit, warnings in the
// same order, and the same first error (file, line, message), also when a
// later piece fails first. Checked on hand-made files with known answers and
// on seeded mutations of valid files (differential: one thread against the
// pipeline at several piece sizes).

#include <gtest/gtest.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstring>
#include <functional>
#include <memory>
#include <optional>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "common/chunk_pipeline.h"
#include "io_test_util.h"
#include "pivotal/io/matrix_reader.h"
#include "pivotal/io/ndi_csv_reader.h"
#include "pivotal/io/nrrd_reader.h"
#include "pivotal/io/plus_reader.h"
#include "pivotal/io/table_reader.h"
#include "test_util.h"

namespace pivotal::io {
namespace {

using test::TempDir;
using test::writeFile;

// Piece sizes for the test; 0 restores the defaults at the end of a test.
class ParallelRead {
 public:
  explicit ParallelRead(std::size_t chunk_bytes) { setParallelReadForTesting(chunk_bytes); }
  ~ParallelRead() { setParallelReadForTesting(0); }
  ParallelRead(const ParallelRead&) = delete;
  ParallelRead& operator=(const ParallelRead&) = delete;
};

using Open = std::function<std::unique_ptr<FrameSource>(const std::string&)>;

// Everything a reader says about a file.
struct Outcome {
  std::vector<Frame> frames;
  std::vector<std::string> warnings;
  std::vector<std::string> tools;
  std::string describe;
  std::string error;  // the InputError's message, if any
};

Outcome readOutcome(const Open& open, const std::string& path) {
  Outcome o;
  std::unique_ptr<FrameSource> source;
  try {
    source = open(path);
    Frame f;
    while (source->next(f)) o.frames.push_back(f);
  } catch (const InputError& e) {
    o.error = e.what();
  }
  if (source) {
    o.warnings = source->warnings();
    o.tools = source->tools();
    o.describe = source->describe();
  }
  return o;
}

bool sameBits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

// Frames bit for bit; frames before an error are not compared (the reader
// alone drops those of its last 4 MiB block, the pipeline those of its piece).
void expectSame(const Outcome& want, const Outcome& got, const std::string& what) {
  EXPECT_EQ(want.error, got.error) << what;
  EXPECT_EQ(want.warnings, got.warnings) << what;
  EXPECT_EQ(want.tools, got.tools) << what;
  EXPECT_EQ(want.describe, got.describe) << what;
  if (!want.error.empty()) return;
  ASSERT_EQ(want.frames.size(), got.frames.size()) << what;
  for (std::size_t i = 0; i < want.frames.size(); ++i) {
    const Frame& a = want.frames[i];
    const Frame& b = got.frames[i];
    ASSERT_EQ(a.index, b.index) << what << " frame " << i;
    ASSERT_EQ(a.line, b.line) << what << " frame " << i;
    ASSERT_TRUE(sameBits(a.timestamp_s, b.timestamp_s)) << what << " frame " << i;
    ASSERT_EQ(a.trigger.has_value(), b.trigger.has_value()) << what << " frame " << i;
    if (a.trigger) {
      ASSERT_TRUE(sameBits(*a.trigger, *b.trigger)) << what << " frame " << i;
    }
    ASSERT_EQ(a.tools.size(), b.tools.size()) << what << " frame " << i;
    for (std::size_t t = 0; t < a.tools.size(); ++t) {
      ASSERT_EQ(a.tools[t].status, b.tools[t].status) << what << " frame " << i << " tool " << t;
      ASSERT_EQ(std::memcmp(a.tools[t].tracker_from_tool.matrix().data(), b.tools[t].tracker_from_tool.matrix().data(),
                            16 * sizeof(double)),
                0)
          << what << " frame " << i << " tool " << t;
    }
  }
}

// The reader alone (a small file stays below the parallel threshold), then
// the pipeline with each piece size; returns the reader's outcome.
Outcome expectSameInParallel(const Open& open, const std::string& path, const std::vector<std::size_t>& chunks,
                             const std::string& what) {
  const Outcome alone = readOutcome(open, path);
  for (const std::size_t chunk : chunks) {
    const ParallelRead parallel(chunk);
    const std::uint64_t before = detail::parallelChunksParsed();
    const Outcome piecewise = readOutcome(open, path);
    expectSame(alone, piecewise, what + ", pieces of " + std::to_string(chunk) + " bytes");
    // A file that opens and has lines after its first frames goes through the pipeline.
    if (alone.frames.size() > 2) {
      EXPECT_GT(detail::parallelChunksParsed(), before) << what;
    }
  }
  return alone;
}

std::unique_ptr<FrameSource> openPlus(const std::string& path) { return std::make_unique<PlusSequenceReader>(path); }

// A PLUS file of `frames` frames with two tools, 6-digit numbers, statuses,
// timestamps and the fields PLUS adds, as its tracker buffers are written.
std::string plusText(int frames, std::mt19937_64& rng, bool element_data = true) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::string s =
      "ObjectType = Image\nNDims = 3\nDimSize = 0 0 " + std::to_string(frames) + "\nElementType = MET_OTHER\n";
  char buf[512];
  for (int i = 0; i < frames; ++i) {
    std::snprintf(buf, sizeof buf, "Seq_Frame%04d_FrameNumber = %d\n", i, 1000 + i);
    s += buf;
    for (const char* tool : {"Reference", "Stylus"}) {
      // A rotation about z, 6 digits, as PLUS writes them.
      const double a = u(rng) * 3.0;
      std::snprintf(buf, sizeof buf,
                    "Seq_Frame%04d_%sToTrackerTransform = %g %g 0 %g %g %g 0 %g 0 0 1 %g 0 0 0 1\n"
                    "Seq_Frame%04d_%sToTrackerTransformStatus = %s\n",
                    i, tool, std::cos(a), -std::sin(a), 100 * u(rng), std::sin(a), std::cos(a), 100 * u(rng),
                    -1000 + u(rng), i, tool, u(rng) < -0.8 ? "INVALID" : "OK");
      s += buf;
    }
    std::snprintf(buf, sizeof buf, "Seq_Frame%04d_Timestamp = %.6f\nSeq_Frame%04d_ImageStatus = INVALID\n", i,
                  7415.68 + 0.02 * i, i);
    s += buf;
  }
  if (element_data) s += "ElementDataFile = LOCAL\n";
  return s;
}

std::vector<std::string> splitLines(const std::string& text) {
  std::vector<std::string> lines;
  std::size_t p = 0;
  while (p < text.size()) {
    const std::size_t nl = text.find('\n', p);
    const std::size_t end = nl == std::string::npos ? text.size() : nl + 1;
    lines.push_back(text.substr(p, end - p));
    p = end;
  }
  return lines;
}

std::string joinLines(const std::vector<std::string>& lines) {
  std::string s;
  for (const std::string& l : lines) s += l;
  return s;
}

std::vector<std::string> plusLines(int frames, std::uint64_t seed, bool element_data = true) {
  std::mt19937_64 rng(seed);
  return splitLines(plusText(frames, rng, element_data));
}

// One to three of: a byte changed, a line deleted, duplicated, swapped with
// the next, a frame field line or its frame number changed, a line of
// another frame's fields, the file cut short.
std::string mutate(const std::string& text, std::mt19937_64& rng) {
  std::string s = text;
  const auto pick = [&rng](std::size_t n) { return std::uniform_int_distribution<std::size_t>(0, n - 1)(rng); };
  const int n = 1 + static_cast<int>(pick(3));
  for (int k = 0; k < n && !s.empty(); ++k) {
    std::vector<std::string> lines = splitLines(s);
    const std::size_t i = pick(lines.size());
    switch (pick(8)) {
      case 0: {
        static const char kBytes[] = "0123456789-.e =_x\n\r#\t";
        s[pick(s.size())] = pick(10) == 0 ? '\0' : kBytes[pick(sizeof kBytes - 1)];
        continue;
      }
      case 1:
        lines.erase(lines.begin() + static_cast<std::ptrdiff_t>(i));
        break;
      case 2:
        lines.insert(lines.begin() + static_cast<std::ptrdiff_t>(i), lines[i]);
        break;
      case 3:
        if (i + 1 < lines.size()) std::swap(lines[i], lines[i + 1]);
        break;
      case 4:
        lines.insert(lines.begin() + static_cast<std::ptrdiff_t>(i),
                     "Seq_Frame" + std::to_string(pick(40)) + "_Extra" + std::to_string(pick(3)) + " = 1\n");
        break;
      case 5:
        if (lines[i].rfind("Seq_Frame", 0) == 0) lines[i].replace(9, 4, std::to_string(1000 + pick(40)).substr(1));
        break;
      case 6:
        lines.insert(lines.begin() + static_cast<std::ptrdiff_t>(i), pick(2) == 0 ? "\n" : "Comment = x\n");
        break;
      default:
        s.resize(pick(s.size()));
        continue;
    }
    s = joinLines(lines);
  }
  return s;
}

// Expects the same error, starting with `where`, with the reader alone and
// with pieces of each size.
void expectErrorInPieces(const Open& open, const std::string& path, const std::vector<std::size_t>& chunks,
                         const std::string& where, const std::string& what) {
  PIVOTAL_EXPECT_INPUT_ERROR(test::readAll(*open(path)), where, what);
  for (const std::size_t chunk : chunks) {
    const ParallelRead parallel(chunk);
    PIVOTAL_EXPECT_INPUT_ERROR(test::readAll(*open(path)), where, what);
  }
}

// Bytes of lines [from, to).
std::size_t bytesOf(const std::vector<std::string>& lines, std::size_t from, std::size_t to) {
  std::size_t n = 0;
  for (std::size_t i = from; i < to; ++i) n += lines[i].size();
  return n;
}

// `files` seeded files from `make(rng)` (mutated or not), each read alone and
// in pieces of 1 byte and of two random sizes: the same outcome each time.
// Both outcomes must be common: more than `files / min_share` files fail and
// as many read cleanly.
template <class Make>
void expectMutatedFilesAgree(const Open& open, const std::string& path, std::uint64_t seed, int min_share,
                             Make&& make) {
  std::mt19937_64 rng(seed);
  const int files = std::max(40, static_cast<int>(300 * test::testScale()));
  int errors = 0, clean = 0;
  for (int k = 0; k < files; ++k) {
    writeFile(path, make(rng));
    const Outcome alone =
        expectSameInParallel(open, path, {1, 1 + rng() % 300, 1 + rng() % 3000}, "mutation " + std::to_string(k));
    (alone.error.empty() ? clean : errors) += 1;
    if (::testing::Test::HasFatalFailure()) return;
  }
  EXPECT_GT(errors, files / min_share);
  EXPECT_GT(clean, files / min_share);
}

// ---------------------------------------------------------------- PLUS .mha

TEST(ParallelRead, PlusFramesCutAcrossPiecesComeOutWhole) {
  TempDir dir;
  const std::string path = dir.file("cut.igs.mha");
  std::mt19937_64 rng(1);
  writeFile(path, plusText(40, rng));
  const Outcome alone = expectSameInParallel(openPlus, path, {1, 37, 200, 1000, 5000}, "40 frames");
  // Known answers: 40 frames, their time and lines (each frame 7 lines after
  // a header of 4), none lost or doubled at a piece boundary.
  ASSERT_EQ(alone.frames.size(), 40u);
  for (int i = 0; i < 40; ++i) {
    EXPECT_EQ(alone.frames[i].index, i);
    EXPECT_EQ(alone.frames[i].line, 5 + 7 * i);
    EXPECT_DOUBLE_EQ(alone.frames[i].timestamp_s, 7415.68 + 0.02 * i);
  }
  EXPECT_TRUE(alone.warnings.empty());
  EXPECT_TRUE(alone.error.empty());
}

TEST(ParallelRead, FilesFrom8MiBOnAreParsedInPiecesByDefault) {
  TempDir dir;
  const std::string path = dir.file("large.igs.mha");
  std::mt19937_64 rng(9);
  std::vector<std::string> lines = splitLines(plusText(20000, rng));
  const std::size_t total = bytesOf(lines, 0, lines.size());
  ASSERT_GT(total, std::size_t{8} << 20);
  writeFile(path, joinLines(lines));
  std::uint64_t before = detail::parallelChunksParsed();
  const Outcome pieces = readOutcome(openPlus, path);
  // About 1 MiB a piece.
  EXPECT_GE(detail::parallelChunksParsed(), before + total / (std::size_t{1} << 20) - 1);
  EXPECT_EQ(pieces.frames.size(), 20000u);
  {
    const ParallelRead one_thread(kReadOnOneThread);
    expectSame(readOutcome(openPlus, path), pieces, "8 MiB and more, on one thread");
  }
  // Just below 8 MiB: one thread.
  for (std::size_t size = total; size >= (std::size_t{8} << 20) - 30; lines.pop_back()) size -= lines.back().size();
  lines.push_back("ElementDataFile = LOCAL\n");
  writeFile(path, joinLines(lines));
  before = detail::parallelChunksParsed();
  EXPECT_TRUE(readOutcome(openPlus, path).error.empty());
  EXPECT_EQ(detail::parallelChunksParsed(), before);
}

TEST(ParallelRead, OneThreadSettingKeepsEveryFileOnTheCallingThread) {
  TempDir dir;
  const std::string path = dir.file("one.igs.mha");
  std::mt19937_64 rng(8);
  writeFile(path, plusText(30, rng));
  const ParallelRead one_thread(kReadOnOneThread);
  const std::uint64_t before = detail::parallelChunksParsed();
  EXPECT_EQ(readOutcome(openPlus, path).frames.size(), 30u);
  EXPECT_EQ(detail::parallelChunksParsed(), before);
  const detail::ParallelReadConfig config = detail::parallelReadConfig();
  EXPECT_EQ(config.min_file_bytes, UINT64_MAX);
}

TEST(ParallelRead, PlusErrorInTheSecondPieceNamesItsLine) {
  TempDir dir;
  const std::string path = dir.file("bad.igs.mha");
  std::vector<std::string> lines = plusLines(30, 2);
  // Line 155: frame 21's stylus pose.
  ASSERT_EQ(lines[154].rfind("Seq_Frame0021_StylusToTrackerTransform = ", 0), 0u);
  lines[154] = "Seq_Frame0021_StylusToTrackerTransform = 1 0 0 abc 0 1 0 0 0 0 1 0 0 0 0 1\n";
  writeFile(path, joinLines(lines));
  // The pipeline starts at line 13 (the header and frame 0 are read first);
  // pieces of 3/4 of the way to line 155 put it in the second piece.
  std::size_t start = 0, at = 0;
  for (std::size_t i = 0; i < 154; ++i) (i < 12 ? start : at) += lines[i].size();
  for (const std::size_t chunk : {at * 3 / 4, std::size_t{100}, std::size_t{1}}) {
    const ParallelRead parallel(chunk);
    PIVOTAL_EXPECT_INPUT_ERROR(test::readAll(*openPlus(path)),
                               path + ":155: ", "StylusToTrackerTransform: 'abc' is not a number");
  }
  EXPECT_GT(start, 0u);
}

TEST(ParallelRead, PlusFirstErrorInFileOrderWinsOverALaterPiece) {
  TempDir dir;
  const std::string path = dir.file("two.igs.mha");
  std::vector<std::string> lines = plusLines(200, 3);
  // Two errors, in different pieces: the worker of the later piece may well
  // find its error first; the earlier one is the one reported.
  lines[1300] = "Seq_Frame0185_Timestamp = soon\n";
  writeFile(path, joinLines(lines));
  expectErrorInPieces(openPlus, path, {3000}, path + ":1301: ", "Timestamp: expected one number, found 'soon'");
  lines[600] = "Seq_Frame0085_Bad\n";
  writeFile(path, joinLines(lines));
  expectErrorInPieces(openPlus, path, {50000, 3000, 64}, path + ":601: ", "malformed frame field");
}

TEST(ParallelRead, PlusFramesGoingBackwardsAtAPieceBoundary) {
  TempDir dir;
  const std::string path = dir.file("back.igs.mha");
  std::vector<std::string> lines = plusLines(20, 4);
  // Frame 12 renumbered 0003: the error is at its first line, 5 + 7 * 12.
  for (std::size_t i = 4 + 7 * 12; i < 4 + 7 * 13; ++i) lines[i].replace(9, 4, "0003");
  writeFile(path, joinLines(lines));
  const std::string want = path + ":89: frame numbers go backwards (frame 3 after frame 11)";
  EXPECT_EQ(test::inputErrorOf([&] { test::readAll(*openPlus(path)); }), want);
  // The pipeline starts at line 13 (the header and frame 0 are read first):
  // a piece that starts exactly at line 89, and others.
  const std::size_t to = bytesOf(lines, 12, 88);
  for (const std::size_t chunk : {to, to - 60, to / 2, std::size_t{1}}) {
    const ParallelRead parallel(chunk);
    EXPECT_EQ(test::inputErrorOf([&] { test::readAll(*openPlus(path)); }), want) << chunk;
  }
}

TEST(ParallelRead, PlusNulByteAfterManyPiecesNamesItsLine) {
  TempDir dir;
  const std::string path = dir.file("nul.igs.mha");
  std::vector<std::string> lines = plusLines(100, 5);
  lines[500][20] = '\0';
  writeFile(path, joinLines(lines));
  expectErrorInPieces(openPlus, path, {512, 7}, path + ":501: ", "holds a NUL byte");
}

TEST(ParallelRead, PlusUnknownFieldsAndEndNotesInFileOrder) {
  TempDir dir;
  const std::string path = dir.file("notes.igs.mha");
  std::vector<std::string> lines = plusLines(30, 6, false);
  lines.insert(lines.begin() + 150, "Seq_Frame0020_Later = 2\n");
  lines.insert(lines.begin() + 40, "Seq_Frame0005_Sooner = 1\n");
  lines.insert(lines.begin() + 100, "Seq_Frame0013_Later = 2\n");
  std::string text = joinLines(lines);
  text.resize(text.size() - 20);  // the last frame cut short
  writeFile(path, text);
  const Outcome alone = expectSameInParallel(openPlus, path, {1, 300, 2000}, "notes");
  ASSERT_EQ(alone.warnings.size(), 3u);
  EXPECT_EQ(alone.warnings[0], path + ":41: field Sooner is not in the first frame; ignored");
  EXPECT_EQ(alone.warnings[1], path + ":101: field Later is not in the first frame; ignored");
  EXPECT_NE(alone.warnings[2].find("ends after 29 of 30 declared frames"), std::string::npos) << alone.warnings[2];
  EXPECT_NE(alone.warnings[2].find("its last line (217) was cut off"), std::string::npos) << alone.warnings[2];
  EXPECT_NE(alone.warnings[2].find("the incomplete last frame (from line 211) was dropped"), std::string::npos)
      << alone.warnings[2];
  EXPECT_EQ(alone.frames.size(), 29u);
}

TEST(ParallelRead, PlusStopsAtElementDataFileWhateverFollows) {
  TempDir dir;
  const std::string path = dir.file("image.igs.mha");
  std::mt19937_64 rng(7);
  std::string text = plusText(25, rng);
  text += std::string("\x01\x00\xff\n", 4) + "Seq_Frame0001_Garbage\n" + std::string(5000, '\0');
  writeFile(path, text);
  const Outcome alone = expectSameInParallel(openPlus, path, {1, 100, 3000}, "image bytes");
  EXPECT_EQ(alone.frames.size(), 25u);
  EXPECT_TRUE(alone.error.empty()) << alone.error;
}

TEST(ParallelRead, PlusMutatedFilesGiveTheSameOutcome) {
  TempDir dir;
  expectMutatedFilesAgree(openPlus, dir.file("fuzz.igs.mha"), 20261224, 5, [](std::mt19937_64& rng) {
    const int frames = 2 + static_cast<int>(rng() % 30);
    return mutate(plusText(frames, rng, rng() % 2 == 0), rng);
  });
}

// ------------------------------------------------------------ NDI Track CSV

std::unique_ptr<FrameSource> openNdi(const std::string& path) { return std::make_unique<NdiCsvReader>(path); }

// An NDI Track CSV export of `rows` rows: 3 tools with 2 markers each, about
// a tenth of the poses missing (NDI's sentinels), CRLF now and then, blank
// lines, rows of fewer tools and rows of none (which keep the time before).
std::string ndiText(int rows, std::mt19937_64& rng, bool timed = true) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::string s = std::string("Tools,Port 0x01: Probe s/n:3E4C880C,Frame,") + (timed ? "Time [sec]," : "") +
                  "Face,State,Q0,Qx,Qy,Qz,Tx,Ty,Tz,Error,Markers,State,Tx,Ty,Tz,State,Tx,Ty,Tz\n";
  const char* labels[3] = {"Port 0x01: Probe s/n:3E4C880C", "Port 0x02: Reference s/n:3E4C8811",
                           "Port 0x03: Pointer s/n:3E4C8812"};
  char buf[512];
  for (int i = 0; i < rows; ++i) {
    const double r = u(rng);
    const int tools = r < -0.95 ? 0 : r < -0.85 ? 2 : 3;
    s += std::to_string(tools);
    for (int t = 0; t < tools; ++t) {
      const std::string time = timed ? "," + std::to_string(1778067471.318767 + i / 60.0) : std::string();
      if (u(rng) < -0.8) {
        std::snprintf(buf, sizeof buf,
                      ",%s,%d%s,0,Missing,-3.697314E28,-3.697314E28,-3.697314E28,-3.697314E28,-3.697314E28,"
                      "-3.697314E28,-3.697314E28,0,2,Missing,,,,Missing,,,",
                      labels[t], 650512279 + i, time.c_str());
      } else {
        const double a = u(rng), b = u(rng), c = u(rng), d = u(rng);
        const double n = std::sqrt(a * a + b * b + c * c + d * d);
        std::snprintf(buf, sizeof buf, ",%s,%d%s,1,OK,%.7f,%.7f,%.7f,%.7f,%.2f,%.2f,%.2f,0.1234,2,OK,1.5,2.5,3.5,OK,,,",
                      labels[t], 650512279 + i, time.c_str(), a / n, b / n, c / n, d / n, 100 * u(rng), 100 * u(rng),
                      -1000 + u(rng));
      }
      s += buf;
    }
    s += u(rng) < -0.9 ? "\r\n" : "\n";
    if (u(rng) < -0.95) s += "\n";
  }
  return s;
}

std::vector<std::string> ndiLines(int rows, std::uint64_t seed, bool timed = true) {
  std::mt19937_64 rng(seed);
  return splitLines(ndiText(rows, rng, timed));
}

TEST(ParallelRead, NdiRowsAcrossPiecesComeOutWhole) {
  TempDir dir;
  const std::string path = dir.file("track.csv");
  const std::vector<std::string> lines = ndiLines(60, 11);
  writeFile(path, joinLines(lines));
  const Outcome alone = expectSameInParallel(openNdi, path, {1, 150, 1000, 20000}, "60 rows");
  // Known answers: one frame per line that is not blank, numbered in order.
  std::vector<std::int64_t> rows;
  for (std::size_t i = 1; i < lines.size(); ++i)
    if (lines[i] != "\n") rows.push_back(static_cast<std::int64_t>(i) + 1);
  ASSERT_EQ(rows.size(), 60u);
  ASSERT_EQ(alone.frames.size(), 60u);
  for (std::size_t i = 0; i < rows.size(); ++i) {
    EXPECT_EQ(alone.frames[i].index, static_cast<std::int64_t>(i));
    EXPECT_EQ(alone.frames[i].line, rows[i]);
    EXPECT_EQ(alone.frames[i].tools.size(), 3u);
  }
  EXPECT_TRUE(alone.error.empty()) << alone.error;
}

TEST(ParallelRead, NdiErrorInALaterPieceNamesItsLineAndTheFirstWins) {
  TempDir dir;
  const std::string path = dir.file("bad.csv");
  std::vector<std::string> lines = ndiLines(80, 12);
  lines[70] = "3,Port 0x01: Probe s/n:3E4C880C,12,oops\n";
  writeFile(path, joinLines(lines));
  const Outcome later = expectSameInParallel(openNdi, path, {1, 400, 5000}, "error at line 71");
  EXPECT_EQ(later.error.rfind(path + ":71: ", 0), 0u) << later.error;
  lines[30] = "3,Port 0x01: Probe s/n:3E4C880C,x\n";
  writeFile(path, joinLines(lines));
  const Outcome first = expectSameInParallel(openNdi, path, {1, 400, 5000}, "errors at lines 31 and 71");
  EXPECT_EQ(first.error.rfind(path + ":31: ", 0), 0u) << first.error;
}

TEST(ParallelRead, NdiUnknownPortsAndACutLastLineInFileOrder) {
  TempDir dir;
  const std::string path = dir.file("ports.csv");
  std::vector<std::string> lines = ndiLines(50, 13);
  for (const std::size_t i : {std::size_t{45}, std::size_t{12}, std::size_t{30}}) {
    const std::string port = i == 12 ? "0x07" : "0x09";
    lines[i].replace(lines[i].find("Port 0x02"), 9, "Port " + port);
  }
  std::string text = joinLines(lines);
  text.resize(text.size() - 40);  // the last row cut off by the end of the export
  writeFile(path, text);
  const Outcome alone = expectSameInParallel(openNdi, path, {1, 300, 3000}, "unknown ports");
  ASSERT_EQ(alone.warnings.size(), 3u);
  EXPECT_EQ(alone.warnings[0].rfind(path + ":13: port 'Port 0x07: Reference s/n:3E4C8811' was not in the first row", 0),
            0u)
      << alone.warnings[0];
  EXPECT_EQ(alone.warnings[1].rfind(path + ":31: port 'Port 0x09: Reference s/n:3E4C8811' was not in the first row", 0),
            0u)
      << alone.warnings[1];
  EXPECT_EQ(alone.warnings[2].rfind(path + ":" + std::to_string(lines.size()) + ": the last line was cut off", 0), 0u)
      << alone.warnings[2];
}

TEST(ParallelRead, NdiNulByteAndOverlongLineNameTheirLines) {
  TempDir dir;
  const std::string path = dir.file("nul.csv");
  std::vector<std::string> lines = ndiLines(60, 14);
  lines[40][10] = '\0';
  writeFile(path, joinLines(lines));
  expectErrorInPieces(openNdi, path, {700, 3}, path + ":41: ", "holds a NUL byte");
  // A line of 1.5 MiB between two short ones: a piece holds it whole.
  lines[40] = std::string(3 << 19, ',') + "\n";
  writeFile(path, joinLines(lines));
  expectErrorInPieces(openNdi, path, {700, 3, 4 << 20}, path + ":41: ", "line longer than 1 MiB");
}

// Peak memory [KiB] of a child process running `f`, -1 when it failed.
long childPeakKiB(const std::function<void()>& f) {
  const pid_t pid = ::fork();
  if (pid == 0) {
    try {
      f();
    } catch (...) {
      ::_exit(3);
    }
    ::_exit(0);
  }
  int status = 0;
  rusage usage{};
  if (pid <= 0 || ::wait4(pid, &status, 0, &usage) != pid) return -1;
  return WIFEXITED(status) && WEXITSTATUS(status) == 0 ? usage.ru_maxrss : -1;
}

// Not in the ThreadSanitizer pass (ParallelRead.*): it forks.
TEST(ParallelMemory, NdiRowsOfFewBytesDoNotHoldAFrameOfEveryTool) {
  TempDir dir;
  const std::string path = dir.file("wide.csv");
  // A first row of 64 tools, then 200 000 rows of none: 400 kB, one piece
  // of 1 MiB. A frame of 64 tools per row held in the piece would be 1.7 GB.
  std::string text = "Tools,Port 0x01: T,Frame,Face,State,Q0,Qx,Qy,Qz,Tx,Ty,Tz,Error,Markers\n64";
  for (int t = 0; t < 64; ++t)
    text += ",Port " + std::to_string(t + 1) + ": T" + std::to_string(t) + ",7,1,OK,1,0,0,0,1,2,3,0.1,0";
  text += "\n";
  for (int i = 0; i < 200000; ++i) text += "0\n";
  writeFile(path, text);
  const ParallelRead parallel(1 << 20);
  const auto count = [](const std::string& file) {  // frames, one at a time
    NdiCsvReader reader(file);
    Frame f;
    std::size_t n = 0;
    while (reader.next(f)) ++n;
    return n;
  };
  const long wide = childPeakKiB([&] {
    if (count(path) != 200001) throw std::runtime_error("frames lost");
  });
  const std::string small = dir.file("small.csv");
  writeFile(small, text.substr(0, text.find("\n0\n") + 1));
  const long base = childPeakKiB([&] { (void)count(small); });
  ASSERT_GT(wide, 0) << "the child failed";
  ASSERT_GT(base, 0);
  std::printf("[ memory   ] 200 001 NDI rows of 64 tools: peak %ld KiB (one row: %ld KiB)\n", wide, base);
  EXPECT_LT(wide, base + 64 * 1024);
}

TEST(ParallelRead, NdiMutatedFilesGiveTheSameOutcome) {
  TempDir dir;
  expectMutatedFilesAgree(openNdi, dir.file("fuzz.csv"), 20261225, 5, [](std::mt19937_64& rng) {
    const int rows = 2 + static_cast<int>(rng() % 40);
    std::string text = ndiText(rows, rng, rng() % 4 != 0);
    if (rng() % 4 == 0) {  // a port of another row
      std::vector<std::string> lines = splitLines(text);
      std::string& line = lines[1 + rng() % (lines.size() - 1)];
      const std::size_t at = line.find("Port 0x03");
      if (at != std::string::npos) line.replace(at, 9, "Port 0x0" + std::to_string(4 + rng() % 5));
      text = joinLines(lines);
    }
    return mutate(text, rng);
  });
}

// ------------------------------------------------------------ PLUS .seq.nrrd

std::unique_ptr<FrameSource> openNrrd(const std::string& path) { return std::make_unique<NrrdSequenceReader>(path); }

// A .seq.nrrd of `frames` frames: plusText's fields as `key:=value` header
// lines, comments and other fields between them now and then, the blank
// line and gzip bytes (or, without `closed`, the header cut short).
std::string nrrdText(int frames, std::mt19937_64& rng, bool closed = true) {
  std::string s = "NRRD0004\ntype: unsigned char\ndimension: 3\nsizes: 1 1 " + std::to_string(frames) +
                  "\nkinds: domain domain list\nencoding: gzip\n";
  for (std::string line : splitLines(plusText(frames, rng, false))) {
    if (line.rfind("Seq_Frame", 0) != 0) continue;
    line.replace(line.find(" = "), 3, ":=");
    s += line;
    const std::uint64_t r = rng() % 40;
    if (r == 0) s += "# a comment\n";
    if (r == 1) s += "space directions: none (1,0,0) (0,1,0)\n";
    if (r == 2) s += "Other:=value\n";
  }
  if (closed) s += std::string("\n\x1f\x8b\x08\x00", 5) + std::string(300, '\0') + "\n\n";
  return s;
}

std::vector<std::string> nrrdLines(int frames, std::uint64_t seed, bool closed = true) {
  std::mt19937_64 rng(seed);
  return splitLines(nrrdText(frames, rng, closed));
}

TEST(ParallelRead, NrrdFramesAcrossPiecesComeOutWhole) {
  TempDir dir;
  const std::string path = dir.file("seq.seq.nrrd");
  const std::vector<std::string> lines = nrrdLines(40, 21);
  writeFile(path, joinLines(lines));
  const Outcome alone = expectSameInParallel(openNrrd, path, {1, 37, 200, 1000, 5000}, "40 frames");
  ASSERT_EQ(alone.frames.size(), 40u);
  // Known answers: each frame starts at its FrameNumber line.
  std::size_t k = 0;
  for (std::size_t i = 0; i < lines.size() && k < 40; ++i) {
    if (lines[i].find("_FrameNumber:=") == std::string::npos) continue;
    EXPECT_EQ(alone.frames[k].line, static_cast<std::int64_t>(i) + 1) << k;
    EXPECT_DOUBLE_EQ(alone.frames[k].timestamp_s, 7415.68 + 0.02 * static_cast<double>(k));
    ++k;
  }
  EXPECT_EQ(k, 40u);
  EXPECT_TRUE(alone.warnings.empty());
  EXPECT_TRUE(alone.error.empty()) << alone.error;
}

TEST(ParallelRead, NrrdErrorsInFileOrderAcrossPieces) {
  TempDir dir;
  const std::string path = dir.file("bad.seq.nrrd");
  std::vector<std::string> lines = nrrdLines(60, 22);
  lines[300] = "Seq_Frame0042_StylusToTrackerTransform:=1 2 3\n";
  writeFile(path, joinLines(lines));
  expectErrorInPieces(openNrrd, path, {bytesOf(lines, 0, 300) * 3 / 4, 100, 1},
                      path + ":301: ", "StylusToTrackerTransform: expected 16 numbers");
  lines[150] = "sizes: 1 1 many\n";  // a field the reader itself reads, earlier
  writeFile(path, joinLines(lines));
  expectErrorInPieces(openNrrd, path, {5000, 100, 1}, path + ":151: ", "sizes: expected up to 16 numbers");
  lines[100] = "not a header line\n";
  writeFile(path, joinLines(lines));
  expectErrorInPieces(openNrrd, path, {5000, 100, 1}, path + ":101: ", "expected 'field: value' or 'key:=value'");
}

TEST(ParallelRead, NrrdCutShortAndUnknownFieldsInFileOrder) {
  TempDir dir;
  const std::string path = dir.file("cut.seq.nrrd");
  std::vector<std::string> lines = nrrdLines(30, 23, false);
  // Fields of the frame of the line before.
  const auto field = [&lines](std::size_t at, const std::string& name) {
    std::size_t i = at - 1;
    while (lines[i].rfind("Seq_Frame", 0) != 0) --i;
    lines.insert(lines.begin() + static_cast<std::ptrdiff_t>(at), lines[i].substr(0, 14) + name + ":=1\n");
  };
  field(120, "Later");
  field(60, "Sooner");
  std::string text = joinLines(lines);
  text.resize(text.size() - 10);
  writeFile(path, text);
  const Outcome alone = expectSameInParallel(openNrrd, path, {1, 300, 2000}, "cut short");
  ASSERT_EQ(alone.warnings.size(), 3u);
  EXPECT_EQ(alone.warnings[0], path + ":61: field Sooner is not in the first frame; ignored");
  EXPECT_EQ(alone.warnings[1], path + ":122: field Later is not in the first frame; ignored");
  EXPECT_NE(alone.warnings[2].find("header ends after 29 of 30 declared frames"), std::string::npos)
      << alone.warnings[2];
  EXPECT_NE(alone.warnings[2].find("its last line (" + std::to_string(lines.size()) + ") was cut off"),
            std::string::npos)
      << alone.warnings[2];
}

TEST(ParallelRead, NrrdMutatedFilesGiveTheSameOutcome) {
  TempDir dir;
  expectMutatedFilesAgree(openNrrd, dir.file("fuzz.seq.nrrd"), 20261226, 5, [](std::mt19937_64& rng) {
    const int frames = 2 + static_cast<int>(rng() % 30);
    std::string text = nrrdText(frames, rng, rng() % 3 != 0);
    if (rng() % 3 == 0) {  // a field of the frames' own kind, but unknown or misplaced
      std::vector<std::string> lines = splitLines(text);
      lines.insert(lines.begin() + static_cast<std::ptrdiff_t>(7 + rng() % (lines.size() - 7)),
                   rng() % 2 == 0 ? "Seq_Frame0003_Extra:=1\n" : "sizes: 1 1 3\n");
      text = joinLines(lines);
    }
    return mutate(text, rng);
  });
}

// ------------------------------------------------------------ 4x4 matrix text

std::unique_ptr<FrameSource> openMatrix(const std::string& path) {
  return std::make_unique<MatrixReader>(path, "Pointer");
}

// `count` 4x4 poses with 9 digits: rotations about z, with a blank line
// between them (`blank`) or not, comments, commas and CRLF now and then.
std::string matrixText(int count, std::mt19937_64& rng, bool blank = true) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::string s = "# poses\n";
  char buf[256];
  for (int i = 0; i < count; ++i) {
    const double a = 3 * u(rng);
    const char* sep = u(rng) < -0.8 ? "," : " ";
    std::snprintf(buf, sizeof buf, "%.9g%s%.9g%s0%s%.9g\n%.9g%s%.9g%s0%s%.9g\n0%s0%s1%s%.9g\n0%s0%s0%s1%s", std::cos(a),
                  sep, -std::sin(a), sep, sep, 100 * u(rng), std::sin(a), sep, std::cos(a), sep, sep, 100 * u(rng), sep,
                  sep, sep, -1000 + u(rng), sep, sep, sep, u(rng) < -0.9 ? "\r\n" : "\n");
    s += buf;
    if (blank) s += "\n";
    if (u(rng) < -0.9) s += "# next\n";
  }
  return s;
}

std::vector<std::string> matrixLines(int count, std::uint64_t seed, bool blank = true) {
  std::mt19937_64 rng(seed);
  return splitLines(matrixText(count, rng, blank));
}

TEST(ParallelRead, MatrixPosesAcrossPiecesComeOutWhole) {
  TempDir dir;
  const std::string path = dir.file("m.txt");
  for (const bool blank : {true, false}) {
    const std::vector<std::string> lines = matrixLines(50, blank ? 31 : 32, blank);
    writeFile(path, joinLines(lines));
    const Outcome alone = expectSameInParallel(openMatrix, path, {1, 37, 200, 1000, 5000}, "50 poses");
    // Known answers: a pose at every fourth line that is neither blank nor a comment.
    std::vector<std::int64_t> first;
    int rows = 0;
    for (std::size_t i = 0; i < lines.size(); ++i)
      if (lines[i] != "\n" && lines[i][0] != '#' && rows++ % 4 == 0) first.push_back(static_cast<std::int64_t>(i) + 1);
    ASSERT_EQ(first.size(), 50u);
    ASSERT_EQ(alone.frames.size(), 50u);
    for (std::size_t k = 0; k < first.size(); ++k) {
      EXPECT_EQ(alone.frames[k].line, first[k]);
      EXPECT_EQ(alone.frames[k].timestamp_s, static_cast<double>(k));
      EXPECT_EQ(alone.frames[k].tools[0].status, PoseStatus::kOk);
    }
  }
}

TEST(ParallelRead, MatrixRowsThatLookLikeALastRowDoNotMisalignPoses) {
  TempDir dir;
  const std::string path = dir.file("odd.txt");
  // Poses whose third row reads 0 0 0 1 (not rigid, so not kOk): a worker
  // that takes it for a last row guesses wrong, and the reader groups the
  // rows itself.
  std::string text;
  for (int i = 0; i < 40; ++i)
    text += i % 3 == 0 ? "1 0 0 1\n0 1 0 2\n0 0 0 1\n0 0 0 1\n" : "1 0 0 1\n0 1 0 2\n0 0 1 3\n0 0 0 1\n";
  writeFile(path, text);
  const Outcome alone = expectSameInParallel(openMatrix, path, {1, 17, 50, 300}, "odd rows");
  ASSERT_EQ(alone.frames.size(), 40u);
  for (int i = 0; i < 40; ++i) {
    EXPECT_EQ(alone.frames[i].line, 1 + 4 * i);
    EXPECT_EQ(alone.frames[i].tools[0].status == PoseStatus::kOk, i % 3 != 0) << i;
  }
}

TEST(ParallelRead, MatrixErrorsInFileOrderAcrossPieces) {
  TempDir dir;
  const std::string path = dir.file("bad.txt");
  std::vector<std::string> lines = matrixLines(60, 33);
  const auto rowAt = [&lines](std::size_t from, int row) {  // the line index of row `row` of the pose after `from`
    std::size_t i = from;
    while (lines[i] == "\n" || lines[i][0] == '#') ++i;
    return i + static_cast<std::size_t>(row);
  };
  const std::size_t late = rowAt(250, 0), last = rowAt(150, 3), early = rowAt(60, 1);
  lines[late] = "1 2 x 4\n";
  writeFile(path, joinLines(lines));
  expectErrorInPieces(openMatrix, path, {bytesOf(lines, 0, late) * 3 / 4, 100, 1},
                      path + ":" + std::to_string(late + 1) + ": ", "'x' is not a number");
  lines[last] = "0 0 0.5 1\n";  // a last row that is not 0 0 0 1, earlier
  writeFile(path, joinLines(lines));
  expectErrorInPieces(openMatrix, path, {5000, 100, 1}, path + ":" + std::to_string(last + 1) + ": ",
                      "last row of a 4x4 pose must be 0 0 0 1, found '0 0 0.5 1'");
  lines[early] = "1 2 3\n";
  writeFile(path, joinLines(lines));
  expectErrorInPieces(openMatrix, path, {5000, 100, 1}, path + ":" + std::to_string(early + 1) + ": ",
                      "expected 4 numbers (a row of a 4x4 matrix), found 3");
}

TEST(ParallelRead, MatrixFileEndingInsideAPoseNamesTheLastLine) {
  TempDir dir;
  const std::string path = dir.file("cut.txt");
  std::vector<std::string> lines = matrixLines(30, 34, false);
  lines.resize(lines.size() - 2);
  lines.push_back("# end\n");
  writeFile(path, joinLines(lines));
  expectErrorInPieces(openMatrix, path, {1, 100, 2000}, path + ":" + std::to_string(lines.size()) + ": ",
                      "file ends inside a 4x4 matrix (2 of its 4 rows)");
}

TEST(ParallelRead, MatrixMutatedFilesGiveTheSameOutcome) {
  TempDir dir;
  expectMutatedFilesAgree(openMatrix, dir.file("fuzz.txt"), 20261227, 10, [](std::mt19937_64& rng) {
    std::vector<std::string> lines = splitLines(matrixText(2 + static_cast<int>(rng() % 30), rng, rng() % 2 == 0));
    const std::uint64_t kind = rng() % 3;  // 0: as written (a pose breaks at any mutation)
    if (kind == 1) lines.insert(lines.begin() + static_cast<std::ptrdiff_t>(rng() % lines.size()), "0 0 0 1\n");
    return kind == 0 ? joinLines(lines) : mutate(joinLines(lines), rng);
  });
}

// ----------------------------------------------------------------- pose table

// The layouts of the table tests: a plain one, a Polhemus station log, clock
// columns with two tool groups, and clock text with a trigger column.
const char* const kTableLayouts[] = {
    "x,y,z,qx,qy,qz,qw",
    "station,x,y,z,azimuth,elevation,roll",
    "frame,hour,minute,second,ms,a:x,a:y,a:z,a:qw,a:qx,a:qy,a:qz,b:x,b:y,b:z,b:qw,b:qx,b:qy,b:qz",
    "time,x,y,z,qw,qx,qy,qz,trigger",
};

Open openTable(int kind) {
  return [kind](const std::string& path) -> std::unique_ptr<FrameSource> {
    TableOptions o;
    o.columns = kTableLayouts[kind];
    o.tool_name = "Pointer";
    return std::make_unique<TableReader>(path, o);
  };
}

// `rows` rows of layout `kind`: round-trip or short numbers, comments and
// blank lines, rows of a tool that is not seen (all zero, empty fields),
// stations that skip a frame or were not in the first one, a clock that
// passes midnight, clock text with and without a date.
std::string tableText(int kind, int rows, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const auto num = [&](double x) {
    char b[40];
    std::snprintf(b, sizeof b, u(rng) < 0 ? "%.17g" : "%.6g", x);
    return std::string(b);
  };
  const auto quat = [&](bool w_first) {
    double q[4] = {u(rng), u(rng), u(rng), u(rng)};
    const double n = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
    std::string out;
    for (int i = 0; i < 4; ++i) out += (i == 0 ? "" : ",") + num(q[(i + (w_first ? 0 : 1)) % 4] / n);
    return out;
  };
  std::string s = "# a pose table\n";
  // Clock text with a date runs from noon, else from two seconds before midnight.
  const bool dated = kind == 3 && rng() % 2 == 0;
  double clock = (dated ? 43200.0 : 86398.0) + u(rng);
  const char* const sep = kind == 1 ? " " : ",";
  for (int i = 0; i < rows; ++i) {
    const double r = u(rng);
    if (r < -0.9) s += "# note\n";
    if (r > 0.95) s += "\n";
    const std::string pos = num(100 * u(rng)) + sep + num(100 * u(rng)) + sep + num(-1000 + u(rng));
    switch (kind) {
      case 0:
        s += r < -0.85 ? "0,0,0,0,0,0,0" : pos + "," + quat(false);
        break;
      case 1: {
        const int station = r < -0.95 ? 7 : 1 + i % 3;  // 7: not in the first frame
        if (i > 3 && r > 0.85) continue;                // a station missing from a frame
        s += std::to_string(station) + " " + pos + " " + num(180 * u(rng)) + " " + num(90 * u(rng)) + " " +
             num(180 * u(rng));
        break;
      }
      case 2: {
        clock += 0.02 + 0.01 * u(rng);
        const double t = std::fmod(clock, 86400.0);
        char c[64];
        std::snprintf(c, sizeof c, "%d,%d,%d,%d,%d,", i, static_cast<int>(t / 3600), static_cast<int>(t / 60) % 60,
                      static_cast<int>(t) % 60, static_cast<int>((t - std::floor(t)) * 1000));
        s += c + pos + "," + quat(true) + ",";
        s += r < -0.7 ? ",,,,,," : r > 0.8 ? "0,0,0,0,0,0,0" : pos + "," + quat(true);
        break;
      }
      default: {
        clock += 0.02 + 0.01 * u(rng);
        const double t = std::fmod(clock, 86400.0);
        char c[64];
        std::snprintf(c, sizeof c, "%s%02d:%02d:%06.3f", dated ? "2026-12-24T" : "", static_cast<int>(t / 3600),
                      static_cast<int>(t / 60) % 60, std::fmod(t, 60.0));
        s += std::string(c) + "," + pos + "," + quat(true) + "," + (r > 0.5 ? "1" : "0");
        break;
      }
    }
    s += u(rng) < -0.9 ? "\r\n" : "\n";
  }
  return s;
}

std::vector<std::string> tableLines(int kind, int rows, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  return splitLines(tableText(kind, rows, rng));
}

TEST(ParallelRead, TableRowsAcrossPiecesComeOutWhole) {
  TempDir dir;
  const std::string path = dir.file("t.txt");
  for (int kind = 0; kind < 4; ++kind) {
    const std::vector<std::string> lines = tableLines(kind, 300, 40 + static_cast<std::uint64_t>(kind));
    writeFile(path, joinLines(lines));
    const Outcome alone =
        expectSameInParallel(openTable(kind), path, {1, 37, 200, 1000, 5000}, std::string(kTableLayouts[kind]));
    EXPECT_TRUE(alone.error.empty()) << alone.error;
    EXPECT_GT(alone.frames.size(), kind == 1 ? 50u : 250u) << kTableLayouts[kind];
  }
  // Known answers: the clock columns pass midnight and run on.
  const std::vector<std::string> lines = tableLines(2, 300, 42);
  writeFile(path, joinLines(lines));
  const Outcome clocked = readOutcome(openTable(2), path);
  ASSERT_EQ(clocked.frames.size(), 300u);
  EXPECT_GT(clocked.frames.back().timestamp_s, 86400.0);
  for (std::size_t i = 1; i < clocked.frames.size(); ++i)
    EXPECT_GT(clocked.frames[i].timestamp_s, clocked.frames[i - 1].timestamp_s) << i;
}

TEST(ParallelRead, TableErrorsInFileOrderAcrossPieces) {
  TempDir dir;
  const std::string path = dir.file("bad.txt");
  const Open open = openTable(2);
  std::vector<std::string> lines = tableLines(2, 200, 43);
  const auto dataAt = [](const std::vector<std::string>& in, std::size_t from) {  // the first data line from `from`
    std::size_t i = from;
    while (in[i] == "\n" || in[i][0] == '#') ++i;
    return i;
  };
  const std::size_t late = dataAt(lines, 180), backwards = dataAt(lines, 120), early = dataAt(lines, 60);
  lines[late] = "1,2,x\n";
  writeFile(path, joinLines(lines));
  expectErrorInPieces(open, path, {bytesOf(lines, 0, late) * 3 / 4, 100, 1},
                      path + ":" + std::to_string(late + 1) + ": ", "'x' is not a number");
  // The clock running back (the reader's own check, on its thread) before it.
  lines[backwards] = lines[dataAt(lines, 100)];  // half a second back
  writeFile(path, joinLines(lines));
  expectErrorInPieces(open, path, {5000, 100, 1}, path + ":" + std::to_string(backwards + 1) + ": ",
                      "the clock runs backwards");
  // A clock column that is no clock value, before that.
  std::string row = lines[early];
  row.replace(row.find(',') + 1, row.find(',', row.find(',') + 1) - row.find(',') - 1, "25");
  lines[early] = row;
  writeFile(path, joinLines(lines));
  expectErrorInPieces(open, path, {5000, 100, 1}, path + ":" + std::to_string(early + 1) + ": ",
                      "hour '25.000000' is not a clock value");
  // A station that is no whole number comes after the clock's own check of
  // its row, and after every row before it.
  std::vector<std::string> st = tableLines(1, 120, 44);
  const std::size_t at = dataAt(st, 90);
  st[at].replace(0, 1, "1.5");
  writeFile(path, joinLines(st));
  expectErrorInPieces(openTable(1), path, {5000, 100, 1}, path + ":" + std::to_string(at + 1) + ": ",
                      "station '1.500000' is not a whole number");
}

TEST(ParallelRead, TableCutLastLineUnknownStationsAndLongLines) {
  TempDir dir;
  const std::string path = dir.file("cut.txt");
  std::vector<std::string> lines = tableLines(1, 200, 45);
  std::string text = joinLines(lines) + "2 1.5 2.5";  // cut short: no newline, too few numbers
  writeFile(path, text);
  const Outcome alone = expectSameInParallel(openTable(1), path, {1, 100, 2000}, "cut last line");
  ASSERT_FALSE(alone.warnings.empty());
  EXPECT_EQ(alone.warnings.back(),
            path + ":" + std::to_string(lines.size() + 1) + ": the last line was cut off and is ignored");
  // An overlong line in a later piece, after every row before it.
  lines.insert(lines.begin() + 150, std::string(std::size_t{1} << 21, '1') + "\n");
  writeFile(path, joinLines(lines));
  expectErrorInPieces(openTable(1), path, {1000, 100000}, path + ":151: ", "line longer than 1 MiB");
  // A NUL byte after many pieces.
  lines.erase(lines.begin() + 150);
  ASSERT_GT(lines.size(), 171u);
  lines[170] = std::string("1 2 3\0 4 5 6\n", 13);
  writeFile(path, joinLines(lines));
  expectErrorInPieces(openTable(1), path, {1, 300}, path + ":171: ", "NUL byte");
}

TEST(ParallelRead, TablePiecesOfShortRowsAreParsedOnByTheReader) {
  // A piece holds more short rows than one parse keeps: the reader parses
  // the rest of it itself, with the same lines, errors and poses.
  TempDir dir;
  const std::string path = dir.file("short.txt");
  const Open open = [](const std::string& p) -> std::unique_ptr<FrameSource> {
    return std::make_unique<TableReader>(p, TableOptions("x,y,z,azimuth,elevation,roll"));
  };
  std::vector<std::string> lines;
  for (int i = 0; i < 100000; ++i) {
    lines.push_back(std::to_string(i % 10) + " " + std::to_string(i % 7) + " 0 " + std::to_string(i % 90) + " 0 0\n");
    if (i % 997 == 0) lines.push_back(i % 2 == 0 ? "# note\n" : "\n");
  }
  writeFile(path, joinLines(lines));
  const Outcome alone = expectSameInParallel(open, path, {250000, 1000000}, "short rows");
  EXPECT_EQ(alone.frames.size(), 100000u);
  const std::size_t late = lines.size() - 10;
  lines[late] = "1 2 3 x 5 6\n";
  writeFile(path, joinLines(lines));
  expectErrorInPieces(open, path, {250000, 1000000}, path + ":" + std::to_string(late + 1) + ": ",
                      "'x' is not a number");
  lines[late] = std::string(std::size_t{1} << 21, '1') + "\n";
  writeFile(path, joinLines(lines));
  expectErrorInPieces(open, path, {250000, 1000000}, path + ":" + std::to_string(late + 1) + ": ",
                      "line longer than 1 MiB");
}

// Not in the ThreadSanitizer pass (ParallelRead.*): it forks.
TEST(ParallelMemory, TablePiecesOfShortRowsStayBounded) {
  TempDir dir;
  const std::string path = dir.file("zeros.txt");
  // 9.6 MB of 12-byte rows, pieces of 1 MiB: every row kept as parsed
  // (216 bytes) would hold 19 MB a piece, 75 MB for the four in flight
  // (147 MB more than one thread, measured); one parse keeps 16 384 rows.
  std::string text;
  for (int i = 0; i < 800000; ++i) text += i % 2 == 0 ? "0 0 0 0 0 0\n" : "1 2 3 4 5 6\n";
  writeFile(path, text);
  const auto count = [](const std::string& file) {
    TableReader reader(file, TableOptions("x,y,z,azimuth,elevation,roll"));
    Frame f;
    std::size_t n = 0;
    while (reader.next(f)) ++n;
    return n;
  };
  const long pieces = childPeakKiB([&] {
    if (count(path) != 800000) throw std::runtime_error("frames lost");
  });
  const long alone = childPeakKiB([&] {
    const ParallelRead one_thread(kReadOnOneThread);
    (void)count(path);
  });
  ASSERT_GT(pieces, 0) << "the child failed";
  ASSERT_GT(alone, 0);
  std::printf("[ memory   ] 800 000 table rows of 12 bytes: peak %ld KiB in pieces, %ld KiB on one thread\n", pieces,
              alone);
  EXPECT_LT(pieces, alone + 64 * 1024);
}

TEST(ParallelRead, TableOf8MiBGoesThroughThePiecesByDefault) {
  TempDir dir;
  const std::string path = dir.file("large.txt");
  std::mt19937_64 rng(46);
  std::string text;
  while (text.size() <= (std::size_t{9} << 20)) text += tableText(0, 1000, rng);
  writeFile(path, text);
  const std::uint64_t before = detail::parallelChunksParsed();
  const Outcome pieces = readOutcome(openTable(0), path);
  EXPECT_GE(detail::parallelChunksParsed(), before + 8);  // about 1 MiB a piece
  EXPECT_TRUE(pieces.error.empty()) << pieces.error;
  const ParallelRead one_thread(kReadOnOneThread);
  expectSame(readOutcome(openTable(0), path), pieces, "9 MiB table, on one thread");
}

TEST(ParallelRead, TableMutatedFilesGiveTheSameOutcome) {
  TempDir dir;
  int kind = 0;
  expectMutatedFilesAgree([&kind](const std::string& path) { return openTable(kind)(path); }, dir.file("fuzz.txt"),
                          20261228, 10,
                          [&kind](std::mt19937_64& rng) {
                            kind = static_cast<int>(rng() % 4);
                            const std::string text = tableText(kind, 2 + static_cast<int>(rng() % 40), rng);
                            return rng() % 3 == 0 ? text : mutate(text, rng);
                          });
}

}  // namespace
}  // namespace pivotal::io
