#include "navsafe/common/status.h"

namespace navsafe {

std::string Status::ToString() const {
  static const char* kNames[] = {"OK",      "InvalidArgument", "NotFound",   "IoError",
                                 "Corrupt", "Internal",        "Unavailable"};
  if (ok()) return "OK";
  return std::string(kNames[code_]) + ": " + message_;
}

}  // namespace navsafe
