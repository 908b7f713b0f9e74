#include "distributed_wire.h"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netdb.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <fstream>
#include <thread>

namespace navsafe {
namespace agent {
namespace wire {

namespace {

constexpr uint32_t kMagic = 0x5744534eu;  // "NSDW" little-endian
constexpr double kStallS = 60.0;          // a frame that stops arriving for this long

std::string Errno(const char* what) { return std::string(what) + ": " + std::strerror(errno); }

using Clock = std::chrono::steady_clock;

int MsLeft(Clock::time_point deadline) {
  const auto left =
      std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now()).count();
  return left <= 0 ? 0 : int(std::min<long long>(left, 1 << 30));
}

// Waits until fd is readable; false on timeout.
bool WaitReadable(int fd, int timeout_ms) {
  pollfd p{fd, POLLIN, 0};
  for (;;) {
    const int r = poll(&p, 1, timeout_ms);
    if (r < 0 && errno == EINTR) continue;
    return r > 0;
  }
}

Status ReadAll(int fd, char* buf, size_t n) {
  size_t got = 0;
  while (got < n) {
    if (!WaitReadable(fd, int(kStallS * 1000))) {
      return Status::Unavailable("peer stalled in the middle of a frame");
    }
    const ssize_t r = ::recv(fd, buf + got, n - got, 0);
    if (r == 0) return Status::Unavailable("connection closed");
    if (r < 0) {
      if (errno == EINTR || errno == EAGAIN) continue;
      return Status::Unavailable(Errno("recv"));
    }
    got += size_t(r);
  }
  return Status::Ok();
}

Status WriteAll(int fd, const char* buf, size_t n) {
  size_t put = 0;
  while (put < n) {
    const ssize_t r = ::send(fd, buf + put, n - put, MSG_NOSIGNAL);
    if (r < 0) {
      if (errno == EINTR || errno == EAGAIN) continue;
      return Status::Unavailable(Errno("send"));
    }
    put += size_t(r);
  }
  return Status::Ok();
}

sockaddr_in Address(const in_addr& ip, int port) {
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(uint16_t(port));
  a.sin_addr = ip;
  return a;
}

}  // namespace

Status ResolveIpv4(const std::string& host, in_addr* out) {
  if (host.empty()) return Status::InvalidArgument("empty host name");
  if (::inet_pton(AF_INET, host.c_str(), out) == 1) return Status::Ok();
  addrinfo hints{};
  hints.ai_family = AF_INET;
  hints.ai_socktype = SOCK_STREAM;
  addrinfo* res = nullptr;
  const int rc = ::getaddrinfo(host.c_str(), nullptr, &hints, &res);
  if (rc != 0 || res == nullptr) {
    return Status::InvalidArgument("host '" + host + "' has no IPv4 address (" +
                                   ::gai_strerror(rc) + ")");
  }
  *out = reinterpret_cast<const sockaddr_in*>(res->ai_addr)->sin_addr;
  ::freeaddrinfo(res);
  return Status::Ok();
}

Status Listen(const std::string& bind_addr, int port, int* fd_out, int* bound_port) {
  if (port < 0 || port > 65535) {
    return Status::InvalidArgument("port " + std::to_string(port) + " is out of [0, 65535]");
  }
  in_addr ip{};
  NAVSAFE_RETURN_IF_ERROR(ResolveIpv4(bind_addr, &ip));
  const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (fd < 0) return Status::IoError(Errno("socket"));
  const int one = 1;
  ::setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof(one));
  sockaddr_in a = Address(ip, port);
  if (::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof(a)) != 0) {
    const Status st =
        Status::Unavailable(Errno(("bind " + bind_addr + ":" + std::to_string(port)).c_str()) +
                            (port != 0 ? " (in use? --port 0 takes any free port)" : ""));
    ::close(fd);
    return st;
  }
  if (::listen(fd, 16) != 0) {
    const Status st = Status::IoError(Errno("listen"));
    ::close(fd);
    return st;
  }
  socklen_t len = sizeof(a);
  ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len);
  *bound_port = ntohs(a.sin_port);
  *fd_out = fd;
  return Status::Ok();
}

Status Accept(int listen_fd, double timeout_s, int* fd) {
  if (!WaitReadable(listen_fd, int(std::max(0.0, timeout_s) * 1000))) {
    return Status::Unavailable("no connection");
  }
  const int c = ::accept4(listen_fd, nullptr, nullptr, SOCK_CLOEXEC);
  if (c < 0) return Status::Unavailable(Errno("accept"));
  const int one = 1;
  ::setsockopt(c, IPPROTO_TCP, TCP_NODELAY, &one, sizeof(one));
  *fd = c;
  return Status::Ok();
}

Status Connect(const std::string& host, int port, double timeout_s, int* fd_out) {
  in_addr ip{};
  NAVSAFE_RETURN_IF_ERROR(ResolveIpv4(host, &ip));
  const auto deadline = Clock::now() + std::chrono::milliseconds(int64_t(timeout_s * 1000));
  std::string last = "no attempt";
  do {
    const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
    if (fd < 0) return Status::IoError(Errno("socket"));
    sockaddr_in a = Address(ip, port);
    if (::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof(a)) == 0) {
      const int one = 1;
      ::setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof(one));
      *fd_out = fd;
      return Status::Ok();
    }
    last = std::strerror(errno);
    ::close(fd);
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  } while (Clock::now() < deadline);
  return Status::Unavailable("cannot connect to the learner at " + host + ":" +
                             std::to_string(port) + " (" + last + ")");
}

void Close(int fd) {
  if (fd >= 0) ::close(fd);
}

Status Send(int fd, const dist::Message& m) {
  std::string payload;
  if (!m.SerializeToString(&payload)) return Status::Internal("message does not serialise");
  if (payload.size() > kMaxFrame) {
    return Status::InvalidArgument("message of " + std::to_string(payload.size()) +
                                   " bytes exceeds the frame limit");
  }
  char head[16];
  const uint32_t magic = kMagic, zero = 0;
  const uint64_t len = payload.size();
  std::memcpy(head, &magic, 4);
  std::memcpy(head + 4, &zero, 4);
  std::memcpy(head + 8, &len, 8);
  NAVSAFE_RETURN_IF_ERROR(WriteAll(fd, head, sizeof(head)));
  return WriteAll(fd, payload.data(), payload.size());
}

Status Recv(int fd, double timeout_s, dist::Message* m, bool* timed_out) {
  if (timed_out != nullptr) *timed_out = false;
  const auto deadline = Clock::now() + std::chrono::milliseconds(int64_t(timeout_s * 1000));
  if (!WaitReadable(fd, MsLeft(deadline))) {
    if (timed_out != nullptr) *timed_out = true;
    return Status::Unavailable("timeout");
  }
  char head[16];
  NAVSAFE_RETURN_IF_ERROR(ReadAll(fd, head, sizeof(head)));
  uint32_t magic;
  uint64_t len;
  std::memcpy(&magic, head, 4);
  std::memcpy(&len, head + 8, 8);
  if (magic != kMagic) return Status::Corrupt("bad frame magic (not a navsafe-agent peer)");
  if (len > kMaxFrame) {
    return Status::Corrupt("frame of " + std::to_string(len) + " bytes exceeds the limit");
  }
  // The payload grows as its bytes arrive (1 MiB at a time): a header that
  // announces 1 GiB and sends nothing must not make us allocate 1 GiB.
  std::string payload;
  constexpr size_t kChunk = size_t(1) << 20;
  while (payload.size() < size_t(len)) {
    const size_t at = payload.size();
    const size_t n = std::min(kChunk, size_t(len) - at);
    payload.resize(at + n);
    NAVSAFE_RETURN_IF_ERROR(ReadAll(fd, payload.data() + at, n));
  }
  if (!m->ParseFromString(payload)) return Status::Corrupt("frame payload does not parse");
  return Status::Ok();
}

Status ReadPortFile(const std::string& path, double timeout_s, int* port) {
  const auto deadline = Clock::now() + std::chrono::milliseconds(int64_t(timeout_s * 1000));
  do {
    std::ifstream f(path);
    long p = -1;
    if (f && (f >> p) && p > 0 && p <= 65535) {
      *port = int(p);
      return Status::Ok();
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  } while (Clock::now() < deadline);
  return Status::Unavailable(path + ": no learner port within " + std::to_string(timeout_s) + " s");
}

Status WritePortFile(const std::string& path, int port) {
  const std::string tmp = path + ".tmp";
  {
    std::ofstream f(tmp, std::ios::trunc);
    f << port << "\n";
    if (!f) return Status::IoError(tmp + ": cannot write");
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    return Status::IoError(Errno(("rename " + tmp).c_str()));
  }
  return Status::Ok();
}

std::string FloatBytes(const float* v, size_t n) {
  return std::string(reinterpret_cast<const char*>(v), n * sizeof(float));
}

std::string ByteBytes(const uint8_t* v, size_t n) {
  return std::string(reinterpret_cast<const char*>(v), n);
}

Status ToFloats(const std::string& b, size_t n, const char* what, float* out) {
  if (b.size() != n * sizeof(float)) {
    return Status::InvalidArgument(std::string(what) + " has " + std::to_string(b.size()) +
                                   " bytes, expected " + std::to_string(n * sizeof(float)));
  }
  std::memcpy(out, b.data(), b.size());
  return Status::Ok();
}

Status ToBytes(const std::string& b, size_t n, const char* what, uint8_t* out) {
  if (b.size() != n) {
    return Status::InvalidArgument(std::string(what) + " has " + std::to_string(b.size()) +
                                   " bytes, expected " + std::to_string(n));
  }
  std::memcpy(out, b.data(), n);
  return Status::Ok();
}

}  // namespace wire
}  // namespace agent
}  // namespace navsafe
