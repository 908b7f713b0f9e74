// Helpers of the libFuzzer targets: the input as a file (the loaders take
// paths), in a private temp folder removed at exit.
#pragma once

#include <unistd.h>

#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

namespace navsafe {
namespace fuzz {

// The folder; made once, removed at exit. A heap string on purpose: an
// atexit handler runs after function-local statics are destroyed.
inline std::string*& DirPtr() {
  static std::string* p = nullptr;
  return p;
}
inline const std::string& Dir() {
  if (DirPtr() == nullptr) {
    char tmpl[] = "/tmp/navsafe-fuzz-XXXXXX";
    const char* d = mkdtemp(tmpl);
    if (d == nullptr) std::abort();  // never fall back to a shared folder
    DirPtr() = new std::string(d);
    std::atexit([] {
      std::error_code ec;
      std::filesystem::remove_all(*DirPtr(), ec);
    });
  }
  return *DirPtr();
}

// Writes the input to Dir()/name and returns the path.
inline std::string AsFile(const std::string& name, const uint8_t* data, size_t size) {
  const std::string path = Dir() + "/" + name;
  std::ofstream(path, std::ios::binary | std::ios::trunc)
      .write(reinterpret_cast<const char*>(data), std::streamsize(size));
  return path;
}

}  // namespace fuzz
}  // namespace navsafe
