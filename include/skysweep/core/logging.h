// Logging facade: one place where skysweep writes diagnostics (stderr by default).
//   SKYSWEEP_LOG(kInfo) << "loaded " << n << " images";
// Messages below the global level cost one comparison. The sink can be replaced
// (tests, Python bindings).
#pragma once

#include <functional>
#include <sstream>
#include <string>
#include <string_view>

namespace skysweep {

enum class LogLevel { kDebug = 0, kInfo = 1, kWarning = 2, kError = 3, kOff = 4 };

std::string_view ToString(LogLevel level);
// Accepts "debug", "info", "warning", "error", "off"; throws InputError otherwise.
LogLevel LogLevelFromString(std::string_view name);

void SetLogLevel(LogLevel level);
LogLevel GetLogLevel();
inline bool LogEnabled(LogLevel level) { return level >= GetLogLevel(); }

// Replaces the sink (nullptr restores stderr). The sink receives one complete line.
using LogSink = std::function<void(LogLevel, const std::string&)>;
void SetLogSink(LogSink sink);

namespace internal {
class LogMessage {
 public:
  explicit LogMessage(LogLevel level) : level_(level) {}
  ~LogMessage();
  std::ostream& stream() { return stream_; }

 private:
  LogLevel level_;
  std::ostringstream stream_;
};
}  // namespace internal
}  // namespace skysweep

#define SKYSWEEP_LOG(level)                                   \
  if (!::skysweep::LogEnabled(::skysweep::LogLevel::level)) { \
  } else                                                      \
    ::skysweep::internal::LogMessage(::skysweep::LogLevel::level).stream()
