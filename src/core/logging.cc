#include "skysweep/core/logging.h"

#include <atomic>
#include <iostream>
#include <mutex>

#include "skysweep/core/error.h"

namespace skysweep {
namespace {
std::atomic<LogLevel> g_level{LogLevel::kInfo};
std::mutex g_sink_mutex;
LogSink g_sink;
}  // namespace

std::string_view ToString(LogLevel level) {
  switch (level) {
    case LogLevel::kDebug:
      return "debug";
    case LogLevel::kInfo:
      return "info";
    case LogLevel::kWarning:
      return "warning";
    case LogLevel::kError:
      return "error";
    case LogLevel::kOff:
      return "off";
  }
  return "unknown";
}

LogLevel LogLevelFromString(std::string_view name) {
  for (LogLevel l :
       {LogLevel::kDebug, LogLevel::kInfo, LogLevel::kWarning, LogLevel::kError, LogLevel::kOff}) {
    if (ToString(l) == name) return l;
  }
  SKYSWEEP_FAIL() << "unknown log level '" << name
                  << "' (expected debug, info, warning, error or off)";
}

void SetLogLevel(LogLevel level) { g_level.store(level); }
LogLevel GetLogLevel() { return g_level.load(); }

void SetLogSink(LogSink sink) {
  std::lock_guard<std::mutex> lock(g_sink_mutex);
  g_sink = std::move(sink);
}

namespace internal {
LogMessage::~LogMessage() {
  std::lock_guard<std::mutex> lock(g_sink_mutex);
  if (g_sink) {
    g_sink(level_, stream_.str());
    return;
  }
  std::cerr << "[" << ToString(level_) << "] " << stream_.str() << '\n';
}
}  // namespace internal
}  // namespace skysweep
