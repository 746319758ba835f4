// Numbers as the report and the run's messages print them.
#pragma once

#include <ios>
#include <sstream>
#include <string>

namespace skysweep {

// `v` in fixed notation with `digits` decimals ("12.50").
inline std::string Fixed(double v, int digits) {
  std::ostringstream s;
  s.setf(std::ios::fixed);
  s.precision(digits);
  s << v;
  return s.str();
}

}  // namespace skysweep
