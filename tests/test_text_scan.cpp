// The readers' number parsing: the short-number path gives exactly the double
// std::from_chars gives, and stops where it stops, for every form a tracker
// file can hold (and forms it should refuse).

#include <gtest/gtest.h>

#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <random>
#include <string>

#include "common/text_scan.h"

namespace {

using pivotal::io::detail::parseDouble;

// parseDouble against from_chars on `text` (a leading '+' is skipped first, as
// parseDouble does): same end position and the same bits of the value.
void expectSameAsFromChars(const std::string& text) {
  const char* begin = text.data();
  const char* end = begin + text.size();
  double mine = 12345.0;
  const char* q = parseDouble(begin, end, mine);
  const char* b = begin;
  if (b < end && *b == '+' && end - b > 1 && b[1] != '-' && b[1] != '+') ++b;
  double ref = 12345.0;
  const std::from_chars_result r = std::from_chars(b, end, ref);
  if (r.ec == std::errc::invalid_argument) {
    EXPECT_EQ(q, nullptr) << "'" << text << "'";
    return;
  }
  ASSERT_NE(q, nullptr) << "'" << text << "'";
  EXPECT_EQ(q - begin, r.ptr - begin) << "'" << text << "'";
  if (r.ec == std::errc()) {
    std::uint64_t a = 0, c = 0;
    std::memcpy(&a, &mine, 8);
    std::memcpy(&c, &ref, 8);
    EXPECT_EQ(a, c) << "'" << text << "': " << mine << " against " << ref;
  }
}

TEST(TextScan, ShortNumbersParseAsFromCharsDoes) {
  for (const char* t : {"0",
                        "-0",
                        "0.0",
                        "-0.0",
                        "1",
                        "-1",
                        "1.",
                        ".5",
                        "-.5",
                        ".",
                        "-",
                        "+",
                        "+1",
                        "+-1",
                        "--1",
                        "1e5",
                        "1E5",
                        "1e",
                        "1e+",
                        "1e-",
                        "1e-05",
                        "2.8e-005",
                        "1.5e22",
                        "1e23",
                        "1e-22",
                        "1e-23",
                        "123456789012345",
                        "1234567890123456",
                        "0.123456789012345",
                        "0.1234567890123456",
                        "9007199254740993",
                        "1e400",
                        "1e-400",
                        "nan",
                        "inf",
                        "-inf",
                        "infinity",
                        "0x10",
                        "12abc",
                        "1.2.3",
                        "7415.680000",
                        "-3.697314E28",
                        "1778067471.318767388",
                        "650512279",
                        "00000000000000000001",
                        "1e0000000000000000005",
                        "3.14159 2.71828",
                        "-0.123456,0.5",
                        "12345678",
                        "123456789",
                        "1234567.8",
                        "12345678.9",
                        "0.00000001",
                        "99999999.999999"})
    expectSameAsFromChars(t);
}

TEST(TextScan, RandomNumbersParseAsFromCharsDoes) {
  std::mt19937_64 rng(19);
  std::uniform_real_distribution<double> mag(-30.0, 30.0);
  std::uniform_int_distribution<int> digits(1, 19), pick(0, 3);
  char buf[64];
  for (int i = 0; i < 200000; ++i) {
    const double v = (rng() & 1 ? -1.0 : 1.0) * std::pow(10.0, mag(rng)) * std::uniform_real_distribution<>(1, 10)(rng);
    const int d = digits(rng);
    switch (pick(rng)) {
      case 0:
        std::snprintf(buf, sizeof buf, "%.*g", d, v);
        break;
      case 1:
        std::snprintf(buf, sizeof buf, "%.*f", d % 10, v);
        break;
      case 2:
        std::snprintf(buf, sizeof buf, "%.*e", d, v);
        break;
      default: {
        // Random digits, a point somewhere, then a separator: the eight-byte
        // digit scan at every alignment and run length.
        std::string s;
        const int n = digits(rng);
        const int point = static_cast<int>(rng() % static_cast<unsigned>(n + 1));
        for (int k = 0; k < n; ++k) {
          if (k == point) s += '.';
          s += static_cast<char>('0' + rng() % 10);
        }
        s += " \t,x"[rng() % 4];
        s += "12345678";
        std::snprintf(buf, sizeof buf, "%s", s.c_str());
      }
    }
    expectSameAsFromChars(buf);
    if (HasFailure()) return;
  }
}

}  // namespace
