#include "navsafe/common/version.h"

#include "navsafe/common/build_info.h"    // generated: the configure-time settings
#include "navsafe/common/git_describe.h"  // generated at build time

namespace navsafe {

const BuildInfo& GetBuildInfo() {
  static const BuildInfo info = [] {
    BuildInfo b;
    b.version = NAVSAFE_VERSION;
    b.git_describe = NAVSAFE_GIT_DESCRIBE;
    b.build_type = NAVSAFE_BUILD_TYPE;
    b.compiler = NAVSAFE_COMPILER;
    b.cxx_flags = NAVSAFE_CXX_FLAGS;
    b.arch = NAVSAFE_ARCH;
    b.sim_core_flags = NAVSAFE_SIM_CORE_FLAGS;
    b.sanitizers = NAVSAFE_SANITIZERS != 0;
    return b;
  }();
  return info;
}

std::string VersionText(const std::string& program) {
  const BuildInfo& b = GetBuildInfo();
  std::string s = program + " " + b.version + " (git " + b.git_describe + ")\n";
  s +=
      "build: " + b.build_type + ", " + b.compiler + (b.sanitizers ? ", sanitizers on" : "") + "\n";
  s += "flags: " + b.cxx_flags + "\n";
  s += "ISA level: -march=" + b.arch + "\n";
  s += "simulation core: " + b.sim_core_flags + "\n";
  return s;
}

}  // namespace navsafe
