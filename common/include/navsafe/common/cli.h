// Command-line conventions shared by every navsafe executable: `-h` or
// `--help` anywhere prints the usage to stdout and exits 0; a bad argument
// prints the error and the usage to stderr and exits non-zero (2, unless
// the tool documents another code).
#pragma once

#include <cstring>

namespace navsafe {

inline bool WantsHelp(int argc, char** argv) {
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--help") == 0 || std::strcmp(argv[i], "-h") == 0) return true;
  }
  return false;
}

}  // namespace navsafe
