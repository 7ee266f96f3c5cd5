// Frame latency of a live capture while it serves its page (`--serve`): the
// tests' OpenIGTLink server sends TRANSFORMs at 1 kHz on loopback, the
// capture loop takes each frame from IgtlSource::next() and, as
// app::LiveServer does, builds and publishes a state of a growing sweep (up
// to 4000 points, about 100 kB) at most 30 times a second. Latency: from the
// server handing a message to its socket to the loop having published what
// that frame asked for. Arguments: pages open (reading WebSocket clients on
// 127.0.0.1, each in its own thread) and whether one of them stops reading.
// $PIVOTAL_BENCH_IGTL_N sets the message count (5000).

#include <benchmark/benchmark.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdlib>
#include <nlohmann/json.hpp>
#include <thread>
#include <vector>

#include "igtl_bench_stream.h"
#include "pivotal/io/web_server.h"
#include "web_test_client.h"

namespace {

using Clock = std::chrono::steady_clock;

std::string sweepState(const std::vector<Eigen::Vector3d>& tips) {
  nlohmann::json points = nlohmann::json::array();
  const std::size_t stride = std::max<std::size_t>(1, (tips.size() + 3999) / 4000);
  for (std::size_t i = 0; i < tips.size(); i += stride)
    points.push_back({std::round(tips[i].x() * 100) / 100, std::round(tips[i].y() * 100) / 100,
                      std::round(tips[i].z() * 100) / 100});
  return nlohmann::json{{"phase", "sweep"}, {"sweep", {{"count", tips.size()}, {"points", std::move(points)}}}}.dump();
}

void BM_ServeLatency1kHz(benchmark::State& state) {
  const int n = pivotal::bench::messageCount();
  const int pages = static_cast<int>(state.range(0));
  const bool one_stalls = state.range(1) != 0;
  std::vector<double> latency_us;
  std::atomic<std::int64_t> received{0};
  for (auto _ : state) {
    pivotal::io::WebServerOptions wo;
    wo.listen = pivotal::io::parsePublishAddress("127.0.0.1:0");
    pivotal::io::WebServer web(wo);
    std::atomic<bool> done{false};
    std::vector<std::thread> readers;
    std::vector<std::unique_ptr<pivotal::test::WsClient>> clients;
    for (int p = 0; p < pages; ++p) {
      clients.push_back(pivotal::test::openWs(web.port(), "/ws", "http://" + pivotal::test::hostOf(web.port())));
      if (one_stalls && p == 0) continue;  // open, never read
      readers.emplace_back([&c = *clients.back(), &done, &received] {
        while (!done.load() && pivotal::test::readMessage(c, std::chrono::milliseconds(500))) ++received;
      });
    }
    pivotal::test::IgtlTestServer server(pivotal::bench::stream1kHz(n), 0, 500);
    const std::unique_ptr<pivotal::io::IgtlSource> live = pivotal::bench::sourceFor(server, n);
    pivotal::io::IgtlSource& source = *live;
    std::vector<std::int64_t> got;
    got.reserve(static_cast<std::size_t>(n));
    std::vector<Eigen::Vector3d> tips;
    Clock::time_point last_state;
    pivotal::io::Frame frame;
    while (source.next(frame)) {
      for (const auto& t : frame.tools) tips.push_back(t.tracker_from_tool.translation());
      const Clock::time_point now = Clock::now();
      if (now - last_state >= std::chrono::milliseconds(33)) {  // LiveServer::kStatesPerSecond
        web.publishState(sweepState(tips));
        last_state = now;
      }
      got.push_back(std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now().time_since_epoch()).count());
    }
    server.join();
    done = true;
    web.finish(0);
    for (std::thread& t : readers) t.join();
    const std::vector<std::int64_t> sent = server.sentTimes();
    const std::size_t m = std::min(sent.size(), got.size());
    for (std::size_t k = 0; k < m; ++k) latency_us.push_back(static_cast<double>(got[k] - sent[k]) * 1e-3);
    state.counters["frames"] = static_cast<double>(got.size());
    state.counters["states_sent"] = static_cast<double>(web.stats().sent);
    state.counters["states_skipped"] = static_cast<double>(web.stats().skipped);
    state.counters["pages_dropped"] = static_cast<double>(web.stats().clients_dropped);
  }
  std::sort(latency_us.begin(), latency_us.end());
  const auto at = [&](double q) {
    return latency_us.empty() ? 0.0
                              : latency_us[static_cast<std::size_t>(q * static_cast<double>(latency_us.size() - 1))];
  };
  state.counters["median_us"] = at(0.5);
  state.counters["p99_us"] = at(0.99);
  state.counters["max_us"] = latency_us.empty() ? 0.0 : latency_us.back();
}
BENCHMARK(BM_ServeLatency1kHz)
    ->ArgNames({"pages", "one_stalls"})
    ->Args({0, 0})
    ->Args({2, 0})
    ->Args({2, 1})
    ->Iterations(1)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
