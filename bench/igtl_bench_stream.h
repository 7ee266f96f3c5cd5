#pragma once
// The stream both live-latency benchmarks measure (bench_igtl, bench_serve):
// n TRANSFORMs of Stylus at 1 kHz from the test server on 127.0.0.1, after a
// 0.2 s start, read by an IgtlSource that stops after the last one.

#include <cstdint>
#include <cstdlib>
#include <memory>
#include <vector>

#include "igtl_test_server.h"
#include "pivotal/io/igtl_source.h"

namespace pivotal::bench {

/// $PIVOTAL_BENCH_IGTL_N, default 5000.
inline int messageCount() {
  const char* env = std::getenv("PIVOTAL_BENCH_IGTL_N");
  const int n = env != nullptr ? std::atoi(env) : 5000;
  return n > 0 ? n : 5000;
}

/// The script of n poses at 1 kHz.
inline std::vector<test::IgtlStep> stream1kHz(int n) {
  std::vector<test::IgtlStep> script;
  for (int i = 0; i < n; ++i) {
    test::IgtlStep s;
    s.pose = test::testPose(i);
    s.timestamp_s = 1000.0 + 1e-3 * i;
    s.at_us = 200000 + 1000 * static_cast<std::int64_t>(i);  // 1 kHz after a 0.2 s start
    script.push_back(s);
  }
  return script;
}

/// The live source on `server`'s port that reads its n poses.
inline std::unique_ptr<io::IgtlSource> sourceFor(const test::IgtlTestServer& server, int n) {
  io::IgtlOptions o;
  o.port = server.port();
  o.tools = {"Stylus"};
  o.max_frames = n;
  o.idle_timeout_s = 2.0;
  return std::make_unique<io::IgtlSource>(o);
}

}  // namespace pivotal::bench
