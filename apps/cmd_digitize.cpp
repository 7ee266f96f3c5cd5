// pivotal digitize SOURCE|igtl://HOST:PORT --tool-file FILE --tool NAME [--reference NAME] --mode landmarks|sweep -o
// OUT [-o OUT2 ...]
#include <CLI/CLI.hpp>
#include <algorithm>
#include <iostream>
#include <memory>

#include "cli_common.h"
#include "live_guide.h"
#include "live_publish.h"
#include "live_serve.h"
#include "live_signals.h"
#include "pivotal/digitize/digitize_run.h"
#include "pivotal/io/atomic_file.h"
#include "pivotal/io/igtl_source.h"
#include "pivotal/io/landmark_files.h"
#include "pivotal/register/landmark_registration.h"
#include "source_options.h"

namespace pivotal::app {
namespace {

// "t0:t1,t2:t3" → pairs; throws std::invalid_argument naming the option.
std::vector<std::pair<double, double>> parseRanges(const std::vector<std::string>& items, const std::string& option) {
  std::vector<std::pair<double, double>> out;
  for (const std::string& item : items) {
    const std::size_t colon = item.find(':');
    try {
      if (colon == std::string::npos) throw std::invalid_argument("no colon");
      std::size_t used_a = 0, used_b = 0;
      const std::string a = item.substr(0, colon), b = item.substr(colon + 1);
      const double lo = std::stod(a, &used_a), hi = std::stod(b, &used_b);
      if (used_a != a.size() || used_b != b.size()) throw std::invalid_argument("trailing text");
      out.emplace_back(lo, hi);
    } catch (const std::exception&) {
      throw UsageError(option + ": '" + item + "' is not FROM:TO");
    }
  }
  return out;
}

// The labels (from the model file unless --labels gives them) and their model
// positions, by label as registration matches them; throws UsageError for a
// label the model does not have.
void modelPositions(const std::vector<io::LabeledPoint>& model, const std::string& path,
                    pipeline::LandmarkSettings& lm) {
  if (model.empty()) throw UsageError("--model-landmarks " + path + ": no landmarks in the file");
  if (lm.labels.empty())
    for (const io::LabeledPoint& m : model) lm.labels.push_back(m.label);
  for (const std::string& label : lm.labels) {
    const auto at = std::find_if(model.begin(), model.end(), [&](const io::LabeledPoint& m) {
      return pipeline::normalizedLabel(m.label) == pipeline::normalizedLabel(label);
    });
    if (at == model.end()) throw UsageError("--labels: '" + label + "' is not a label of --model-landmarks " + path);
    lm.model_positions.push_back(at->position_mm);
  }
}

}  // namespace

int RunDigitize(int argc, char** argv) {
  CLI::App app{
      "Digitizing: every pose becomes a tip point g = x + R p, in the tracker frame or a reference "
      "tool's; landmarks are dwells of the pivoting tip (or trigger presses, or given ranges), sweeps "
      "are filtered point clouds.",
      "pivotal digitize"};
  pipeline::DigitizeInput in;
  std::vector<std::string> outputs, ranges, frame_ranges;
  std::string report, mode = "landmarks", trigger = "dwell";
  pipeline::LandmarkSettings& lm = in.landmarks;
  pipeline::SweepSettings& sw = in.sweep;
  pipeline::PairingSettings& pair = in.pairing;
  addSourceOptions(app, in.source, "PLUS .igs.mha/.seq.mha/.mhd, NDI CSV, a pose table, or 4x4 matrix text/folder");
  app.add_option("--tool-file", in.tool_file, "tool.json from pivotal calibrate, or a PLUS XML calibration")
      ->required();
  app.add_option("--tool", in.tool, "the pointer: tool name (Stylus reads StylusToTracker) or exact pose name");
  app.add_option("--reference", in.reference, "express points in this tool's frame (e.g. Reference)");
  app.add_option("--mode", mode, "landmarks|sweep")->check(CLI::IsMember({"landmarks", "sweep"}))->required();
  app.add_option("--labels", lm.labels, "landmark labels in touch order, e.g. A,B,C")->delimiter(',');
  app.add_option("-o,--output", outputs,
                 "outputs by extension: landmarks .mrk.json .fcsv .json .pcd .ply; sweeps .pcd .ply")
      ->required();
  app.add_option("--report", report, "report.json with counts, covariances and the dwells that were not landmarks");
  app.add_flag("--ascii", "write .pcd/.ply as ASCII (default: PCD binary_compressed, PLY binary)");
  app.add_flag("-q,--quiet", "no summary on stderr");
  auto* g = "Landmarks";
  app.add_option("--trigger", trigger,
                 "landmark trigger: dwell (the tip pivoting in place) or column (a table's trigger column)")
      ->check(CLI::IsMember({"dwell", "column"}))
      ->capture_default_str()
      ->group(g);
  app.add_option("--ranges", ranges, "landmarks from time ranges t0:t1,... [s]")->delimiter(',')->group(g);
  app.add_option("--frame-ranges", frame_ranges, "landmarks from frame ranges a:b,... (inclusive)")
      ->delimiter(',')
      ->group(g);
  app.add_option("--dwell-tolerance-mm", lm.dwell_tolerance_mm, "the tip stays within this of the dwell's mean")
      ->capture_default_str()
      ->group(g);
  app.add_option("--min-dwell-s", lm.min_dwell_s, "shortest dwell")->capture_default_str()->group(g);
  app.add_option("--min-frames", lm.min_frames, "fewest usable frames in a landmark")->capture_default_str()->group(g);
  app.add_option("--min-pivot-deg", lm.min_pivot_deg, "rotation the pointer must pivot during a dwell (0: off)")
      ->capture_default_str()
      ->group(g);
  app.add_option("--max-gap-s", lm.max_gap_s, "a longer run of unusable frames ends a dwell")
      ->capture_default_str()
      ->group(g);
  app.add_option("--merge-distance-mm", lm.merge_distance_mm,
                 "dwells this close to each other, the tip staying this close between them, are one landmark (a "
                 "tip sliding in its divot); 0: never merge")
      ->capture_default_str()
      ->group(g);
  app.add_option("--max-drift-mm-s", lm.max_drift_mm_s,
                 "a dwell whose tip drifts faster than this is motion, not a landmark (with merging on)")
      ->capture_default_str()
      ->group(g);
  app.add_option("--duplicate-distance-mm", lm.duplicate_distance_mm,
                 "landmarks closer than this are reported as the same divot touched twice; 0: no check")
      ->capture_default_str()
      ->group(g);
  const auto* s = "Sweeps";
  app.add_option("--min-spacing-mm", sw.min_spacing_mm, "minimum distance between kept points")
      ->capture_default_str()
      ->group(s);
  app.add_option("--max-speed-mm-s", sw.max_speed_mm_s, "drop points where the tip moves faster (0: no limit)")
      ->capture_default_str()
      ->group(s);
  app.add_option("--dwell-radius-mm", sw.dwell_radius_mm, "dwell suppression radius")->capture_default_str()->group(s);
  app.add_option("--dwell-time-s", sw.dwell_time_s, "keep no more points after the tip stayed this long (0: off)")
      ->capture_default_str()
      ->group(s);
  const auto* t = "Time";
  app.add_option("--tool-time-offset-s", pair.tool_time_offset_s,
                 "added to the pointer's timestamps (PLUS LocalTimeOffsetSec)")
      ->capture_default_str()
      ->group(t);
  app.add_option("--reference-time-offset-s", pair.reference_time_offset_s, "added to the reference's timestamps")
      ->capture_default_str()
      ->group(t);
  app.add_option("--max-pairing-gap-s", pair.max_pairing_gap_s, "widest reference gap an interpolation may bridge")
      ->capture_default_str()
      ->group(t);
  const auto* live = "Live (igtl://) options";
  std::vector<CLI::Option*> live_options;
  const auto add_live = [&](CLI::Option* o) { live_options.push_back(o->capture_default_str()->group(live)); };
  add_live(app.add_option("--max-frames", in.source.max_frames, "live: stop after N frames (0: no limit)")
               ->check(nonNegativeNumber()));
  add_live(app.add_option("--duration", in.source.duration_s, "live: stop after S seconds (0: no limit)")
               ->check(nonNegativeNumber()));
  add_live(app.add_option("--max-skew-ms", in.source.max_skew_ms,
                          "live: a reference pose further than this from the pointer's is stale (0: no limit)"));
  add_live(app.add_option("--idle-timeout", in.source.idle_timeout_s,
                          "live: stop after S seconds without a complete message for the tool (0: wait)"));
  add_live(
      app.add_option("--connect-timeout", in.source.connect_timeout_s, "live: keep retrying the server for S seconds"));
  add_live(app.add_option("--reconnect-timeout", in.source.reconnect_timeout_s,
                          "live: after losing the server, give up after S seconds"));
  std::string publish, publish_registration;
  add_live(app.add_option("--publish", publish,
                          "live: serve OpenIGTLink on [ADDR:]PORT (127.0.0.1 unless an address is given) for 3D "
                          "Slicer: the tip calibration, the pointer, the landmarks or the sweep"));
  add_live(app.add_option("--publish-registration", publish_registration,
                          "live, with --publish: also send this registration.json as ReferenceToModel"));
  GuideOptions guide_options;
  const auto* gd = "Live guidance (igtl://) options";
  const auto add_guide = [&](CLI::Option* o) { live_options.push_back(o->group(gd)); };
  add_guide(app.add_option("--mesh", guide_options.mesh,
                           "live: the model surface (mm) the guidance works on and the page (--serve) shows"));
  app.add_option("--model-landmarks", guide_options.model_landmarks,
                 "the model's landmarks: labels in touch order (unless --labels), and a label touched again is "
                 "recognised; live, each is prompted")
      ->group(g);
  add_guide(app.add_option("--targets", guide_options.targets,
                           "live: TRE targets, a landmark file in model space (default: the mesh's centroid and "
                           "bounding-box corners, or the model landmarks' centroid)"));
  add_guide(app.add_option("--init", guide_options.init,
                           "live sweep: registration.json the sweep starts from (e.g. from the landmarks)"));
  add_guide(app.add_option("--guidance", guide_options.output, "live: guidance JSON, rewritten at every checkpoint"));
  add_guide(app.add_option("--stop-tre-mm", guide_options.stop_tre_mm,
                           "live: stop once the predicted TRE at every target is below this and no direction is "
                           "weak (landmarks: and every label is captured, none to touch again); 0: never")
                ->capture_default_str());
  add_guide(app.add_option("--patches", guide_options.patches, "live sweep: surface patches the mesh is split into")
                ->capture_default_str());
  add_guide(app.add_option("--point-noise-mm", guide_options.point_noise_mm,
                           "live sweep: a point's distance noise until the first registration measures it")
                ->capture_default_str());
  std::string serve;
  add_live(app.add_option("--serve", serve,
                          "live: serve a page on [ADDR:]PORT (127.0.0.1 unless an address is given; another address "
                          "needs the printed token) showing the tools, the tip, the landmarks or the sweep, the mesh "
                          "(--mesh) and the guidance"));
  if (const auto code = parseCommandLine(app, "digitize", argc, argv)) return *code;
  return guarded("digitize", [&]() -> int {
    std::vector<FileArgument> files = eachFile("-o", outputs);
    files.push_back({"--report", report});
    files.push_back({"--guidance", guide_options.output});
    refuseOutputsOverInputs({{"source", in.source.path},
                             {"--tool-file", in.tool_file},
                             {"--publish-registration", publish_registration},
                             {"--mesh", guide_options.mesh},
                             {"--model-landmarks", guide_options.model_landmarks},
                             {"--targets", guide_options.targets},
                             {"--init", guide_options.init}},
                            files);
    in.mode = mode == "sweep" ? pipeline::DigitizeMode::kSweep : pipeline::DigitizeMode::kLandmarks;
    const bool is_live = io::isIgtlAddress(in.source.path);
    if (!is_live)
      for (const CLI::Option* o : live_options)
        if (o->count() > 0) throw UsageError(o->get_name() + " applies to a live igtl:// source only");
    if (is_live && trigger == "column") throw UsageError("--trigger column: a live source records no trigger column");
    if (!ranges.empty() && !frame_ranges.empty()) throw UsageError("give --ranges or --frame-ranges, not both");
    if (!ranges.empty() || !frame_ranges.empty()) {
      lm.trigger = ranges.empty() ? pipeline::LandmarkTrigger::kFrameRanges : pipeline::LandmarkTrigger::kTimeRanges;
      lm.ranges = ranges.empty() ? parseRanges(frame_ranges, "--frame-ranges") : parseRanges(ranges, "--ranges");
    } else if (trigger == "column") {
      lm.trigger = pipeline::LandmarkTrigger::kTriggerColumn;
    }
    if (!guide_options.model_landmarks.empty()) {
      if (in.mode != pipeline::DigitizeMode::kLandmarks)
        throw UsageError("--model-landmarks applies to --mode landmarks");
      modelPositions(io::readLandmarkFile(guide_options.model_landmarks).points, guide_options.model_landmarks, lm);
    }
    std::unique_ptr<LiveGuide> guide;
    if (is_live && guide_options.guides(in.mode)) guide = std::make_unique<LiveGuide>(guide_options, in.mode);
    if (is_live && !guide && !guide_options.mesh.empty() && serve.empty())
      throw UsageError(std::string("--mesh is the surface of the guidance (") +
                       (in.mode == pipeline::DigitizeMode::kSweep ? "with --init" : "with --model-landmarks") +
                       ") or of the page (with --serve)");
    requireValidOptions(app, pipeline::checkSettings(in),
                        {{"ranges", frame_ranges.empty() ? "--ranges" : "--frame-ranges"}});
    for (const auto& o : outputs) pipeline::checkDigitizeOutput(in.mode, o);
    const io::CloudEncoding enc =
        app.count("--ascii") > 0 ? io::CloudEncoding::kAscii : io::CloudEncoding::kBinaryCompressed;
    // Landmarks are written even when their count does not match the labels:
    // the report and the confidences say which to keep. Every write is an
    // atomic rename, so each output is complete whenever it exists.
    const auto write_all = [&](const pipeline::DigitizeRun& run) {
      for (const auto& o : outputs) pipeline::writeDigitizeOutput(run, o, enc);
      if (!report.empty()) io::writeFileAtomic(report, pipeline::digitizeReportJson(run));
    };
    if (!publish_registration.empty() && publish.empty()) throw UsageError("--publish-registration needs --publish");
    SignalTestHook hook;
    std::unique_ptr<LivePublisher> publisher;
    if (is_live && !publish.empty()) {
      // Listening before the capture starts, so that 3D Slicer can connect
      // first; every call below returns without waiting for a client.
      publisher = std::make_unique<LivePublisher>("digitize", publish, publish_registration);
      in.on_start = [&publisher](const pipeline::DigitizeRun& r) { publisher->start(r); };
      in.on_pose = [&publisher](const pipeline::PairedPose& p) { publisher->pose(p); };
    }
    std::unique_ptr<LiveServer> server;
    if (is_live && !serve.empty()) {
      // The page's mesh: the guidance's, with its patches (the next-best one
      // is highlighted), else --mesh as it is.
      std::unique_ptr<ServedMesh> served;
      if (guide && guide->mesh() != nullptr)
        served = std::make_unique<ServedMesh>(ServedMesh{*guide->mesh(), guide->patches()->patch_of_triangle});
      else if (!guide_options.mesh.empty())
        served = std::make_unique<ServedMesh>(ServedMesh{io::readMesh(guide_options.mesh), {}});
      server = std::make_unique<LiveServer>("digitize", mode == "sweep" ? "sweep" : "landmarks", serve, served.get());
      if (guide) server->setGuidance([&guide] { return guide->json(); });
      in.on_start = chained(in.on_start, [&server](const pipeline::DigitizeRun& r) { server->start(r); });
      in.on_pose = chained(in.on_pose, [&server](const pipeline::PairedPose& p) { server->pose(p); });
    }
    if (is_live) {
      // Live: write as it goes (DESIGN.md interrupts: the first Ctrl-C
      // finishes, a second one or SIGTERM aborts after writing).
      in.source.stop = liveStopFlag();
      installLiveSignalHandlers();
      in.checkpoint = [&](const pipeline::DigitizeRun& so_far) {
        write_all(so_far);
        if (publisher) publisher->update(so_far);
        if (server) server->update(so_far);
      };
      if (guide) {
        in.stop_check = [&guide](const pipeline::DigitizeRun& so_far) { return guide->update(so_far); };
        // The first prompt (the first label, where to sweep) before any point.
        in.on_start = chained(in.on_start, [&guide](const pipeline::DigitizeRun& r) { guide->update(r); });
      }
      in.on_frame = [&hook](std::int64_t frames) { hook.check(frames); };
      std::cerr << "pivotal digitize: capturing from " << in.source.path << " (Ctrl-C finishes)\n";
    }
    const pipeline::DigitizeRun run = pipeline::runDigitize(in);
    write_all(run);
    if (guide) guide->finish(run);
    if (publisher) {
      publisher->update(run);
      publisher->finish();
    }
    if (server) {
      server->update(run);
      server->finish();
    }
    if (app.count("--quiet") == 0) std::cerr << pipeline::digitizeSummary(run);
    if (is_live) {
      std::cerr << "pivotal digitize: stopped (" << run.end_reason << ")\n";
      if (const int code = liveAbortCode(); code != 0) return code;
      // A capture the server cut short keeps its points but is not a success.
      if (run.end_reason == "server lost") return kExitFailed;
      // So is one whose server failed (too slow, a corrupt stream).
      if (!run.live_failure.empty()) {
        std::cerr << "pivotal digitize: error: " << run.live_failure << "\n";
        return kExitFailed;
      }
    }
    return pipeline::digitizeSucceeded(run) ? kExitOk : kExitFailed;
  });
}

}  // namespace pivotal::app
