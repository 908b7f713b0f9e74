#include "navsafe/common/file_io.h"

#include <sys/stat.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <memory>

namespace navsafe {

Status ReadWholeFile(const std::string& path, const std::string& what, size_t max_bytes,
                     std::string* out) {
  out->clear();
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0)
    return Status::NotFound(path + ": cannot open " + what + " (" + std::strerror(errno) + ")");
  if (S_ISDIR(st.st_mode)) return Status::InvalidArgument(path + ": is a directory, not a " + what);
  if (!S_ISREG(st.st_mode))
    return Status::InvalidArgument(path + ": not a regular file (a device or a pipe), not a " +
                                   what);
  if (static_cast<unsigned long long>(st.st_size) > max_bytes)
    return Status::InvalidArgument(path + ": " + std::to_string(st.st_size) +
                                   " bytes, larger than " + std::to_string(max_bytes) + " for a " +
                                   what);
  std::unique_ptr<FILE, int (*)(FILE*)> f(std::fopen(path.c_str(), "rb"), &std::fclose);
  if (!f)
    return Status::NotFound(path + ": cannot open " + what + " (" + std::strerror(errno) + ")");
  // Read to the end (the file may have grown since stat), within the limit.
  char buf[1 << 16];
  size_t n = 0;
  while ((n = std::fread(buf, 1, sizeof(buf), f.get())) > 0) {
    if (out->size() + n > max_bytes) {
      out->clear();
      return Status::InvalidArgument(path + ": larger than " + std::to_string(max_bytes) +
                                     " bytes for a " + what);
    }
    out->append(buf, n);
  }
  if (std::ferror(f.get())) {
    out->clear();
    return Status::IoError(path + ": read failed for " + what);
  }
  return Status::Ok();
}

Status MakeOutDir(const std::string& dir) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) return Status::IoError(dir + ": cannot create the output folder: " + ec.message());
  return Status::Ok();
}

}  // namespace navsafe
