// Error type and check macros for skysweep.
//
// Library code never aborts and never prints: it throws.
//   SKYSWEEP_CHECK(cond) << "detail";    internal invariant (a bug if it fails); the message
//                                        carries the source file:line.
//   SKYSWEEP_REQUIRE(cond) << "detail";  bad user input that names no option field (a file, a
//                                        line, a value); the message is exactly the streamed
//                                        text, meant for one CLI line.
//   SKYSWEEP_REQUIRE_FIELD(cond, "views") << "must name 4 images";
//                                        bad value of an option field: InputError with field()
//                                        "views" and the streamed text as its detail().
//   SKYSWEEP_FAIL() << "detail";         unconditional InputError.
//
// Options structs validate with `FieldError Validate() const` (empty when valid); callers throw
// the result with ThrowIfInvalid. A detail reads correctly after the field's name (the library's
// message) and after the CLI flag that sets the field (the CLI's): field "scale", detail
// "= 2 must be in (0, 1]".
#pragma once

#include <cstddef>
#include <sstream>
#include <stdexcept>
#include <string>
#include <string_view>

namespace skysweep {

// Base of every error skysweep throws.
class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// The input (a file, an option, a camera, a box) is invalid. what() is a user-facing line.
class InputError : public Error {
 public:
  // An error that names no option field: what() == message.
  explicit InputError(const std::string& message) : Error(message) {}
  // Option field `field` is at fault: what() == field + " " + detail (== detail when field is
  // empty).
  InputError(std::string_view field, std::string_view detail)
      : Error(field.empty() ? std::string(detail) : std::string(field).append(" ").append(detail)),
        field_size_(field.size()) {}

  // The option field at fault as its options struct names it, nested fields with their parent
  // ("scale", "views", "change.min_lod_m"); empty when the error names no field.
  std::string_view field() const noexcept { return std::string_view(what(), field_size_); }
  // What is wrong with field(): what() without the field's name (all of what() without a field).
  std::string_view detail() const noexcept {
    return what() + (field_size_ == 0 ? 0 : field_size_ + 1);
  }

 private:
  std::size_t field_size_ = 0;  // field() is the start of what(); no copy that could throw
};

// A bug or an unmet internal invariant. what() includes the source location.
class InternalError : public Error {
 public:
  using Error::Error;
};

// The result of an options struct's Validate(): the first field at fault and what is wrong with
// it, or nothing (empty()) when the options are valid.
struct FieldError {
  std::string field;   // as in InputError::field(); empty for an error that names no field
  std::string detail;  // as in InputError::detail(); empty when valid

  bool empty() const { return detail.empty(); }
  // The library's one line: field + " " + detail (InputError::what()).
  std::string message() const { return field.empty() ? detail : field + " " + detail; }
  // The error of a nested options struct as its parent names it: {"scale", d}.Prefixed("depth")
  // is {"depth.scale", d}. Empty stays empty.
  FieldError Prefixed(std::string_view parent) const {
    if (empty()) return {};
    std::string name(parent);
    if (!field.empty()) name.append(".").append(field);
    return {std::move(name), detail};
  }
};

// Starts a FieldError whose detail is streamed:
//   return InvalidField("scale") << "= " << scale << " must be in (0, 1]";
class InvalidField {
 public:
  explicit InvalidField(std::string field) : field_(std::move(field)) {}
  template <typename T>
  InvalidField& operator<<(const T& value) {
    stream_ << value;
    return *this;
  }
  operator FieldError() const { return {field_, stream_.str()}; }  // NOLINT: implicit by design

 private:
  std::string field_;
  std::ostringstream stream_;
};

// Throws InputError(error.field, error.detail) unless `error` is empty. `source` (the file the
// options were read from; may be empty) ends the detail as " (in <source>)".
inline void ThrowIfInvalid(const FieldError& error, std::string_view source = {}) {
  if (error.empty()) return;
  if (source.empty()) throw InputError(error.field, error.detail);
  throw InputError(error.field, error.detail + " (in " + std::string(source) + ")");
}

namespace internal {

class ErrorBuilder {
 public:
  // file == nullptr: an input error whose message is only the streamed text.
  ErrorBuilder(const char* file, int line, const char* condition) : internal_(file != nullptr) {
    if (internal_) {
      stream_ << "Check failed: " << condition << " (" << file << ":" << line << ") ";
    }
  }
  // An input error about option field `field`; the streamed text is its detail.
  explicit ErrorBuilder(std::string_view field) : internal_(false), field_(field) {}
  template <typename T>
  ErrorBuilder& operator<<(const T& value) {
    stream_ << value;
    return *this;
  }
  std::string str() const { return stream_.str(); }
  bool internal() const { return internal_; }
  const std::string& field() const { return field_; }

 private:
  bool internal_;
  std::string field_;
  std::ostringstream stream_;
};

struct ErrorThrower {
  // `&` binds looser than `<<`, so the whole streamed message is built first.
  [[noreturn]] void operator&(const ErrorBuilder& builder) const {
    if (builder.internal()) throw InternalError(builder.str());
    if (!builder.field().empty()) throw InputError(builder.field(), builder.str());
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

#define SKYSWEEP_REQUIRE_FIELD(cond, field) \
  if (cond) {                               \
  } else                                    \
    ::skysweep::internal::ErrorThrower{} & ::skysweep::internal::ErrorBuilder(field)

#define SKYSWEEP_FAIL() SKYSWEEP_REQUIRE(false)
