#include "skysweep/core/progress.h"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "skysweep/core/logging.h"

namespace skysweep {

ProgressBar::ProgressBar(std::string what, long long total)
    : what_(std::move(what)), total_(total), terminal_(isatty(STDERR_FILENO) == 1) {}

ProgressBar::~ProgressBar() {
  if (!finished_ && terminal_ && LogEnabled(LogLevel::kInfo)) std::fputc('\n', stderr);
}

std::string ProgressBar::FormatDuration(double seconds) {
  if (!std::isfinite(seconds) || seconds < 0) return "?";
  const long long s = std::llround(seconds);
  char buf[32];
  if (s < 60) {
    std::snprintf(buf, sizeof(buf), "%llds", s);
  } else if (s < 3600) {
    std::snprintf(buf, sizeof(buf), "%lldm%02llds", s / 60, s % 60);
  } else {
    std::snprintf(buf, sizeof(buf), "%lldh%02lldm", s / 3600, (s % 3600) / 60);
  }
  return buf;
}

void ProgressBar::Update(long long done, const std::string& status) {
  if (!LogEnabled(LogLevel::kInfo)) return;
  const double elapsed = timer_.ElapsedSeconds();
  std::string eta = "?";
  if (total_ > 0 && done > 0) eta = FormatDuration(elapsed / done * (total_ - done));
  if (terminal_) {
    constexpr int kWidth = 30;
    const int filled =
        total_ > 0 ? static_cast<int>(kWidth * std::min(1.0, double(done) / total_)) : 0;
    std::string bar(filled, '=');
    if (filled < kWidth) bar += '>';
    bar.resize(kWidth, ' ');
    const std::string count =
        std::to_string(done) + (total_ > 0 ? "/" + std::to_string(total_) : "");
    std::fprintf(stderr, "\r[%s] %s %s  elapsed %s  ETA %s  %s\033[K", bar.c_str(), count.c_str(),
                 what_.c_str(), FormatDuration(elapsed).c_str(), eta.c_str(), status.c_str());
    std::fflush(stderr);
  } else {
    // Plain lines, at most one every 2 s unless something finished.
    if (elapsed - last_line_s_ < 2.0 && done < total_ && status.empty()) return;
    last_line_s_ = elapsed;
    SKYSWEEP_LOG(kInfo) << "progress: " << done << (total_ > 0 ? "/" + std::to_string(total_) : "")
                        << " " << what_ << ", elapsed " << FormatDuration(elapsed) << ", ETA "
                        << eta << (status.empty() ? "" : ", ") << status;
  }
}

void ProgressBar::Finish(const std::string& status) {
  if (finished_) return;
  finished_ = true;
  if (!LogEnabled(LogLevel::kInfo)) return;
  if (terminal_) std::fputc('\n', stderr);
  SKYSWEEP_LOG(kInfo) << what_ << ": done in " << FormatDuration(timer_.ElapsedSeconds())
                      << (status.empty() ? "" : ", ") << status;
}

}  // namespace skysweep
