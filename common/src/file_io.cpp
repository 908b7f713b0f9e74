#include "navsafe/common/file_io.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <memory>

namespace navsafe {

Status WriteFileAtomic(const std::string& path, const std::string& bytes) {
  const std::string tmp = path + ".tmp-" + std::to_string(::getpid());
  auto fail = [&](const char* what, int fd) {
    const std::string why = std::strerror(errno);
    if (fd >= 0) ::close(fd);
    ::unlink(tmp.c_str());
    return Status::IoError(path + ": " + what + " failed (" + why + "); the file is unchanged");
  };
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) {
    return Status::IoError(path + ": cannot write (" + std::strerror(errno) +
                           "); the file is unchanged");
  }
  size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = ::write(fd, bytes.data() + done, bytes.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return fail("write", fd);
    done += size_t(n);
  }
  if (::fsync(fd) != 0) return fail("fsync", fd);
  if (::close(fd) != 0) return fail("close", -1);
  if (::rename(tmp.c_str(), path.c_str()) != 0) return fail("rename", -1);
  // The rename itself reaches the disk with the folder's fsync.
  const std::string dir = std::filesystem::path(path).parent_path().string();
  const int dfd = ::open(dir.empty() ? "." : dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dfd >= 0) {
    ::fsync(dfd);
    ::close(dfd);
  }
  return Status::Ok();
}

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
