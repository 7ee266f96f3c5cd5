// pivotal record SOURCE [--tool NAME] [--reference NAME] [--max-frames N] [--duration S] -o recording.igs.mha
#include <atomic>
#include <csignal>
#include <cstdlib>
#include <iostream>
#include <string>

#include <CLI/CLI.hpp>

#include "cli_common.h"
#include "pivotal/io/atomic_file.h"
#include "pivotal/io/open_source.h"
#include "pivotal/pipeline/record.h"

namespace pivotal::app {
namespace {

// Signals seen so far; the handler only counts (async-signal-safe), the
// recording loop reads the counts between frames (DESIGN.md, "User-facing
// contract": first Ctrl-C finishes, a second one or SIGTERM aborts).
volatile std::sig_atomic_t g_interrupts = 0;
volatile std::sig_atomic_t g_terminated = 0;
// Also handed to the source (SourceSpec::stop), so that a live source waiting
// for a message ends its stream instead of blocking the stop.
std::atomic<bool> g_stop{false};

extern "C" void onSignal(int signal) {
  g_stop.store(true);
  if (signal == SIGTERM) {
    g_terminated = 1;
  } else if (g_interrupts < 2) {
    g_interrupts = static_cast<std::sig_atomic_t>(g_interrupts + 1);
  }
}

void installHandlers() {
  struct sigaction action {};
  action.sa_handler = onSignal;
  sigemptyset(&action.sa_mask);
  action.sa_flags = 0;  // no SA_RESTART: a blocking read in a live source returns EINTR
  sigaction(SIGINT, &action, nullptr);
  sigaction(SIGTERM, &action, nullptr);
}

// Test hook: PIVOTAL_TEST_RAISE_AFTER_FRAMES=N raises the signals listed in
// PIVOTAL_TEST_RAISE (INT, INT,INT or TERM; default INT) once N frames are
// written, so that the tests exercise the real handlers at a known point.
struct RaiseHook {
  std::int64_t after = -1;
  std::string signals = "INT";
  bool done = false;

  RaiseHook() {
    if (const char* n = std::getenv("PIVOTAL_TEST_RAISE_AFTER_FRAMES")) after = std::atoll(n);
    if (const char* s = std::getenv("PIVOTAL_TEST_RAISE")) signals = s;
  }
  void check(std::int64_t frames) {
    if (done || after < 0 || frames < after) return;
    done = true;
    std::size_t at = 0;
    while (at <= signals.size()) {
      const std::size_t comma = signals.find(',', at);
      const std::string name = signals.substr(at, comma == std::string::npos ? std::string::npos : comma - at);
      std::raise(name == "TERM" ? SIGTERM : SIGINT);
      if (comma == std::string::npos) break;
      at = comma + 1;
    }
  }
};

}  // namespace

int RunRecord(int argc, char** argv) {
  CLI::App app{"Records any source (a file, or a live stream) into a PLUS sequence metafile that PLUS and 3D "
               "Slicer read: every tool, or one pose (--tool, optionally --reference). Writes as it goes and "
               "flushes every second; Ctrl-C stops and closes the file (exit 0), a second Ctrl-C or SIGTERM "
               "stops at once keeping what was written (exit 130 / 143).",
               "pivotal record"};
  io::SourceSpec spec;
  pipeline::RecordOptions opt;
  app.add_option("source", spec.path, "PLUS .igs.mha/.seq.mha/.mhd/.seq.nrrd, NDI Track .csv, a pose table, 4x4 matrices, or igtl://HOST:PORT (live)")
      ->required();
  app.add_option("--format", spec.format, "auto|plus|nrrd|ndi|table|matrix")
      ->capture_default_str();
  app.add_option("--columns", spec.columns, "table layout, e.g. x,y,z,qx,qy,qz,qw or station,x,y,z,az,el,roll");
  app.add_option("--units", spec.units, "position units of a table: mm|cm|m|in (default mm; Polhemus layouts in)");
  app.add_option("--tool", opt.tool, "record only this tool's pose (Stylus reads StylusToTracker), or an exact name");
  app.add_option("--reference", opt.reference, "with --tool: express the pose in this tool's frame");
  app.add_option("--max-frames", opt.max_frames, "stop after N frames (0: no limit)")->check(CLI::NonNegativeNumber);
  app.add_option("--duration", opt.duration_s, "stop after S seconds of source time or wall time (0: no limit)")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--max-skew-ms", spec.max_skew_ms, "live sources: pair poses within this time")->capture_default_str();
  app.add_option("--idle-timeout", spec.idle_timeout_s, "live sources: stop after S seconds without a message (0: wait)");
  app.add_option("--connect-timeout", spec.connect_timeout_s, "live sources: keep retrying a server for S seconds")
      ->capture_default_str();
  app.add_option("-o,--output", opt.output, "recording to write (.igs.mha or .seq.mha)")->required();
  app.add_flag("-q,--quiet", "no summary on stderr");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? kExitOk : kExitBadInput;
  }
  return guarded("record", [&]() -> int {
    const std::string ext = io::outputExtension(opt.output);
    if (ext != ".igs.mha" && ext != ".seq.mha" && ext != ".mha")
      throw std::invalid_argument("-o " + opt.output + ": a PLUS sequence metafile must end in .igs.mha, .seq.mha or .mha");
    const bool quiet = app.count("--quiet") > 0;
    // The same limits go to the source: a live one then stops by itself.
    if (!opt.tool.empty()) spec.live_tools.push_back(opt.tool);
    if (!opt.tool.empty() && !opt.reference.empty()) spec.live_tools.push_back(opt.reference);
    spec.max_frames = opt.max_frames;
    spec.duration_s = opt.duration_s;
    spec.stop = &g_stop;
    installHandlers();
    std::string picked;
    auto source = io::openSource(spec, &picked);
    if (!quiet) std::cerr << "pivotal record: reading " << source->describe() << (picked.empty() ? "" : " — " + picked) << "\n";
    RaiseHook hook;
    const pipeline::RecordResult r = pipeline::recordSource(std::move(source), opt, [&hook](std::int64_t frames) {
      hook.check(frames);
      if (g_terminated != 0 || g_interrupts >= 2) return pipeline::StopRequest::kAbort;
      if (g_interrupts == 1) return pipeline::StopRequest::kFinish;
      return pipeline::StopRequest::kNone;
    });
    if (!quiet) {
      for (const std::string& w : r.warnings) std::cerr << "pivotal record: warning: " << w << "\n";
      std::string poses;
      for (const std::string& p : r.poses) poses += (poses.empty() ? "" : ", ") + p;
      std::cerr << "pivotal record: wrote " << r.frames << " frames (" << r.frames_invalid
                << " with a pose not OK) of " << poses << " to " << opt.output << "; stopped by " << r.stopped_by
                << "\n";
    }
    if (!r.aborted) return kExitOk;
    return g_terminated != 0 ? 128 + SIGTERM : 128 + SIGINT;
  });
}

}  // namespace pivotal::app
