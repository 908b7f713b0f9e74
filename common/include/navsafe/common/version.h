// What build a binary is: the source's git description and the compiler
// settings that can change results (build type, compiler, ISA level,
// floating-point contraction of the simulation core). Printed by every
// navsafe executable's --version.
#pragma once

#include <string>

namespace navsafe {

struct BuildInfo {
  std::string version;         // the project's version (CMake project())
  std::string git_describe;    // `git describe --always --dirty` at build time
  std::string build_type;      // CMAKE_BUILD_TYPE
  std::string compiler;        // e.g. "GNU 12.2.0"
  std::string cxx_flags;       // the flags every target gets, build type's included
  std::string arch;            // -march level (NAVSAFE_ARCH), e.g. "x86-64-v3"
  std::string sim_core_flags;  // what common/ (the simulation core) adds
  bool sanitizers = false;     // NAVSAFE_SANITIZE
};

const BuildInfo& GetBuildInfo();

// "navsafe-sim 0.1.0 (git 6710718-dirty)" and a line per build setting.
std::string VersionText(const std::string& program);

}  // namespace navsafe
