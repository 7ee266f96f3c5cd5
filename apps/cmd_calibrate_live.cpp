#include "cmd_calibrate_live.h"

#include <iostream>
#include <memory>

#include "cli_common.h"
#include "live_publish.h"
#include "live_serve.h"
#include "live_signals.h"
#include "pivotal/cal/numbers.h"
#include "pivotal/io/atomic_file.h"
#include "pivotal/io/record.h"

namespace pivotal::app {

void addLiveCalibrateOptions(CLI::App& app, LiveCalibrateArgs& a) {
  pipeline::LiveCalibrationSettings& s = a.settings;
  const auto add = [&](CLI::Option* o) {
    a.options.push_back(o->capture_default_str()->group("Live (igtl://) options"));
  };
  add(app.add_option("--record", s.record_path, "live: write every received frame to this .igs.mha"));
  add(app.add_option("--target-samples", s.target_samples, "live: stop once this many samples are accepted..."));
  add(app.add_option("--target-coverage-deg", s.target_coverage_deg, "live: ...the smallest coverage reaches this..."));
  add(app.add_option("--target-rms-mm", s.target_rms_mm, "live: ...and the RMS residual is at most this"));
  add(app.add_option("--time-limit", s.time_limit_s, "live: stop collecting after this many seconds (0: none)"));
  add(app.add_option("--min-pose-change-deg", s.min_pose_change_deg,
                     "live: accept a pose rotated this much from the last accepted one..."));
  add(app.add_option("--min-pose-change-mm", s.min_pose_change_mm, "live: ...or moved this much"));
  add(app.add_option("--max-skew-ms", a.max_skew_ms,
                     "live: a reference pose further than this from the tool's is stale (0: no limit)"));
  add(app.add_option("--idle-timeout", a.idle_timeout_s,
                     "live: stop after this many seconds without a complete message for the tool (0: wait)"));
  add(app.add_option("--connect-timeout", a.connect_timeout_s, "live: keep retrying the server for this many seconds"));
  add(app.add_option("--publish", a.publish,
                     "live: serve OpenIGTLink on [ADDR:]PORT (127.0.0.1 unless an address is given) for 3D Slicer: "
                     "the pointer and the tip offset of every fit"));
  add(app.add_option("--serve", a.serve,
                     "live: serve a page on [ADDR:]PORT (127.0.0.1 unless an address is given; another address "
                     "needs the printed token) showing the pointer, the samples, the coverage and the fit"));
}

void rejectLiveOptions(const LiveCalibrateArgs& args) {
  for (const CLI::Option* o : args.options)
    if (o->count() > 0) throw UsageError(o->get_name() + " applies to a live igtl:// source only");
}

int runLiveCalibrate(const CLI::App& app, pipeline::CalibrationInput in, const cal::PivotOptions& options,
                     const LiveCalibrateArgs& args, const std::vector<std::string>& outputs, const std::string& report,
                     bool quiet) {
  if (in.tool.empty()) throw UsageError("a live source needs --tool (e.g. --tool Stylus)");
  requireValidOptions(app, args.settings.check(), {{"time_limit_s", "--time-limit"}});
  if (!args.settings.record_path.empty()) io::checkNoPartialRecording(args.settings.record_path);  // before connecting
  in.source.max_skew_ms = args.max_skew_ms;
  in.source.idle_timeout_s = args.idle_timeout_s;
  in.source.connect_timeout_s = args.connect_timeout_s;
  in.source.stop = liveStopFlag();
  installLiveSignalHandlers();
  SignalTestHook hook;
  pipeline::LiveCalibrationSettings settings = args.settings;
  settings.on_frame = [&hook](std::int64_t frames) { hook.check(frames); };
  std::unique_ptr<LivePublisher> publisher;
  if (!args.publish.empty()) {
    // Listening before connecting to the tracker; no call waits for a client.
    publisher = std::make_unique<LivePublisher>("calibrate", args.publish, "");
    settings.on_pose = [&publisher](const std::string& name, const io::TrackedPose& p) {
      publisher->pointer(name, p.pose, p.status, p.timestamp_s);
    };
    settings.on_fit = [&publisher](const std::string& name, const cal::PivotResult& fit) {
      publisher->tip(name, fit.tip_offset_mm);
    };
  }
  std::unique_ptr<LiveServer> server;
  // The page's guidance: which way to tilt next, from the newest fit and the
  // pointer's newest pose (both on the capture thread, as the states are).
  cal::PivotResult last_fit;
  Eigen::Matrix3d last_rotation = Eigen::Matrix3d::Identity();
  if (!args.serve.empty()) {
    server = std::make_unique<LiveServer>("calibrate", "calibration", args.serve);
    const std::string frame = in.reference.empty() ? "tracker" : in.reference;
    server->setGuidance([&last_fit, &last_rotation, &settings, frame]() -> nlohmann::json {
      const pipeline::TiltAdvice a = pipeline::tiltAdvice(last_fit, last_rotation, frame, settings);
      if (!a.solved) return nullptr;
      nlohmann::json g = {{"kind", "calibration"}, {"messages", nlohmann::json::array()}};
      if (a.needed) {
        g["tilt"] = {{"direction", {a.top_direction.x(), a.top_direction.y(), a.top_direction.z()}}, {"text", a.text}};
        g["messages"].push_back(a.text);
      } else {
        g["messages"].push_back("coverage met in every direction (least " + fixed(a.least_coverage_deg, 0) +
                                " deg of " + fixed(settings.target_coverage_deg, 0) + "): no more tilting needed");
      }
      return g;
    });
    settings.on_pose =
        chained(settings.on_pose, [&server, &last_rotation](const std::string& name, const io::TrackedPose& p) {
          if (p.status == PoseStatus::kOk) last_rotation = p.pose.linear();
          server->calibrationPose(name, p);
        });
    settings.on_fit =
        chained(settings.on_fit, [&last_fit](const std::string&, const cal::PivotResult& fit) { last_fit = fit; });
    settings.on_fit = chained(settings.on_fit, [&server, target = settings.target_coverage_deg](
                                                   const std::string& name, const cal::PivotResult& fit) {
      server->calibrationFit(name, fit, target);
    });
  }
  std::cerr << "pivotal calibrate: collecting from " << in.source.path << " (Ctrl-C finishes)\n";
  const pipeline::LiveCalibrationOutcome out = pipeline::runLiveCalibration(in, options, settings, std::cerr);
  const pipeline::CalibrationRun& run = out.run;
  if (run.result.solved)
    for (const auto& o : outputs) pipeline::writeCalibrationOutput(run, o);
  if (!report.empty()) pipeline::writeReportJson(run, report);
  if (publisher) publisher->finish();
  if (server) server->finish();
  if (!quiet) std::cerr << pipeline::humanSummary(run, options);
  std::cerr << "pivotal calibrate: stopped (" << out.stop_reason << "), targets "
            << (out.targets_met ? "met" : "not met") << "\n";
  if (!run.result.solved) std::cerr << "pivotal calibrate: no tool file written (calibration refused)\n";
  if (const int code = liveAbortCode(); code != 0) return code;
  if (!out.live_failure.empty()) {
    std::cerr << "pivotal calibrate: error: " << out.live_failure << "\n";
    return kExitFailed;
  }
  return run.result.passed() ? kExitOk : kExitFailed;
}

}  // namespace pivotal::app
