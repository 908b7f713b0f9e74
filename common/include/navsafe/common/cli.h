// Command-line conventions shared by every navsafe executable: `-h` or
// `--help` anywhere prints the usage to stdout and exits 0; a bad argument
// prints the error and the usage to stderr and exits non-zero (2, unless
// the tool documents another code).
#pragma once

#include <cerrno>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

namespace navsafe {

inline bool WantsHelp(int argc, char** argv) {
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--help") == 0 || std::strcmp(argv[i], "-h") == 0) return true;
  }
  return false;
}

// Strict integer arguments: the whole of `s` is a decimal integer in
// [lo, hi], else false with `*err` naming the flag and the range ("abc",
// "12x", "1e3" and out-of-range values are refused, never read as 0 or
// wrapped).
inline bool ParseIntArg(const std::string& name, const std::string& s, long long lo, long long hi,
                        long long* out, std::string* err) {
  char* end = nullptr;
  errno = 0;
  const long long v = std::strtoll(s.c_str(), &end, 10);
  if (s.empty() || *end != '\0' || errno != 0 || v < lo || v > hi) {
    *err = name + " '" + s + "': expected an integer in [" + std::to_string(lo) + ", " +
           std::to_string(hi) + "]";
    return false;
  }
  *out = v;
  return true;
}

// The same for a full-range unsigned 64-bit value (seeds); no sign allowed.
inline bool ParseU64Arg(const std::string& name, const std::string& s, uint64_t* out,
                        std::string* err) {
  char* end = nullptr;
  errno = 0;
  const unsigned long long v = std::strtoull(s.c_str(), &end, 10);
  if (s.empty() || s[0] < '0' || s[0] > '9' || *end != '\0' || errno != 0) {
    *err = name + " '" + s + "': expected an unsigned integer in [0, 2^64 - 1]";
    return false;
  }
  *out = v;
  return true;
}

// A finite decimal number in [lo, hi] (seconds, rates).
inline bool ParseDoubleArg(const std::string& name, const std::string& s, double lo, double hi,
                           double* out, std::string* err) {
  char* end = nullptr;
  errno = 0;
  const double v = std::strtod(s.c_str(), &end);
  if (s.empty() || *end != '\0' || errno != 0 || !(v >= lo && v <= hi)) {
    char range[96];
    std::snprintf(range, sizeof(range), "[%g, %g]", lo, hi);
    *err = name + " '" + s + "': expected a number in " + range;
    return false;
  }
  *out = v;
  return true;
}

}  // namespace navsafe
