#include "live_guide.h"

#include <chrono>
#include <cmath>
#include <cstdio>

#include "cli_common.h"
#include "live_publish.h"
#include "pivotal/cal/numbers.h"
#include "pivotal/io/atomic_file.h"
#include "pivotal/io/landmark_files.h"

namespace pivotal::app {
namespace {

nlohmann::json vec(const Eigen::Vector3d& v) { return {v.x(), v.y(), v.z()}; }

nlohmann::json rowMajor(const Eigen::Matrix4d& m) {
  nlohmann::json out = nlohmann::json::array();
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) out.push_back(m(r, c));
  return out;
}

double nowS() { return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count(); }

nlohmann::json treJson(const std::vector<pipeline::TargetPrediction>& tre) {
  nlohmann::json out = nlohmann::json::array();
  for (const auto& t : tre)
    out.push_back({{"target", t.target}, {"position_mm", vec(t.position_mm)}, {"tre_mm", t.tre_mm}});
  return out;
}

}  // namespace

LiveGuide::LiveGuide(const GuideOptions& options, pipeline::DigitizeMode mode) : options_(options), mode_(mode) {
  const bool sweep = mode == pipeline::DigitizeMode::kSweep;
  if (options_.patches < 1) throw UsageError("--patches must be >= 1");
  if (!(options_.stop_tre_mm >= 0.0)) throw UsageError("--stop-tre-mm must be >= 0 (0: never stop)");
  if (!(options_.point_noise_mm > 0.0)) throw UsageError("--point-noise-mm must be > 0");
  if (sweep && (options_.mesh.empty() || options_.init.empty()))
    throw UsageError("sweep guidance needs --mesh and --init (the registration.json the sweep starts from)");
  if (!sweep && !options_.init.empty()) throw UsageError("--init applies to --mode sweep");
  if (!sweep && options_.model_landmarks.empty())
    throw UsageError("landmark guidance needs --model-landmarks (the model's landmarks, in touch order)");
  if (!options_.mesh.empty()) {
    mesh_ = std::make_unique<io::Mesh>(io::readMesh(options_.mesh));
    try {
      index_ = std::make_unique<pipeline::MeshIndex>(*mesh_);
    } catch (const std::invalid_argument& e) {
      throw UsageError("--mesh " + options_.mesh + ": " + e.what());
    }
    patches_ = std::make_unique<pipeline::SurfacePatches>(pipeline::splitIntoPatches(*index_, options_.patches));
    targets_ = pipeline::meshTargets(*mesh_);
  }
  if (!options_.targets.empty()) {
    targets_.clear();
    for (const io::LabeledPoint& p : io::readLandmarkFile(options_.targets).points)
      targets_.emplace_back(p.label, p.position_mm);
    if (targets_.empty()) throw UsageError("--targets " + options_.targets + ": no targets in the file");
  }
  if (!options_.model_landmarks.empty()) {
    model_ = io::readLandmarkFile(options_.model_landmarks).points;
    if (model_.empty()) throw UsageError("--model-landmarks " + options_.model_landmarks + ": no landmarks");
  }
  if (!options_.init.empty()) init_ = readRegistrationMatrix(options_.init);
}

LiveGuide::~LiveGuide() {
  {
    const std::lock_guard<std::mutex> lock(mutex_);
    quit_ = true;
  }
  wake_.notify_all();
  if (thread_.joinable()) thread_.join();
}

std::vector<std::string> LiveGuide::modelLabels() const {
  std::vector<std::string> out;
  for (const io::LabeledPoint& p : model_) out.push_back(p.label);
  return out;
}

void LiveGuide::say(const std::string& line) {
  std::fputs(("pivotal digitize: guide: " + line + "\n").c_str(), stderr);
}

LiveGuide::Snapshot LiveGuide::snapshotOf(const pipeline::DigitizeRun& run) {
  Snapshot s;
  for (const pipeline::Landmark& l : run.landmarks.landmarks) s.landmarks.push_back({l.label, l.position_mm});
  s.sweep.reserve(run.sweep.points.size());
  for (const io::CloudPoint& p : run.sweep.points) s.sweep.push_back(p.position_mm);
  s.tip_radius_mm = run.tool.tip_radius_mm;
  s.tip_offset_covariance_mm2 = run.tool.tip_offset_covariance_mm2;
  return s;
}

std::string LiveGuide::update(const pipeline::DigitizeRun& run) {
  auto snap = std::make_unique<Snapshot>(snapshotOf(run));
  const std::lock_guard<std::mutex> lock(mutex_);
  if (!thread_.joinable()) thread_ = std::thread([this] { work(); });
  pending_ = std::move(snap);  // a snapshot not yet taken is stale now
  wake_.notify_all();
  return stop_;
}

void LiveGuide::work() {
  std::unique_lock<std::mutex> lock(mutex_);
  for (;;) {
    wake_.wait(lock, [this] { return quit_ || pending_ != nullptr; });
    if (quit_) return;
    const std::unique_ptr<Snapshot> snap = std::move(pending_);
    busy_ = true;
    lock.unlock();
    try {
      compute(*snap);
    } catch (const std::exception& e) {
      // The capture goes on without this update; the final one is computed
      // in finish(), where an error reaches the command.
      say(std::string("error: ") + e.what());
    }
    lock.lock();
    busy_ = false;
    wake_.notify_all();
  }
}

void LiveGuide::finish(const pipeline::DigitizeRun& run) {
  {
    std::unique_lock<std::mutex> lock(mutex_);
    quit_ = true;
    pending_.reset();
    wake_.notify_all();
    wake_.wait(lock, [this] { return !busy_; });
  }
  if (thread_.joinable()) thread_.join();
  compute(snapshotOf(run));
}

nlohmann::json LiveGuide::json() const {
  const std::lock_guard<std::mutex> lock(mutex_);
  return json_;
}

void LiveGuide::compute(const Snapshot& snap) {
  std::string stop;
  nlohmann::json g;
  if (mode_ == pipeline::DigitizeMode::kLandmarks) {
    pipeline::LandmarkRegistrationOptions o;
    o.targets = targets_;
    o.tip_offset_covariance_mm2 = snap.tip_offset_covariance_mm2;
    const pipeline::LandmarkGuidance lg = pipeline::guideLandmarks(snap.landmarks, model_, o);
    g = {{"kind", "landmarks"}, {"captured", lg.captured}, {"of", model_.size()}, {"messages", lg.messages}};
    if (!lg.next_label.empty()) g["next_landmark"] = {{"label", lg.next_label}, {"model_mm", vec(lg.next_model_mm)}};
    if (lg.registered) {
      g["model_from_reference"] = rowMajor(lg.fit.model_from_reference);
      nlohmann::json loo = nlohmann::json::object();
      for (const auto& r : lg.fit.per_landmark)
        loo[r.label] = std::isfinite(r.loo_error_mm) ? nlohmann::json(r.loo_error_mm) : nlohmann::json(nullptr);
      g["landmark_fit"] = {
          {"count", lg.fit.count}, {"fre_mm", lg.fit.fre_rms_mm}, {"loo_mm", loo}, {"retouch", lg.retouch}};
      nlohmann::json tre = nlohmann::json::array();
      for (const auto& t : lg.fit.predicted_tre)
        tre.push_back(
            {{"target", t.target}, {"position_mm", vec(t.position_mm)}, {"tre_mm", t.tre_with_tip_offset_mm}});
      g["predicted_tre"] = tre;
    } else {
      g["refusal"] = lg.refusal;
    }
    const bool met = lg.next_label.empty() && lg.registered && lg.retouch.empty() &&
                     (options_.stop_tre_mm <= 0.0 || lg.max_tre_mm < options_.stop_tre_mm);
    if (options_.stop_tre_mm > 0.0) g["stop"] = {{"goal_mm", options_.stop_tre_mm}, {"met", met}};
    if (options_.stop_tre_mm > 0.0 && met) stop = "goal met";
    if (lg.messages != said_) {
      for (const std::string& m : lg.messages) say(m);
      said_ = lg.messages;
    }
  } else {
    if (!sweep_) {
      pipeline::SweepGuidanceSettings s;
      s.stop_tre_mm = options_.stop_tre_mm;
      s.point_noise_mm = options_.point_noise_mm;
      s.registration.tip_radius_mm = snap.tip_radius_mm;
      s.registration.threads = 1;  // the capture keeps the other core
      sweep_ = std::make_unique<pipeline::SweepGuide>(*index_, *patches_, targets_, init_, s);
    }
    if (snap.sweep.size() > points_seen_) {
      sweep_->add(std::vector<Eigen::Vector3d>(snap.sweep.begin() + static_cast<std::ptrdiff_t>(points_seen_),
                                               snap.sweep.end()));
      points_seen_ = snap.sweep.size();
    }
    const pipeline::SweepGuidance sg = sweep_->guidance();
    g = {{"kind", "sweep"},
         {"points", sg.points},
         {"informative", sg.informative},
         {"registrations", sg.registrations},
         {"registered", sg.registered},
         {"sigma_mm", sg.sigma_mm},
         {"model_from_reference", rowMajor(sg.model_from_reference)},
         {"predicted_tre", treJson(sg.predicted_tre)},
         {"max_tre_mm", sg.max_tre_mm},
         {"weak_directions", sg.weak_directions},
         {"messages", nlohmann::json::array({sg.advice})}};
    if (!sg.registration_failure.empty()) g["registration_failure"] = sg.registration_failure;
    g["skipped_patches"] = sg.skipped_patches;
    g["points_per_patch"] = sg.points_per_patch;
    if (sg.next_patch >= 0)
      g["next_patch"] = {{"id", sg.next_patch},
                         {"center_mm", vec(sg.next_center_mm)},
                         {"normal", vec(sg.next_normal)},
                         {"max_tre_after_mm", sg.next_max_tre_mm}};
    if (options_.stop_tre_mm > 0.0) g["stop"] = {{"goal_mm", options_.stop_tre_mm}, {"met", sg.stop}};
    if (sg.stop) stop = "goal met";
    // A line when the advice turns to another patch or stops, else every 5 s.
    const double now = nowS();
    if (sg.stop || sg.next_patch != last_patch_ || now - last_said_s_ >= 5.0) {
      say(sg.advice);
      last_patch_ = sg.next_patch;
      last_said_s_ = now;
    }
  }
  if (!options_.output.empty()) io::writeFileAtomic(options_.output, g.dump(2) + "\n");
  const std::lock_guard<std::mutex> lock(mutex_);
  json_ = std::move(g);
  if (!stop.empty()) stop_ = stop;
}

}  // namespace pivotal::app
