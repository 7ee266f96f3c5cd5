#pragma once
// Interrupts of a live capture (DESIGN.md, "User-facing contract"): the first
// Ctrl-C stops and finishes (outputs complete, exit 0); a second Ctrl-C or a
// SIGTERM aborts after writing what there is (exit 130 / 143). Shared by
// `pivotal record`, live `calibrate` and live `digitize`.

#include <atomic>
#include <cstdint>
#include <string>

namespace pivotal::app {

/// Installs the SIGINT/SIGTERM handlers (without SA_RESTART, so that a
/// blocking read returns). The handlers only store to lock-free atomics.
void installLiveSignalHandlers();

/// Set by the first signal; hand it to the source (SourceSpec::stop) so that a
/// live source waiting for a message ends its stream.
const std::atomic<bool>* liveStopFlag();

/// 0 while running or after a single Ctrl-C; 130 after a second Ctrl-C, 143
/// after SIGTERM.
int liveAbortCode();

/// Test hook: PIVOTAL_TEST_RAISE_AFTER_FRAMES=N raises the signals listed in
/// PIVOTAL_TEST_RAISE (INT, INT,INT or TERM; default INT) once N frames are
/// in, so that the tests exercise the real handlers at a known point.
class SignalTestHook {
 public:
  SignalTestHook();
  void check(std::int64_t frames);

 private:
  std::int64_t after_ = -1;
  std::string signals_ = "INT";
  bool done_ = false;
};

}  // namespace pivotal::app
