// Reading speed of the frame sources next to `wc -l` on the same files.
//
// Generates, once per run, two PLUS sequence metafiles (pivotal's writer:
// round-trip digits; PLUS's style: 6 digits), a pose table and a 4x4 matrix
// file of about $PIVOTAL_BENCH_MB megabytes each (default 100) in a
// temporary folder, then reads each through openSource; also an NDI
// Track CSV export (3 tools, 4 markers each) and a PLUS .seq.nrrd. Every reader
// benchmark reports MB/s, frames/s and `vs_wc`: the time `wc -l` takes on the
// same file (best of 3, timed right after the reading, as the machine's speed
// drifts) divided by the reader's mean time (the target is >= 0.25). Each
// reader runs twice: as it reads a large file (two worker threads, 1 MiB
// pieces) and, in the `OneThread` rows, with its parallel parse turned off
// (io::setParallelReadForTesting(io::kReadOnOneThread)), side by side.
// $PIVOTAL_BENCH_DIR, when set, names a folder where the files are kept (and
// reused when present) instead of a temporary one, e.g. for profiling.

#include <benchmark/benchmark.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <random>
#include <string>

#include "pivotal/io/open_source.h"
#include "pivotal/io/plus_writer.h"

namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

double targetBytes() {
  const char* env = std::getenv("PIVOTAL_BENCH_MB");
  const double mb = env != nullptr ? std::atof(env) : 100.0;
  return (mb > 0.0 ? mb : 100.0) * 1e6;
}

pivotal::Pose randomPose(std::mt19937_64& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  std::uniform_real_distribution<double> u(-300.0, 300.0);
  pivotal::Pose pose = pivotal::Pose::Identity();
  pose.linear() = Eigen::Quaterniond(n(rng), n(rng), n(rng), n(rng)).normalized().toRotationMatrix();
  pose.translation() = Eigen::Vector3d(u(rng), u(rng), u(rng) - 1000.0);
  return pose;
}

// Two tools with statuses (about 5% INVALID) and timestamps, as PLUS records
// them; written by pivotal's own writer (numbers in shortest round-trip form).
void writePlus(const std::string& path, double bytes) {
  std::mt19937_64 rng(7);
  pivotal::io::PlusSequenceWriter writer(path, {"ReferenceToTracker", "StylusToTracker"});
  pivotal::io::Frame frame;
  frame.tools.resize(2);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (std::int64_t i = 0;; ++i) {
    frame.timestamp_s = 1700000000.0 + 0.02 * static_cast<double>(i);
    for (auto& tool : frame.tools) {
      tool.tracker_from_tool = randomPose(rng);
      tool.status = u(rng) < 0.05 ? pivotal::PoseStatus::kInvalid : pivotal::PoseStatus::kOk;
    }
    writer.write(frame);
    if (i % 1024 == 0 && static_cast<double>(fs::file_size(path)) >= bytes) break;
    if (i % 1024 == 0) writer.flush();
  }
  writer.close();
}

// The same with 6 significant digits and the FrameNumber and
// UnfilteredTimestamp fields, in the style of PLUS's own tracker buffers
// (data/plus/WaterTankBottomTranslationTrackerBuffer-trimmed.igs.mha).
void writePlusShort(const std::string& path, double bytes) {
  std::mt19937_64 rng(10);
  std::FILE* f = std::fopen(path.c_str(), "wb");
  std::fprintf(f,
               "ObjectType = Image\nNDims = 3\nAnatomicalOrientation = RAI\nBinaryData = True\n"
               "BinaryDataByteOrderMSB = False\nCenterOfRotation = 0 0 0\nCompressedData = False\n"
               "DimSize = 0 0 0              \nKinds = domain domain list\nElementSpacing = 1 1 1\n"
               "ElementType = MET_OTHER\nOffset = 0 0 0\nTransformMatrix = 1 0 0 0 1 0 0 0 1\n");
  double written = 0.0;
  for (long i = 0; written < bytes; ++i) {
    written += std::fprintf(f, "Seq_Frame%04ld_FrameNumber = %ld\n", i, 332203 + i);
    for (const char* tool : {"Reference", "Stylus"}) {
      const Eigen::Matrix4d m = randomPose(rng).matrix();
      written += std::fprintf(f, "Seq_Frame%04ld_%sToTrackerTransform =", i, tool);
      for (int k = 0; k < 16; ++k) written += std::fprintf(f, " %g", m(k / 4, k % 4));
      written += std::fprintf(f, "\nSeq_Frame%04ld_%sToTrackerTransformStatus = %s\n", i, tool,
                              i % 20 == 0 ? "INVALID" : "OK");
    }
    written += std::fprintf(f,
                            "Seq_Frame%04ld_Timestamp = %.6f\nSeq_Frame%04ld_UnfilteredTimestamp = %.6f\n"
                            "Seq_Frame%04ld_ImageStatus = INVALID\n",
                            i, 7415.68 + 0.02 * static_cast<double>(i), i, 7415.68 + 0.02 * static_cast<double>(i), i);
  }
  std::fprintf(f, "ElementDataFile = LOCAL\n");
  std::fclose(f);
}

// x y z qx qy qz qw in the style of data/lsqrrecipes: %.16e, tabs, CRLF.
void writeTable(const std::string& path, double bytes) {
  std::mt19937_64 rng(8);
  std::FILE* f = std::fopen(path.c_str(), "wb");
  std::normal_distribution<double> n(0.0, 1.0);
  double written = 0.0;
  while (written < bytes) {
    const Eigen::Quaterniond q = Eigen::Quaterniond(n(rng), n(rng), n(rng), n(rng)).normalized();
    const int len = std::fprintf(f, " %.16e\t %.16e\t %.16e\t %.16e\t %.16e\t %.16e\t %.16e\t\r\n", 100.0 * n(rng),
                                 100.0 * n(rng), -1000.0 + n(rng), q.x(), q.y(), q.z(), q.w());
    written += len;
  }
  std::fclose(f);
}

// Consecutive 4x4 matrices with 9 significant digits, a blank line between.
void writeMatrices(const std::string& path, double bytes) {
  std::mt19937_64 rng(9);
  std::FILE* f = std::fopen(path.c_str(), "wb");
  double written = 0.0;
  while (written < bytes) {
    const Eigen::Matrix4d m = randomPose(rng).matrix();
    for (int r = 0; r < 4; ++r) written += std::fprintf(f, "%.9g %.9g %.9g %.9g\n", m(r, 0), m(r, 1), m(r, 2), m(r, 3));
    written += std::fprintf(f, "\n");
  }
  std::fclose(f);
}

// An NDI Track CSV export: 3 tools with 4 markers each, about 5% of the
// poses missing (sentinel values), quaternions with 7 decimals as NDI writes.
void writeNdi(const std::string& path, double bytes) {
  std::mt19937_64 rng(11);
  std::FILE* f = std::fopen(path.c_str(), "wb");
  std::fprintf(f,
               "Tools,Port 0x01: Probe s/n:3E4C880C,Frame,Time [sec],Face,State,Q0,Qx,Qy,Qz,Tx,Ty,Tz,Error,"
               "Markers,State,Tx,Ty,Tz,State,Tx,Ty,Tz,State,Tx,Ty,Tz,State,Tx,Ty,Tz\n");
  const char* labels[3] = {"Port 0x01: Probe s/n:3E4C880C", "Port 0x02: Reference s/n:3E4C8811",
                           "Port 0x03: Pointer s/n:3E4C8812"};
  std::uniform_real_distribution<double> u(0.0, 1.0);
  double written = 0.0;
  for (long i = 0; written < bytes; ++i) {
    written += std::fprintf(f, "3");
    const double t = 1778067471.318767388 + static_cast<double>(i) / 60.0;
    for (const char* label : labels) {
      if (u(rng) < 0.05) {
        written += std::fprintf(f,
                                ",%s,%ld,%.9f,0,Missing,-3.697314E28,-3.697314E28,-3.697314E28,-3.697314E28,"
                                "-3.697314E28,-3.697314E28,-3.697314E28,0,4",
                                label, 650512279 + i, t);
        for (int m = 0; m < 4; ++m) written += std::fprintf(f, ",Missing,,,");
        continue;
      }
      const pivotal::Pose pose = randomPose(rng);
      const Eigen::Quaterniond q(pose.linear());
      const Eigen::Vector3d x = pose.translation();
      written += std::fprintf(f, ",%s,%ld,%.9f,1,OK,%.7f,%.7f,%.7f,%.7f,%.2f,%.2f,%.2f,0.1234,4", label, 650512279 + i,
                              t, q.w(), q.x(), q.y(), q.z(), x.x(), x.y(), x.z());
      for (int m = 0; m < 4; ++m)
        written += std::fprintf(f, ",OK,%.2f,%.2f,%.2f", x.x() + 10.0 * m, x.y() - 5.0 * m, x.z() + 2.0 * m);
    }
    written += std::fprintf(f, "\n");
  }
  std::fclose(f);
}

// A PLUS .seq.nrrd: the frame fields of writePlusShort as `key:=value` header
// lines, then a blank line and (gzip) image bytes that the reader never reads.
void writeNrrd(const std::string& path, double bytes) {
  std::mt19937_64 rng(12);
  std::FILE* f = std::fopen(path.c_str(), "wb");
  std::fprintf(f,
               "NRRD0004\ntype: unsigned char\ndimension: 3\nsizes: 1 1 0\nkinds: domain domain list\n"
               "encoding: gzip\n");
  double written = 0.0;
  for (long i = 0; written < bytes; ++i) {
    for (const char* tool : {"Reference", "Stylus"}) {
      const Eigen::Matrix4d m = randomPose(rng).matrix();
      written += std::fprintf(f, "Seq_Frame%04ld_%sToTrackerTransform:=", i, tool);
      for (int k = 0; k < 16; ++k) written += std::fprintf(f, k == 0 ? "%g" : " %g", m(k / 4, k % 4));
      written +=
          std::fprintf(f, "\nSeq_Frame%04ld_%sToTrackerTransformStatus:=%s\n", i, tool, i % 20 == 0 ? "INVALID" : "OK");
    }
    written += std::fprintf(f, "Seq_Frame%04ld_Timestamp:=%.6f\n", i, 7415.68 + 0.02 * static_cast<double>(i));
  }
  std::fprintf(f, "\n\x1f\x8b\x08");
  std::fclose(f);
}

struct BenchFile {
  std::string path;
  std::string columns;
  double bytes = 0.0;
};

double timeWc(const std::string& path) {
  const std::string cmd = "wc -l '" + path + "' > /dev/null";
  double best = 1e30;
  for (int i = 0; i < 4; ++i) {  // the first run also warms the page cache
    const auto t0 = Clock::now();
    if (std::system(cmd.c_str()) != 0) std::fprintf(stderr, "wc -l failed on %s\n", path.c_str());
    const double s = std::chrono::duration<double>(Clock::now() - t0).count();
    if (i > 0) best = std::min(best, s);
  }
  return best;
}

// The generated files, made on first use and removed at exit.
class Corpus {
 public:
  static Corpus& get() {
    static Corpus corpus;
    return corpus;
  }
  BenchFile plus, plus_short, table, matrix, ndi, nrrd;

 private:
  Corpus() {
    const char* keep = std::getenv("PIVOTAL_BENCH_DIR");
    keep_ = keep != nullptr && *keep != '\0';
    dir_ = keep_ ? fs::path(keep) : fs::temp_directory_path() / ("pivotal_bench_io_" + std::to_string(::getpid()));
    fs::create_directories(dir_);
    const double bytes = targetBytes();
    plus.path = (dir_ / "sequence.igs.mha").string();
    plus_short.path = (dir_ / "sequence6.igs.mha").string();
    table.path = (dir_ / "poses.txt").string();
    table.columns = "x,y,z,qx,qy,qz,qw";
    matrix.path = (dir_ / "matrices.txt").string();
    if (!keep_ || !fs::exists(plus.path)) writePlus(plus.path, bytes);
    if (!keep_ || !fs::exists(plus_short.path)) writePlusShort(plus_short.path, bytes);
    if (!keep_ || !fs::exists(table.path)) writeTable(table.path, bytes);
    if (!keep_ || !fs::exists(matrix.path)) writeMatrices(matrix.path, bytes);
    ndi.path = (dir_ / "track.csv").string();
    nrrd.path = (dir_ / "sequence.seq.nrrd").string();
    if (!keep_ || !fs::exists(ndi.path)) writeNdi(ndi.path, bytes);
    if (!keep_ || !fs::exists(nrrd.path)) writeNrrd(nrrd.path, bytes);
    for (BenchFile* f : {&plus, &plus_short, &table, &matrix, &ndi, &nrrd})
      f->bytes = static_cast<double>(fs::file_size(f->path));
  }
  ~Corpus() {
    std::error_code ec;
    if (!keep_) fs::remove_all(dir_, ec);
  }
  fs::path dir_;
  bool keep_ = false;
};

void readAll(benchmark::State& state, const BenchFile& file, bool one_thread = false) {
  pivotal::io::setParallelReadForTesting(one_thread ? pivotal::io::kReadOnOneThread : 0);
  pivotal::io::SourceSpec spec;
  spec.path = file.path;
  spec.columns = file.columns;
  std::int64_t frames = 0;
  double seconds = 0.0;
  for (auto _ : state) {
    const auto t0 = Clock::now();
    auto source = pivotal::io::openSource(spec);
    pivotal::io::Frame frame;
    std::int64_t n = 0;
    while (source->next(frame)) ++n;
    benchmark::DoNotOptimize(frame);
    seconds += std::chrono::duration<double>(Clock::now() - t0).count();
    frames = n;
  }
  pivotal::io::setParallelReadForTesting(0);
  const double wc_s = timeWc(file.path);
  const auto iterations = static_cast<double>(state.iterations());
  state.SetBytesProcessed(static_cast<std::int64_t>(file.bytes * iterations));
  state.counters["frames/s"] =
      benchmark::Counter(static_cast<double>(frames) * iterations, benchmark::Counter::kIsRate);
  state.counters["frames"] = static_cast<double>(frames);
  state.counters["wc_MB/s"] = file.bytes / wc_s / 1e6;
  state.counters["vs_wc"] = wc_s / (seconds / iterations);
}

void runWc(benchmark::State& state, const BenchFile& file) {
  const std::string cmd = "wc -l '" + file.path + "' > /dev/null";
  for (auto _ : state)
    if (std::system(cmd.c_str()) != 0) state.SkipWithError("wc -l failed");
  state.SetBytesProcessed(static_cast<std::int64_t>(file.bytes * static_cast<double>(state.iterations())));
}

void BM_PlusRead(benchmark::State& state) { readAll(state, Corpus::get().plus); }
void BM_PlusReadOneThread(benchmark::State& state) { readAll(state, Corpus::get().plus, true); }
void BM_PlusWcL(benchmark::State& state) { runWc(state, Corpus::get().plus); }
void BM_PlusShortRead(benchmark::State& state) { readAll(state, Corpus::get().plus_short); }
void BM_PlusShortReadOneThread(benchmark::State& state) { readAll(state, Corpus::get().plus_short, true); }
void BM_PlusShortWcL(benchmark::State& state) { runWc(state, Corpus::get().plus_short); }
void BM_TableRead(benchmark::State& state) { readAll(state, Corpus::get().table); }
void BM_TableReadOneThread(benchmark::State& state) { readAll(state, Corpus::get().table, true); }
void BM_TableWcL(benchmark::State& state) { runWc(state, Corpus::get().table); }
void BM_MatrixRead(benchmark::State& state) { readAll(state, Corpus::get().matrix); }
void BM_MatrixReadOneThread(benchmark::State& state) { readAll(state, Corpus::get().matrix, true); }
void BM_MatrixWcL(benchmark::State& state) { runWc(state, Corpus::get().matrix); }
void BM_NdiCsvRead(benchmark::State& state) { readAll(state, Corpus::get().ndi); }
void BM_NdiCsvReadOneThread(benchmark::State& state) { readAll(state, Corpus::get().ndi, true); }
void BM_NdiCsvWcL(benchmark::State& state) { runWc(state, Corpus::get().ndi); }
void BM_NrrdRead(benchmark::State& state) { readAll(state, Corpus::get().nrrd); }
void BM_NrrdReadOneThread(benchmark::State& state) { readAll(state, Corpus::get().nrrd, true); }
void BM_NrrdWcL(benchmark::State& state) { runWc(state, Corpus::get().nrrd); }

BENCHMARK(BM_PlusRead)->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(2.0);
BENCHMARK(BM_PlusReadOneThread)->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(2.0);
BENCHMARK(BM_PlusWcL)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_PlusShortRead)->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(2.0);
BENCHMARK(BM_PlusShortReadOneThread)->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(2.0);
BENCHMARK(BM_PlusShortWcL)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_TableRead)->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(2.0);
BENCHMARK(BM_TableReadOneThread)->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(2.0);
BENCHMARK(BM_TableWcL)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_MatrixRead)->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(2.0);
BENCHMARK(BM_MatrixReadOneThread)->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(2.0);
BENCHMARK(BM_MatrixWcL)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_NdiCsvRead)->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(2.0);
BENCHMARK(BM_NdiCsvReadOneThread)->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(2.0);
BENCHMARK(BM_NdiCsvWcL)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_NrrdRead)->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(2.0);
BENCHMARK(BM_NrrdReadOneThread)->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(2.0);
BENCHMARK(BM_NrrdWcL)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
