#include "pivotal/io/igtl_source.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <map>
#include <optional>
#include <thread>

#include "igtl_link.h"
#include "pivotal/io/error.h"
#include "pivotal/io/tool_stream.h"

namespace pivotal::io {

namespace {

using Clock = std::chrono::steady_clock;
constexpr int kPollMs = 50;            // longest wait between checks of the stop conditions
constexpr std::size_t kMaxNotes = 20;  // warnings kept per kind (a flapping server must not grow memory)
// This many messages in a row failing their CRC, none usable between them:
// the stream is corrupt (a sender whose CRC is wrong, a link that garbles),
// and waiting longer only hides it.
constexpr std::int64_t kMaxBadCrcRun = 50;

double secondsSince(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

double wallSeconds() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

bool hasTo(const std::string& name) { return toolPart(name) != name; }

}  // namespace

struct IgtlSource::Impl {
  struct Tool {
    std::vector<std::string> devices;  // names that feed this tool
    Pose pose = Pose::Identity();
    PoseStatus status = PoseStatus::kMissing;
    double time_s = 0.0;
    std::string list_device;  // set while last fed by a TDATA/QTDATA snapshot of this device
    std::string fed_by;       // the device (or element) that fed the last pose
  };
  IgtlOptions options;
  std::string address;
  detail::IgtlLink link;
  detail::IgtlMessage message;
  IgtlCounts counts;
  std::vector<Tool> tools;
  std::map<std::string, int> device_index;      // device name -> tool, -1: not carried
  std::map<std::string, std::int64_t> ignored;  // devices not carried, bounded
  std::vector<std::string> notes;
  std::string end_reason;
  std::int64_t frames = 0;
  Clock::time_point opened = Clock::now();
  Clock::time_point last_message = Clock::now();
  std::int64_t bad_crc_run = 0;  // messages in a row that failed their CRC
  // Once the idle time has passed: the link's byte count by which everything
  // that was then in the socket has been read; idle is declared only then.
  std::optional<std::uint64_t> idle_mark;
  std::string failure;  // why the stream ended through a fault of the server
  bool zero_time_noted = false;
  bool primed = false;  // the primary's first message is applied but its frame not yet delivered

  void note(const std::string& text) {
    if (notes.size() < kMaxNotes)
      notes.push_back(text);
    else if (notes.size() == kMaxNotes)
      notes.push_back("further notes left out");
  }

  int toolOf(const std::string& device) {
    const auto it = device_index.find(device);
    if (it != device_index.end()) return it->second;
    int found = -1;
    for (std::size_t i = 0; i < tools.size() && found < 0; ++i)
      for (const std::string& d : tools[i].devices)
        if (d == device) found = static_cast<int>(i);
    if (device_index.size() < 256) device_index.emplace(device, found);
    return found;
  }

  // Idle: no complete message for a carried tool within idle_timeout_s.
  [[nodiscard]] bool idleExpired() const {
    return options.idle_timeout_s > 0 && secondsSince(last_message) >= options.idle_timeout_s;
  }

  // Why the stream should end now, or "". The idle timeout only with
  // `with_idle`: while connected it is declared only once nothing is pending.
  std::string stopReason(bool with_idle = true) const {
    if (options.stop != nullptr && options.stop->load()) return "stopped";
    if (options.max_frames > 0 && frames >= options.max_frames) return "max frames";
    if (options.duration_s > 0 && secondsSince(opened) >= options.duration_s) return "duration";
    if (with_idle && idleExpired()) return "idle timeout";
    return {};
  }

  // The stream ends through a fault of the server (`reason` is the end
  // reason, `what` says why). Before the first frame there is nothing to keep:
  // an input error naming the address; after it, the frames so far stand and
  // failure() tells the caller.
  bool fail(const std::string& reason, const std::string& what) {
    link.close();
    if (frames == 0) throwInputError(address, 0, what);
    end_reason = reason;
    failure = address + ": " + what;
    note(what);
    return false;
  }

  // A stream that ends having sent nothing but messages with a bad CRC is an
  // error, not an empty capture.
  bool end(const std::string& reason) {
    end_reason = reason;
    link.close();
    if (frames == 0 && counts.used == 0 && counts.bad_crc > 0 && reason != "stopped")
      return fail("corrupt stream", allBadCrcText());
    return false;
  }

  [[nodiscard]] std::string allBadCrcText() const {
    return "every message that could carry a pose failed its CRC check (" + std::to_string(counts.bad_crc) + " of " +
           std::to_string(counts.messages) +
           " messages received, none usable): the sender's CRC is wrong or the link corrupts data";
  }

  // Connects, retrying with backoff (50 ms doubling to 1 s) until `limit_s`
  // or a stop condition; false when it gave up. The first connection
  // (`first`) waits its whole limit unless stopped: the idle timeout and the
  // duration count from it (a tracker that starts late is not idle).
  bool connect(double limit_s, bool first = false) {
    const Clock::time_point start = Clock::now();
    int backoff_ms = 50;
    while (true) {
      if (link.connect(options.host, options.port)) {
        if (options.request_tdata) link.requestTrackingData();
        return true;
      }
      const bool stopped = first ? options.stop != nullptr && options.stop->load() : !stopReason().empty();
      if (stopped || secondsSince(start) >= limit_s) return false;
      std::this_thread::sleep_for(std::chrono::milliseconds(backoff_ms));
      backoff_ms = std::min(backoff_ms * 2, 1000);
    }
  }

  // Updates the carried tools from a message; true when it fed the primary
  // tool. A message that fed a carried tool restarts the idle timeout.
  bool apply(const detail::IgtlMessage& m) {
    double t = m.timestamp_s;
    if (t == 0.0) {
      // No timestamp from the sender: the time of arrival is all there is.
      if (!zero_time_noted) note("the server sends no timestamps: frames carry the time of arrival");
      zero_time_noted = true;
      t = wallSeconds();
    }
    bool primary = false, used = false;
    std::vector<char> present(tools.size(), 0);
    for (const detail::IgtlPose& p : m.poses) {
      const int i = toolOf(p.name);
      if (i < 0) {
        if (ignored.size() < 64 || ignored.count(p.name) != 0) ++ignored[p.name];
        continue;
      }
      Tool& tool = tools[static_cast<std::size_t>(i)];
      tool.pose = p.tracker_from_tool;
      tool.status = p.status;
      tool.time_s = t;
      tool.list_device = m.is_list ? m.device : std::string();
      tool.fed_by = p.name;
      present[static_cast<std::size_t>(i)] = 1;
      primary = primary || i == 0;
      used = true;
    }
    // A TDATA/QTDATA snapshot leaves out the tools it cannot see (FORMATS.md).
    if (m.is_list)
      for (std::size_t i = 0; i < tools.size(); ++i)
        if (present[i] == 0 && tools[i].list_device == m.device) {
          tools[i].status = PoseStatus::kInvalid;
          tools[i].time_s = t;
        }
    if (used) {
      ++counts.used;
      last_message = Clock::now();
      idle_mark.reset();
    }
    return primary;
  }

  // Reads until a message feeds the primary tool (true) or the stream ends
  // (false, end_reason set). Bytes already in the socket are read before the
  // idle timeout is declared.
  bool advance() {
    if (!end_reason.empty()) return false;
    std::string why;
    while (true) {
      const std::string stop = stopReason(false);
      if (!stop.empty()) return end(stop);
      if (!link.connected()) {
        const Clock::time_point lost = Clock::now();
        if (!connect(options.reconnect_timeout_s)) {
          const std::string reason = stopReason();
          note("connection lost and not restored within " + std::to_string(secondsSince(lost)) + " s");
          return end(reason.empty() ? "server lost" : reason);
        }
        ++counts.reconnects;
        note("reconnected after a gap of " + std::to_string(secondsSince(lost)) + " s");
      }
      if (idleExpired()) {
        // Whatever was in the socket when the time ran out (a process
        // continued after SIGSTOP finds it full) is read first.
        if (!idle_mark) idle_mark = link.bytesRead() + link.pendingBytes();
        if (link.bytesRead() >= *idle_mark) return end("idle timeout");
      }
      switch (link.read(message, kPollMs, counts, why, options.stop)) {
        case detail::ReadResult::kTimeout:
          if (options.on_wait) options.on_wait();
          continue;
        case detail::ReadResult::kInterrupted:
          continue;
        case detail::ReadResult::kSkipped:
          if (why == "CRC mismatch" && ++bad_crc_run >= kMaxBadCrcRun) {
            if (counts.used == 0) return fail("corrupt stream", allBadCrcText());
            return fail("corrupt stream", "the last " + std::to_string(bad_crc_run) +
                                              " messages in a row failed their CRC check (" +
                                              std::to_string(counts.bad_crc) + " of " +
                                              std::to_string(counts.messages) + " so far): the stream is corrupt");
          }
          continue;
        case detail::ReadResult::kLost:
          note("connection lost: " + why);
          link.close();
          continue;
        case detail::ReadResult::kStalled:
          return fail("server too slow", why + "; dropped the connection");
        case detail::ReadResult::kMessage:
          bad_crc_run = 0;
          if (apply(message)) return true;
          continue;
      }
    }
  }

  void fill(Frame& frame) {
    frame.index = frames++;
    frame.line = 0;
    frame.timestamp_s = tools[0].time_s;
    frame.tools.resize(tools.size());
    for (std::size_t i = 0; i < tools.size(); ++i) {
      ToolSample& s = frame.tools[i];
      s.tracker_from_tool = tools[i].pose;
      s.status = tools[i].status;
      const double skew_ms = std::abs(tools[i].time_s - frame.timestamp_s) * 1e3;
      if (i > 0 && s.status == PoseStatus::kOk && options.max_skew_ms > 0 && skew_ms > options.max_skew_ms)
        s.status = PoseStatus::kStale;
    }
  }
};

IgtlSource::IgtlSource(IgtlOptions options) : impl_(std::make_unique<Impl>()) {
  address_ = "igtl://" + options.host + ":" + std::to_string(options.port);
  if (options.tools.empty())
    throwInputError(address_, 0, "name the tool (--tool): a live source carries only the tools it is asked for");
  for (const std::string& name : options.tools) {
    Impl::Tool tool;
    if (hasTo(name)) {
      tool.devices = {name};
      names_.push_back(name);
    } else {
      tool.devices = {name, name + "ToTracker"};
      names_.push_back(name + "ToTracker");
    }
    impl_->tools.push_back(tool);
  }
  // A bare primary name also finds a device that sends `NAMEToReference`
  // (DESIGN.md, "Naming tools"); which one the server has is known only
  // from its first message, so the pose is named once that arrived.
  const bool bare_primary = !hasTo(options.tools[0]);
  if (bare_primary) impl_->tools[0].devices.push_back(options.tools[0] + "ToReference");
  // libopenigtlink sends without MSG_NOSIGNAL: a server that closes while we
  // send would otherwise kill the process with SIGPIPE.
  struct sigaction old {};
  if (sigaction(SIGPIPE, nullptr, &old) == 0 && old.sa_handler == SIG_DFL) std::signal(SIGPIPE, SIG_IGN);
  impl_->options = std::move(options);
  impl_->address = address_;
  if (!impl_->connect(impl_->options.connect_timeout_s, true)) {
    if (impl_->stopReason() == "stopped") return;  // interrupted while waiting: an empty stream
    char tried[32];
    std::snprintf(tried, sizeof tried, "%.1f", impl_->options.connect_timeout_s);
    throwInputError(address_, 0, std::string("no OpenIGTLink server answers (tried for ") + tried + " s)");
  }
  impl_->opened = impl_->last_message = Clock::now();
  if (bare_primary && impl_->advance()) {
    Impl::Tool& primary = impl_->tools[0];
    const std::string& name = impl_->options.tools[0];
    if (primary.fed_by == name + "ToReference") {
      names_[0] = primary.fed_by;
      primary.devices = {primary.fed_by};
    } else {
      primary.devices = {name, name + "ToTracker"};
    }
    impl_->device_index.clear();
    impl_->primed = true;
  }
}

IgtlSource::~IgtlSource() = default;

bool IgtlSource::next(Frame& frame) {
  Impl& d = *impl_;
  if (d.primed) {
    d.primed = false;
  } else if (!d.advance()) {
    return false;
  }
  d.fill(frame);
  return true;
}

std::vector<std::string> IgtlSource::warnings() const {
  const Impl& d = *impl_;
  std::vector<std::string> out = d.notes;
  const IgtlCounts& c = d.counts;
  const std::int64_t bad = c.bad_crc + c.bad_size + c.bad_header + c.unknown_type;
  if (bad > 0)
    out.push_back("skipped " + std::to_string(bad) + " of " + std::to_string(c.messages) + " messages (bad CRC " +
                  std::to_string(c.bad_crc) + ", bad body size " + std::to_string(c.bad_size) + ", header version " +
                  std::to_string(c.bad_header) + ", other types " + std::to_string(c.unknown_type) + ")");
  if (c.bad_pose > 0) out.push_back(std::to_string(c.bad_pose) + " poses with an unusable rotation");
  if (!d.ignored.empty()) {
    std::string names;
    for (const auto& [name, n] : d.ignored)
      names += (names.empty() ? "" : ", ") + name + " (" + std::to_string(n) + ")";
    out.push_back("devices not asked for: " + names);
  }
  return out;
}

const IgtlCounts& IgtlSource::counts() const { return impl_->counts; }
const std::string& IgtlSource::failure() const { return impl_->failure; }
const std::string& IgtlSource::endReason() const { return impl_->end_reason; }

}  // namespace pivotal::io
