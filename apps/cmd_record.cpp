// pivotal record SOURCE [--tool NAME] [--reference NAME] [--max-frames N] [--duration S] -o recording.igs.mha
#include <CLI/CLI.hpp>
#include <iostream>
#include <string>

#include "cli_common.h"
#include "live_signals.h"
#include "pivotal/cal/names.h"
#include "pivotal/io/atomic_file.h"
#include "pivotal/io/open_source.h"
#include "pivotal/io/record.h"
#include "source_options.h"

namespace pivotal::app {
namespace {}  // namespace

int RunRecord(int argc, char** argv) {
  CLI::App app{
      "Records any source (a file, or a live stream) into a PLUS sequence metafile that PLUS and 3D "
      "Slicer read: every tool, or one pose (--tool, optionally --reference). Writes as it goes and "
      "flushes every second; Ctrl-C stops and closes the file (exit 0), a second Ctrl-C or SIGTERM "
      "stops at once keeping what was written (exit 130 / 143).",
      "pivotal record"};
  io::SourceSpec spec;
  io::RecordOptions opt;
  app.add_option("source", spec.path,
                 "PLUS .igs.mha/.seq.mha/.mhd/.seq.nrrd, NDI Track .csv, a pose table, 4x4 matrices, or "
                 "igtl://HOST:PORT (live)")
      ->required();
  // Any case, and "igtl" for a live address (io::parseSourceFormat), once the source is known.
  std::string format = io::toString(spec.format);
  app.add_option("--format", format, cal::joinNames(io::sourceFormatNames(), "|", "|"))->capture_default_str();
  app.add_option("--columns", spec.columns, "table layout, e.g. x,y,z,qx,qy,qz,qw or station,x,y,z,az,el,roll");
  addUnitsOption(app, spec);
  addTableOptions(app, spec);
  app.add_option("--tool", opt.tool, "record only this tool's pose (Stylus reads StylusToTracker), or an exact name");
  app.add_option("--reference", opt.reference, "with --tool: express the pose in this tool's frame");
  app.add_option("--max-frames", opt.max_frames, "stop after N frames (0: no limit)")->check(nonNegativeNumber());
  app.add_option("--duration", opt.duration_s, "stop after S seconds of source time or wall time (0: no limit)")
      ->check(nonNegativeNumber());
  app.add_option("--max-skew-ms", spec.max_skew_ms, "live sources: pair poses within this time")->capture_default_str();
  app.add_option("--idle-timeout", spec.idle_timeout_s,
                 "live sources: stop after S seconds without a complete message for the tool (0: wait)");
  app.add_option("--connect-timeout", spec.connect_timeout_s, "live sources: keep retrying a server for S seconds")
      ->capture_default_str();
  app.add_option("-o,--output", opt.output, "recording to write (.igs.mha or .seq.mha)")->required();
  app.add_flag("-q,--quiet", "no summary on stderr");
  if (const auto code = parseCommandLine(app, "record", argc, argv)) return *code;
  return guarded("record", [&]() -> int {
    refuseOutputsOverInputs({{"source", spec.path}},
                            {{"-o", opt.output}, {"-o's unfinished recording", io::recordPartialPath(opt.output)}});
    const std::string ext = io::outputExtension(opt.output);
    if (ext != ".igs.mha" && ext != ".seq.mha" && ext != ".mha")
      throw UsageError("-o " + opt.output + ": a PLUS sequence metafile must end in .igs.mha, .seq.mha or .mha");
    // Before the source is opened (a live one connects): what an unfinished
    // capture left under this output's .partial name is never replaced.
    io::checkNoPartialRecording(opt.output);
    spec.format = io::parseSourceFormat(format, spec.path);
    const bool quiet = app.count("--quiet") > 0;
    // The same limits go to the source: a live one then stops by itself.
    if (!opt.tool.empty()) spec.live_tools.push_back(opt.tool);
    if (!opt.tool.empty() && !opt.reference.empty()) spec.live_tools.push_back(opt.reference);
    spec.max_frames = opt.max_frames;
    spec.duration_s = opt.duration_s;
    spec.stop = liveStopFlag();
    installLiveSignalHandlers();
    std::string picked;
    auto source = io::openSource(spec, &picked);
    if (!quiet)
      std::cerr << "pivotal record: reading " << source->describe() << (picked.empty() ? "" : " — " + picked) << "\n";
    SignalTestHook hook;
    const io::RecordResult r = io::recordSource(std::move(source), opt, [&hook](std::int64_t frames) {
      hook.check(frames);
      if (liveAbortCode() != 0) return io::StopRequest::kAbort;
      if (liveStopFlag()->load()) return io::StopRequest::kFinish;
      return io::StopRequest::kNone;
    });
    if (!quiet) {
      for (const std::string& w : r.warnings) std::cerr << "pivotal record: warning: " << w << "\n";
      std::string poses;
      for (const std::string& p : r.poses) poses += (poses.empty() ? "" : ", ") + p;
      std::cerr << "pivotal record: wrote " << r.frames << " frames (" << r.frames_invalid << " with a pose not OK) of "
                << poses << " to " << opt.output << "; stopped by " << r.stopped_by << "\n";
    }
    // A SIGTERM or a second Ctrl-C while a live source waited ends its stream
    // like the end of a file: the signal decides the exit code all the same.
    if (const int code = liveAbortCode(); code != 0) return code;
    if (!r.failure.empty()) {
      std::cerr << "pivotal record: error: " << r.failure << "; the " << r.frames << " frames before it are in "
                << opt.output << "\n";
      return kExitFailed;
    }
    return kExitOk;
  });
}

}  // namespace pivotal::app
