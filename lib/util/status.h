// Status and Result<T>: how expected failures travel through lib/ (no exceptions cross a lib
// boundary). A Status carries a code and a message that already names the file, row or token.
#pragma once

#include <cstdlib>
#include <optional>
#include <string>
#include <utility>
#include <variant>

#include <fmt/core.h>

namespace navidrive {

enum class StatusCode {
  kOk = 0,
  kInvalidArgument,  // bad flags or options: a usage error (exit code 2)
  kInvalidData,      // a file's content is wrong: corrupt, truncated, mismatched schema
  kNotFound,
  kIOError,
  kOutOfRange,
  kUnimplemented,
  kInternal,
  kAborted,          // a command we ran failed
};

const char* StatusCodeName(StatusCode code);

class [[nodiscard]] Status {
 public:
  Status() = default;
  Status(StatusCode code, std::string message) : code_(code), message_(std::move(message)) {}

  static Status Ok() { return Status(); }
  template <typename... Args>
  static Status InvalidArgument(fmt::format_string<Args...> f, Args&&... args) {
    return Status(StatusCode::kInvalidArgument, fmt::format(f, std::forward<Args>(args)...));
  }
  template <typename... Args>
  static Status InvalidData(fmt::format_string<Args...> f, Args&&... args) {
    return Status(StatusCode::kInvalidData, fmt::format(f, std::forward<Args>(args)...));
  }
  template <typename... Args>
  static Status NotFound(fmt::format_string<Args...> f, Args&&... args) {
    return Status(StatusCode::kNotFound, fmt::format(f, std::forward<Args>(args)...));
  }
  template <typename... Args>
  static Status IOError(fmt::format_string<Args...> f, Args&&... args) {
    return Status(StatusCode::kIOError, fmt::format(f, std::forward<Args>(args)...));
  }
  template <typename... Args>
  static Status OutOfRange(fmt::format_string<Args...> f, Args&&... args) {
    return Status(StatusCode::kOutOfRange, fmt::format(f, std::forward<Args>(args)...));
  }
  template <typename... Args>
  static Status Unimplemented(fmt::format_string<Args...> f, Args&&... args) {
    return Status(StatusCode::kUnimplemented, fmt::format(f, std::forward<Args>(args)...));
  }
  template <typename... Args>
  static Status Internal(fmt::format_string<Args...> f, Args&&... args) {
    return Status(StatusCode::kInternal, fmt::format(f, std::forward<Args>(args)...));
  }

  bool ok() const { return code_ == StatusCode::kOk; }
  StatusCode code() const { return code_; }
  const std::string& message() const { return message_; }
  // "invalid data: clips.arrow: ..." — what a tool prints before exiting.
  std::string ToString() const;
  // Prepends context ("reading clips.arrow: ") to the message, keeping the code.
  Status WithContext(const std::string& context) const;

 private:
  StatusCode code_ = StatusCode::kOk;
  std::string message_;
};

namespace internal {
// Aborts with the status's message: the value of an error Result was asked for.
[[noreturn]] void ValueOfError(const Status& status);
}  // namespace internal

// A value or the Status that explains why there is none.
template <typename T>
class [[nodiscard]] Result {
 public:
  Result(T value) : value_(std::move(value)) {}  // NOLINT: implicit by design, as in Arrow
  Result(Status status) : status_(std::move(status)) {  // NOLINT
    if (status_.ok()) status_ = Status::Internal("Result constructed from an OK status without a value");
  }

  bool ok() const { return value_.has_value(); }
  const Status& status() const { return status_; }
  // The value; on an error Result these abort with the status (a bug in the caller, who should
  // have tested ok() or used NAVI_ASSIGN_OR_RETURN), never read an empty optional.
  T& value() & { return Checked(); }
  const T& value() const& { return Checked(); }
  T&& value() && { return std::move(Checked()); }
  T& ValueOrDie() & { return Checked(); }
  const T& ValueOrDie() const& { return Checked(); }
  T&& ValueOrDie() && { return std::move(Checked()); }
  T* operator->() { return &Checked(); }
  const T* operator->() const { return &Checked(); }
  T& operator*() & { return Checked(); }
  const T& operator*() const& { return Checked(); }
  T ValueOr(T fallback) const& { return ok() ? *value_ : std::move(fallback); }

 private:
  T& Checked() {
    if (!value_.has_value()) internal::ValueOfError(status_);
    return *value_;
  }
  const T& Checked() const {
    if (!value_.has_value()) internal::ValueOfError(status_);
    return *value_;
  }

  std::optional<T> value_;
  Status status_;
};

namespace internal {
inline const Status& GetStatus(const Status& s) { return s; }
template <typename T>
const Status& GetStatus(const Result<T>& r) { return r.status(); }
[[noreturn]] void CheckFailed(const char* file, int line, const char* expr, const std::string& msg);
}  // namespace internal

}  // namespace navidrive

#define NAVI_CONCAT_IMPL(a, b) a##b
#define NAVI_CONCAT(a, b) NAVI_CONCAT_IMPL(a, b)

// `auto&&` keeps a temporary Status or Result alive for the whole block.
#define NAVI_RETURN_IF_ERROR(expr)                                                          \
  do {                                                                                 \
    auto&& _navi_value = (expr);                                                       \
    const ::navidrive::Status& _navi_st = ::navidrive::internal::GetStatus(_navi_value); \
    if (!_navi_st.ok()) return _navi_st;                                               \
  } while (false)

#define NAVI_ASSIGN_OR_RETURN_IMPL(tmp, lhs, rexpr) \
  auto tmp = (rexpr);                               \
  if (!tmp.ok()) return tmp.status();               \
  lhs = std::move(tmp).value()

#define NAVI_ASSIGN_OR_RETURN(lhs, rexpr) \
  NAVI_ASSIGN_OR_RETURN_IMPL(NAVI_CONCAT(_navi_result_, __LINE__), lhs, rexpr)

// Invariants of our own code (not of input data): a failure is a bug, so abort with a message.
#define NAVI_CHECK(cond)                                                          \
  do {                                                                       \
    if (!(cond)) ::navidrive::internal::CheckFailed(__FILE__, __LINE__, #cond, ""); \
  } while (false)
#define NAVI_CHECK_MSG(cond, msg)                                                    \
  do {                                                                          \
    if (!(cond)) ::navidrive::internal::CheckFailed(__FILE__, __LINE__, #cond, (msg)); \
  } while (false)
