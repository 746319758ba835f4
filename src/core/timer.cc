#include "skysweep/core/timer.h"

namespace skysweep {

void StageTimings::Add(const std::string& name, double ms) {
  for (auto& [n, t] : stages) {
    if (n == name) {
      t += ms;
      return;
    }
  }
  stages.emplace_back(name, ms);
}

double StageTimings::Get(const std::string& name) const {
  for (const auto& [n, t] : stages) {
    if (n == name) return t;
  }
  return 0.0;
}

double StageTimings::TotalMs() const {
  double total = 0;
  for (const auto& [n, t] : stages) total += t;
  return total;
}

}  // namespace skysweep
