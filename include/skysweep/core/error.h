// Error type and check macros for skysweep.
//
// Library code never aborts and never prints: it throws.
//   SKYSWEEP_CHECK(cond) << "detail";    internal invariant (a bug if it fails); the message
//                                        carries the source file:line.
//   SKYSWEEP_REQUIRE(cond) << "detail";  bad user input (file, line, field, value); the message
//                                        is exactly the streamed text, meant for one CLI line.
//   SKYSWEEP_FAIL() << "detail";         unconditional InputError.
#pragma once

#include <sstream>
#include <stdexcept>
#include <string>

namespace skysweep {

// Base of every error skysweep throws.
class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// The input (a file, an option, a camera, a box) is invalid. what() is a user-facing line.
class InputError : public Error {
 public:
  using Error::Error;
};

// A bug or an unmet internal invariant. what() includes the source location.
class InternalError : public Error {
 public:
  using Error::Error;
};

namespace internal {

class ErrorBuilder {
 public:
  // file == nullptr: an input error whose message is only the streamed text.
  ErrorBuilder(const char* file, int line, const char* condition) : internal_(file != nullptr) {
    if (internal_) {
      stream_ << "Check failed: " << condition << " (" << file << ":" << line << ") ";
    }
  }
  template <typename T>
  ErrorBuilder& operator<<(const T& value) {
    stream_ << value;
    return *this;
  }
  std::string str() const { return stream_.str(); }
  bool internal() const { return internal_; }

 private:
  bool internal_;
  std::ostringstream stream_;
};

struct ErrorThrower {
  // `&` binds looser than `<<`, so the whole streamed message is built first.
  [[noreturn]] void operator&(const ErrorBuilder& builder) const {
    if (builder.internal()) throw InternalError(builder.str());
    throw InputError(builder.str());
  }
};

}  // namespace internal
}  // namespace skysweep

#define SKYSWEEP_CHECK(cond)               \
  if (cond) {                              \
  } else                                   \
    ::skysweep::internal::ErrorThrower{} & \
        ::skysweep::internal::ErrorBuilder(__FILE__, __LINE__, #cond)

#define SKYSWEEP_REQUIRE(cond) \
  if (cond) {                  \
  } else                       \
    ::skysweep::internal::ErrorThrower{} & ::skysweep::internal::ErrorBuilder(nullptr, 0, #cond)

#define SKYSWEEP_FAIL() SKYSWEEP_REQUIRE(false)
