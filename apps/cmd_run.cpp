// pivotal run CONFIG.json [CONFIG2.json ...] [--out DIR] [--jobs N] [--shard I/N] [--force] [--quiet] [--log-level L]
// pivotal validate CONFIG.json [...]
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <atomic>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <iostream>
#include <map>

#include "cli_common.h"
#include "pivotal/batch/batch_run.h"
#include "pivotal/batch/run_config.h"

namespace pivotal::app {
namespace {

std::atomic<int> g_stop{0};

void onRunSignal(int sig) {
  // The first signal asks for a stop at the next safe point; a second one ends at once.
  if (g_stop.exchange(sig) != 0) {
    std::signal(sig, SIG_DFL);
    std::raise(sig);
  }
}

/// The test-only hook: after the step named "<subject>/<stage>" (or "<stage>")
/// of PIVOTAL_TEST_RAISE_AFTER_STEP completes, raise the signal named by
/// PIVOTAL_TEST_RAISE_SIGNAL (INT, the default, or TERM), so that the tests
/// stop a run at a known point through the real handlers. Empty when unset.
std::function<void(const std::string&, const std::string&)> raiseAfterStepHook() {
  const char* hook = std::getenv("PIVOTAL_TEST_RAISE_AFTER_STEP");
  if (hook == nullptr) return {};
  const char* name = std::getenv("PIVOTAL_TEST_RAISE_SIGNAL");
  const int sig = name != nullptr && std::string(name) == "TERM" ? SIGTERM : SIGINT;
  return [step = std::string(hook), sig](const std::string& subject, const std::string& stage) {
    if (step == stage || step == subject + "/" + stage) std::raise(sig);
  };
}

/// Progress: on a terminal a bar per subject, redrawn in place; otherwise
/// plain lines, one per finished step.
class Progress {
 public:
  Progress(bool quiet, pipeline::LogLevel level) : quiet_(quiet), level_(level), tty_(isatty(STDERR_FILENO) != 0) {}

  void update(const pipeline::BatchProgress& p) {
    if (quiet_) return;
    if (!tty_) {
      if (p.finished)
        std::cerr << "pivotal run: " << p.subject << ": " << pipeline::toString(p.status) << "\n";
      else if (p.step_done)
        std::cerr << "pivotal run: " << p.subject << ": " << p.step << " done (" << p.done << "/" << p.total << ")\n";
      return;
    }
    auto it = bars_.find(p.subject);
    if (it == bars_.end()) {
      order_.push_back(p.subject);
      it = bars_.emplace(p.subject, p).first;
    }
    if (p.finished) {
      // A finished subject leaves the bars for one permanent line.
      clear();
      std::cerr << "pivotal run: " << p.subject << ": " << pipeline::toString(p.status) << "\n";
      bars_.erase(it);
      order_.erase(std::find(order_.begin(), order_.end(), p.subject));
    } else {
      it->second = p;
    }
    redraw();
  }

  void log(pipeline::LogLevel level, const std::string& text) {
    if (static_cast<int>(level) > static_cast<int>(level_)) return;
    if (quiet_ && level != pipeline::LogLevel::kError) return;
    clear();
    std::cerr << "pivotal run: " << text << "\n";
    drawn_ = 0;
    if (tty_ && !quiet_) redraw();
  }

  void clear() {
    if (!tty_ || drawn_ == 0) return;
    std::cerr << "\x1b[" << drawn_ << "F\x1b[J";
    drawn_ = 0;
  }

 private:
  void redraw() {
    clear();
    // One bar per subject still running.
    for (const std::string& name : order_) {
      const auto& b = bars_[name];
      const int width = 24;
      const int filled = b.total > 0 ? width * b.done / b.total : 0;
      std::cerr << "  " << name.substr(0, 20) << std::string(name.size() < 20 ? 20 - name.size() : 0, ' ') << " ["
                << std::string(static_cast<std::size_t>(filled), '#')
                << std::string(static_cast<std::size_t>(width - filled), '-') << "] "
                << (b.finished ? pipeline::toString(b.status) : b.step) << "\x1b[K\n";
      ++drawn_;
    }
  }

  bool quiet_;
  pipeline::LogLevel level_;
  bool tty_;
  std::map<std::string, pipeline::BatchProgress> bars_;
  std::vector<std::string> order_;
  int drawn_ = 0;
};

std::vector<pipeline::StudyConfig> readConfigs(const std::vector<std::string>& paths,
                                               const pipeline::ConfigCheck& check, bool& ok, bool print_all) {
  std::vector<pipeline::StudyConfig> studies;
  ok = true;
  for (const std::string& p : paths) {
    try {
      studies.push_back(pipeline::readStudyConfig(p, check));
    } catch (const pipeline::ConfigError& e) {
      ok = false;
      const auto& issues = e.issues();
      const std::size_t n = print_all ? issues.size() : std::min<std::size_t>(issues.size(), 20);
      for (std::size_t i = 0; i < n; ++i) std::cerr << "pivotal: error: " << issues[i].text() << "\n";
      if (n < issues.size()) std::cerr << "pivotal: ... and " << issues.size() - n << " more\n";
    }
  }
  return studies;
}

}  // namespace

int RunValidate(int argc, char** argv) {
  CLI::App app{
      "Checks run configs without running them: every key known (unknown ones get the closest known key), "
      "types and units as expected, input files present (files, not folders), recordings that hold the "
      "named tools, settings within range. Errors name the file and JSON pointer.",
      "pivotal validate"};
  std::vector<std::string> configs;
  app.add_option("CONFIG", configs, "study or subject config(s), JSON")->required();
  bool no_inputs = false;
  app.add_flag("--no-inputs", no_inputs, "check the configs only, not the input files they name");
  if (const auto code = parseCommandLine(app, "validate", argc, argv)) return *code;
  return guarded("validate", [&] {
    bool ok = true;
    pipeline::ConfigCheck check;
    check.inputs = !no_inputs;
    const auto studies = readConfigs(configs, check, ok, true);
    if (!ok) return static_cast<int>(kExitBadInput);
    for (const auto& s : studies) {
      std::size_t sessions = 0;
      for (const auto& sub : s.subjects) sessions += sub.sessions.size();
      std::cout << s.path << ": valid (study " << s.study << ", " << s.subjects.size() << " subject"
                << (s.subjects.size() == 1 ? "" : "s") << ", " << sessions << " session" << (sessions == 1 ? "" : "s")
                << ", output " << s.output << ")\n";
    }
    return static_cast<int>(kExitOk);
  });
}

int RunRun(int argc, char** argv) {
  CLI::App app{
      "The whole pipeline, config-driven: every subject of the study configs through calibration, "
      "digitizing (and registration), in parallel, into OUT/<subject>/<session>/..., with run.json "
      "provenance, report.html per subject and index.html per study. Unchanged subjects are skipped.",
      "pivotal run"};
  std::vector<std::string> configs;
  pipeline::BatchOptions opt;
  std::string shard, level = "info";
  bool print_default = false;
  app.add_option("CONFIG", configs, "study or subject config(s), JSON");
  app.add_flag("--print-default-config", print_default, "print a complete config with every default and exit");
  app.add_option("--out", opt.out, "output folder (overrides each config's 'output')");
  app.add_option("-j,--jobs", opt.jobs, "subjects run in parallel")->capture_default_str()->check(CLI::Range(1, 4096));
  app.add_option("--shard", shard, "I/N: run subjects I, I+N, I+2N, ... (1-based), e.g. a cluster job array's task");
  app.add_flag("--force", opt.force, "run subjects again even when their inputs and config are unchanged");
  app.add_flag("-q,--quiet", "no progress and no summary; errors only");
  app.add_option("--log-level", level, "error|warn|info|debug")
      ->check(CLI::IsMember({"error", "warn", "info", "debug"}))
      ->capture_default_str();
  if (const auto code = parseCommandLine(app, "run", argc, argv)) return *code;
  if (print_default) {
    std::cout << pipeline::defaultConfigJson();
    return kExitOk;
  }
  return guarded("run", [&] {
    if (configs.empty()) throw UsageError("give a CONFIG.json (or --print-default-config)");
    if (std::error_code ec;
        !opt.out.empty() && std::filesystem::exists(opt.out, ec) && !std::filesystem::is_directory(opt.out, ec))
      throw UsageError("--out " + opt.out + ": is a file, not a folder; name a folder for the outputs");
    if (!shard.empty()) {
      const auto slash = shard.find('/');
      try {
        if (slash == std::string::npos) throw std::invalid_argument("");
        std::size_t a = 0, b = 0;
        opt.shard_index = std::stoi(shard.substr(0, slash), &a);
        opt.shard_count = std::stoi(shard.substr(slash + 1), &b);
        if (a != slash || b != shard.size() - slash - 1) throw std::invalid_argument("");
      } catch (const std::exception&) {
        throw UsageError("--shard " + shard + ": expected I/N, e.g. 2/8");
      }
      if (opt.shard_count < 1 || opt.shard_index < 1 || opt.shard_index > opt.shard_count)
        throw UsageError("--shard " + shard + ": needs 1 <= I <= N");
    }
    const bool quiet = app.count("--quiet") > 0;
    bool ok = true;
    pipeline::ConfigCheck check;
    check.output = opt.out.empty();  // --out overrides each config's output
    const auto studies = readConfigs(configs, check, ok, false);
    if (!ok) return static_cast<int>(kExitBadInput);
    const pipeline::LogLevel lv = level == "error"   ? pipeline::LogLevel::kError
                                  : level == "warn"  ? pipeline::LogLevel::kWarn
                                  : level == "debug" ? pipeline::LogLevel::kDebug
                                                     : pipeline::LogLevel::kInfo;
    Progress progress(quiet, lv);
    opt.progress = [&](const pipeline::BatchProgress& p) { progress.update(p); };
    opt.log = [&](pipeline::LogLevel l, const std::string& t) { progress.log(l, t); };
    opt.after_step = raiseAfterStepHook();
    g_stop = 0;
    opt.stop = &g_stop;
    std::signal(SIGINT, onRunSignal);
    std::signal(SIGTERM, onRunSignal);
    const pipeline::BatchResult result = pipeline::runBatch(studies, opt);
    std::signal(SIGINT, SIG_DFL);
    std::signal(SIGTERM, SIG_DFL);
    progress.clear();
    if (!quiet) {
      std::cerr << "\n" << pipeline::summaryTable(result);
      for (const auto& s : studies) {
        const std::string out = opt.out.empty() ? s.output : opt.out;
        std::cerr << "\nreport: " << out << "/index.html\n";
      }
      if (result.signal != 0)
        std::cerr << "pivotal run: stopped by a signal; outputs written are complete. Run the same command again to "
                     "finish.\n";
    }
    return result.exitCode();
  });
}

}  // namespace pivotal::app
