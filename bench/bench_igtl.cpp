// Live latency of the OpenIGTLink source: from the test server handing a
// TRANSFORM to its socket to IgtlSource::next() returning its frame, on
// loopback, at 1 kHz. The server runs in a thread of this process, so both
// ends read the same steady clock. Reports the median, p99 and max latency
// (goal: p99 < 1 ms). $PIVOTAL_BENCH_IGTL_N sets the message count (5000).

#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <vector>

#include "igtl_bench_stream.h"

namespace {

using Clock = std::chrono::steady_clock;

void BM_IgtlLatency1kHz(benchmark::State& state) {
  const int n = pivotal::bench::messageCount();
  std::vector<double> latency_us;
  for (auto _ : state) {
    pivotal::test::IgtlTestServer server(pivotal::bench::stream1kHz(n), 0, 500);
    const std::unique_ptr<pivotal::io::IgtlSource> live = pivotal::bench::sourceFor(server, n);
    pivotal::io::IgtlSource& source = *live;
    std::vector<std::int64_t> got;
    got.reserve(static_cast<std::size_t>(n));
    pivotal::io::Frame frame;
    while (source.next(frame))
      got.push_back(std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now().time_since_epoch()).count());
    server.join();
    const std::vector<std::int64_t> sent = server.sentTimes();
    const std::size_t m = std::min(sent.size(), got.size());
    for (std::size_t k = 0; k < m; ++k) latency_us.push_back(static_cast<double>(got[k] - sent[k]) * 1e-3);
    state.counters["frames"] = static_cast<double>(got.size());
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
BENCHMARK(BM_IgtlLatency1kHz)->Iterations(1)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
