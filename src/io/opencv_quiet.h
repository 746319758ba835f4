// Private to io: OpenCV 4.6 prints decoder exceptions straight to std::cerr ("imread_(...): can't
// read data: ..."). A bad image must give exactly one error line, so decodes run with std::cerr
// captured; the captured text goes to the debug log. libjpeg's own C-stdio warnings are not caught.
#pragma once

#include <fstream>
#include <iostream>
#include <memory>
#include <mutex>
#include <sstream>
#include <string>

#include "skysweep/core/logging.h"

namespace skysweep::internal {

// JPEG and PNG decoders report errors by return value (setjmp), never through std::cerr, so their
// decodes need no capture (and are not serialised by its mutex).
inline bool DecoderMayPrint(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  unsigned char m[4] = {0, 0, 0, 0};
  in.read(reinterpret_cast<char*>(m), 4);
  const bool jpeg = m[0] == 0xFF && m[1] == 0xD8;
  const bool png = m[0] == 0x89 && m[1] == 'P' && m[2] == 'N' && m[3] == 'G';
  return !(jpeg || png);
}

// Captures std::cerr for its lifetime; instances are serialised by a mutex.
class ScopedCerrCapture {
 public:
  ScopedCerrCapture() : lock_(Mutex()), old_(std::cerr.rdbuf(buffer_.rdbuf())) {}
  ~ScopedCerrCapture() {
    std::cerr.rdbuf(old_);
    std::string text = buffer_.str();
    while (!text.empty() && (text.back() == '\n' || text.back() == '\r')) text.pop_back();
    if (!text.empty()) {
      SKYSWEEP_LOG(kDebug) << "opencv: " << text;
    }
  }
  ScopedCerrCapture(const ScopedCerrCapture&) = delete;
  ScopedCerrCapture& operator=(const ScopedCerrCapture&) = delete;

 private:
  static std::mutex& Mutex() {
    static std::mutex m;
    return m;
  }
  std::lock_guard<std::mutex> lock_;
  std::ostringstream buffer_;
  std::streambuf* old_;
};

}  // namespace skysweep::internal
