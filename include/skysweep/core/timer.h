// Wall-clock stopwatch and per-stage timing record.
#pragma once

#include <chrono>
#include <string>
#include <utility>
#include <vector>

namespace skysweep {

class Timer {
 public:
  Timer() : start_(std::chrono::steady_clock::now()) {}
  void Restart() { start_ = std::chrono::steady_clock::now(); }
  double ElapsedSeconds() const {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  }
  double ElapsedMs() const { return 1e3 * ElapsedSeconds(); }

 private:
  std::chrono::steady_clock::time_point start_;
};

// Ordered list of (stage name, milliseconds); Add() accumulates into an existing stage.
struct StageTimings {
  std::vector<std::pair<std::string, double>> stages;
  void Add(const std::string& name, double ms);
  double Get(const std::string& name) const;  // 0 when absent
  double TotalMs() const;
};

}  // namespace skysweep
