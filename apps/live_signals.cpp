#include "live_signals.h"

#include <csignal>
#include <cstdlib>

namespace pivotal::app {
namespace {

std::atomic<bool> g_stop{false};
std::atomic<int> g_abort{0};

extern "C" void onLiveSignal(int signal) {
  if (signal == SIGTERM)
    g_abort.store(128 + SIGTERM);
  else if (g_stop.load())
    g_abort.store(128 + SIGINT);
  g_stop.store(true);
}

}  // namespace

void installLiveSignalHandlers() {
  struct sigaction action {};
  action.sa_handler = onLiveSignal;
  sigemptyset(&action.sa_mask);
  action.sa_flags = 0;  // no SA_RESTART: a blocking read in a live source returns EINTR
  sigaction(SIGINT, &action, nullptr);
  sigaction(SIGTERM, &action, nullptr);
}

const std::atomic<bool>* liveStopFlag() { return &g_stop; }

int liveAbortCode() { return g_abort.load(); }

SignalTestHook::SignalTestHook() {
  if (const char* n = std::getenv("PIVOTAL_TEST_RAISE_AFTER_FRAMES")) after_ = std::atoll(n);
  if (const char* s = std::getenv("PIVOTAL_TEST_RAISE")) signals_ = s;
}

void SignalTestHook::check(std::int64_t frames) {
  if (done_ || after_ < 0 || frames < after_) return;
  done_ = true;
  std::size_t at = 0;
  while (at <= signals_.size()) {
    const std::size_t comma = signals_.find(',', at);
    const std::string name = signals_.substr(at, comma == std::string::npos ? std::string::npos : comma - at);
    std::raise(name == "TERM" ? SIGTERM : SIGINT);
    if (comma == std::string::npos) break;
    at = comma + 1;
  }
}

}  // namespace pivotal::app
