// Status: the error type returned across module and process boundaries.
// Thread-safe as a value type.
#pragma once

#include <string>
#include <utility>

namespace navsafe {

class Status {
 public:
  enum Code { kOk = 0, kInvalidArgument, kNotFound, kIoError, kCorrupt, kInternal, kUnavailable };

  Status() = default;
  static Status Ok() { return Status(); }
  static Status InvalidArgument(std::string m) { return Status(kInvalidArgument, std::move(m)); }
  static Status NotFound(std::string m) { return Status(kNotFound, std::move(m)); }
  static Status IoError(std::string m) { return Status(kIoError, std::move(m)); }
  static Status Corrupt(std::string m) { return Status(kCorrupt, std::move(m)); }
  static Status Internal(std::string m) { return Status(kInternal, std::move(m)); }
  static Status Unavailable(std::string m) { return Status(kUnavailable, std::move(m)); }

  bool ok() const { return code_ == kOk; }
  Code code() const { return code_; }
  const std::string& message() const { return message_; }
  std::string ToString() const;

 private:
  Status(Code c, std::string m) : code_(c), message_(std::move(m)) {}
  Code code_ = kOk;
  std::string message_;
};

// Returns early from the calling function when `expr` is not ok.
#define NAVSAFE_RETURN_IF_ERROR(expr) \
  do {                                \
    ::navsafe::Status _st = (expr);   \
    if (!_st.ok()) return _st;        \
  } while (0)

}  // namespace navsafe
