// Progress reporting for long work: a redrawn bar with ETA on a terminal, plain lines otherwise
// (logs, CI). Output goes to stderr; quiet when the log level is above info.
#pragma once

#include <string>

#include "skysweep/core/timer.h"

namespace skysweep {

class ProgressBar {
 public:
  // `total` units of work (0 = unknown: no ETA), `what` names them ("key-frames").
  ProgressBar(std::string what, long long total);
  ~ProgressBar();
  // Sets the number of finished units and an optional status text (e.g. the current frame).
  void Update(long long done, const std::string& status = "");
  void Finish(const std::string& status = "");
  // Formats seconds as "12s", "3m05s", "1h02m".
  static std::string FormatDuration(double seconds);

 private:
  std::string what_;
  long long total_;
  bool terminal_;
  bool finished_ = false;
  Timer timer_;
  double last_line_s_ = -1e9;
};

}  // namespace skysweep
