// Digitizing cost against just reading the poses, on a 10⁷-frame in-memory
// stream (the target: sweep digitizing at most 1.5× the reading).
//
// The stream carries a pointer and a moving reference; each frame's poses
// come from a ring of 4096 precomputed poses, so the source costs what
// filling a frame costs. "read" pulls every frame through TipStream (the
// reference pairing included) and touches the pose; "sweep" runs the whole
// sweep stage into a cloud (speed filter, dwell suppression, 0.5 mm
// spacing: the tip moves 0.05 mm a frame, so about 10⁶ points are kept);
// "landmarks" runs landmark mode. $PIVOTAL_BENCH_FRAMES overrides 10⁷.
// Two controls: reading the poses a batch of 64 at a time, as digitizeSweep
// reads them (so that the batching is not what makes the ratio), and the
// sweep with transparent huge pages disabled for the process
// (PR_SET_THP_DISABLE), which is what a kernel without them gives.

#include <benchmark/benchmark.h>
#include <sys/prctl.h>

#include <cmath>
#include <cstdlib>
#include <memory>
#include <vector>

#include "pivotal/digitize/digitize.h"

namespace {

using namespace pivotal;

std::int64_t frameCount() {
  const char* env = std::getenv("PIVOTAL_BENCH_FRAMES");
  const double n = env != nullptr ? std::atof(env) : 1e7;
  return static_cast<std::int64_t>(n > 0 ? n : 1e7);
}

class RingSource final : public io::FrameSource {
 public:
  RingSource(std::int64_t frames, const std::vector<Pose>& tool, const std::vector<Pose>& ref)
      : frames_(frames), tool_(tool), ref_(ref) {}
  [[nodiscard]] const std::vector<std::string>& tools() const override { return names_; }
  bool next(io::Frame& f) override {
    if (at_ >= frames_) return false;
    const std::size_t k = static_cast<std::size_t>(at_) % tool_.size();
    f.tools.resize(2);
    f.index = at_;
    f.timestamp_s = 0.01 * static_cast<double>(at_);
    f.tools[0] = {tool_[k], PoseStatus::kOk};
    f.tools[1] = {ref_[k], PoseStatus::kOk};
    ++at_;
    return true;
  }
  [[nodiscard]] std::string describe() const override { return "ring"; }

 private:
  std::int64_t frames_;
  std::int64_t at_ = 0;
  const std::vector<Pose>& tool_;
  const std::vector<Pose>& ref_;
  std::vector<std::string> names_{"StylusToTracker", "ReferenceToTracker"};
};

struct Ring {
  std::vector<Pose> tool, ref;
  Ring() {
    const Eigen::Vector3d p(-12, 3, -158);
    for (int i = 0; i < 4096; ++i) {
      const double s = 0.05 * i;  // mm along a meander in the reference frame
      Pose r = Pose::Identity();
      r.linear() = Eigen::AngleAxisd(0.3 + 1e-4 * i, Eigen::Vector3d(0, 0.6, 0.8)).toRotationMatrix();
      r.translation() = Eigen::Vector3d(100 + 1e-3 * i, -50, -900);
      Pose ref_from_tool = Pose::Identity();
      ref_from_tool.linear() = Eigen::AngleAxisd(0.2 * std::sin(0.01 * i), Eigen::Vector3d::UnitX()).toRotationMatrix();
      const Eigen::Vector3d g(s, 20.0 * std::sin(0.02 * s), 0.0);
      ref_from_tool.translation() = g - ref_from_tool.linear() * p;
      tool.push_back(Pose(r * ref_from_tool));
      ref.push_back(r);
    }
  }
};

const Ring& ring() {
  static const Ring r;
  return r;
}

io::ToolCalibration tool() {
  io::ToolCalibration t;
  t.tip_offset_mm = Eigen::Vector3d(-12, 3, -158);
  return t;
}

void BM_ReadPoses(benchmark::State& state) {
  const std::int64_t n = frameCount();
  for (auto _ : state) {
    pipeline::TipStream s(std::make_unique<RingSource>(n, ring().tool, ring().ref), "Stylus", "Reference", {});
    pipeline::PairedPose p;
    double sum = 0.0;
    while (s.next(p)) sum += p.frame_from_tool.translation().x();
    benchmark::DoNotOptimize(sum);
  }
  state.counters["frames/s"] =
      benchmark::Counter(static_cast<double>(n), benchmark::Counter::kIsIterationInvariantRate);
}

void BM_ReadPosesBatched(benchmark::State& state) {
  const std::int64_t n = frameCount();
  for (auto _ : state) {
    pipeline::TipStream s(std::make_unique<RingSource>(n, ring().tool, ring().ref), "Stylus", "Reference", {});
    std::vector<pipeline::PairedPose> batch(64);
    double sum = 0.0;
    for (std::size_t k = batch.size(); k == batch.size();) {
      k = 0;
      while (k < batch.size() && s.next(batch[k])) ++k;
      for (std::size_t i = 0; i < k; ++i) sum += batch[i].frame_from_tool.translation().x();
    }
    benchmark::DoNotOptimize(sum);
  }
  state.counters["frames/s"] =
      benchmark::Counter(static_cast<double>(n), benchmark::Counter::kIsIterationInvariantRate);
}

void BM_DigitizeSweep(benchmark::State& state) {
  const std::int64_t n = frameCount();
  const bool no_huge_pages = state.range(0) == 0;
  if (no_huge_pages && ::prctl(PR_SET_THP_DISABLE, 1, 0, 0, 0) != 0) state.SkipWithError("PR_SET_THP_DISABLE failed");
  std::size_t kept = 0;
  for (auto _ : state) {
    pipeline::TipStream s(std::make_unique<RingSource>(n, ring().tool, ring().ref), "Stylus", "Reference", {});
    const pipeline::SweepResult r = pipeline::digitizeSweep(s, tool(), {});
    kept = r.points.size();
    benchmark::DoNotOptimize(r.points.data());
  }
  state.counters["frames/s"] =
      benchmark::Counter(static_cast<double>(n), benchmark::Counter::kIsIterationInvariantRate);
  state.counters["points"] = static_cast<double>(kept);
  if (no_huge_pages) ::prctl(PR_SET_THP_DISABLE, 0, 0, 0, 0);
}

void BM_DigitizeLandmarks(benchmark::State& state) {
  const std::int64_t n = frameCount() / 10;  // landmark sessions keep their frames in memory
  for (auto _ : state) {
    pipeline::TipStream s(std::make_unique<RingSource>(n, ring().tool, ring().ref), "Stylus", "Reference", {});
    const pipeline::LandmarkResult r = pipeline::digitizeLandmarks(s, tool(), {});
    benchmark::DoNotOptimize(r.landmarks.data());
  }
  state.counters["frames/s"] =
      benchmark::Counter(static_cast<double>(n), benchmark::Counter::kIsIterationInvariantRate);
}

BENCHMARK(BM_ReadPoses)->Unit(benchmark::kMillisecond)->Iterations(3);
BENCHMARK(BM_ReadPosesBatched)->Unit(benchmark::kMillisecond)->Iterations(3);
BENCHMARK(BM_DigitizeSweep)->Unit(benchmark::kMillisecond)->Iterations(3)->Arg(1)->ArgName("huge_pages");
BENCHMARK(BM_DigitizeSweep)->Unit(benchmark::kMillisecond)->Iterations(3)->Arg(0)->ArgName("huge_pages");
BENCHMARK(BM_DigitizeLandmarks)->Unit(benchmark::kMillisecond)->Iterations(3);

}  // namespace

BENCHMARK_MAIN();
