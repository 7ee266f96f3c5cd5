#include "pivotal/cal/numbers.h"

#include <sstream>

namespace pivotal {

std::string fixed(double v, int digits) {
  std::ostringstream s;
  s.setf(std::ios::fixed);
  s.precision(digits);
  s << v;
  return s.str();
}

std::string fixed(const Eigen::Vector3d& v, int digits, const char* separator) {
  return fixed(v.x(), digits) + separator + fixed(v.y(), digits) + separator + fixed(v.z(), digits);
}

std::string significant(double v, int digits) {
  std::ostringstream s;
  s.precision(digits);
  s << v;
  return s.str();
}

}  // namespace pivotal
