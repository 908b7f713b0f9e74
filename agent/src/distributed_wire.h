// Framing of the learn/act protocol over loopback TCP (127.0.0.1 only: the
// learner never listens on another interface, so nothing off the host can
// reach it). One frame = one dist::Message:
//   bytes 0..3   magic "NSDW"
//   bytes 4..7   reserved (0)
//   bytes 8..15  payload length (uint64, little-endian), at most kMaxFrame
//   bytes 16..   the serialised dist::Message
// Float arrays inside messages are raw little-endian float32 (the hosts
// are x86-64).
//
// Thread-safety: the functions are thread-safe; one fd must not be read by
// two threads (nor written by two) at once.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <netinet/in.h>
#include "navsafe/common/status.h"

#include <string>

#include "navsafe/distributed.pb.h"

namespace navsafe {
namespace agent {
namespace wire {

inline constexpr uint64_t kMaxFrame = uint64_t(1) << 30;  // 1 GiB, allocated as it arrives
// Connections a learner keeps open at once (workers and strays); more are
// closed on accept.
inline constexpr int kMaxConnections = 64;

// The IPv4 address of `host`: a dotted quad, or a name resolved once
// (getaddrinfo). InvalidArgument names the host when it has none.
Status ResolveIpv4(const std::string& host, in_addr* out);
// Listens on bind_addr:port (0 = any free port); *bound_port gets the port.
// The default address is loopback; another one exposes an unauthenticated
// port (trusted networks only: docs/deployment.md).
Status Listen(const std::string& bind_addr, int port, int* fd, int* bound_port);
// Waits up to timeout_s for a connection; Unavailable on timeout.
Status Accept(int listen_fd, double timeout_s, int* fd);
// Connects to host:port, retrying until timeout_s.
Status Connect(const std::string& host, int port, double timeout_s, int* fd);
void Close(int fd);

Status Send(int fd, const dist::Message& m);
// Waits up to timeout_s for a frame to start (Unavailable "timeout" when
// none does; the connection stays usable), then reads it whole (a stalled
// peer: Unavailable). A closed connection: Unavailable "closed"; a bad
// magic, an oversized length or a payload that does not parse: Corrupt.
Status Recv(int fd, double timeout_s, dist::Message* m, bool* timed_out = nullptr);

// Port written by a learner (`--port-file`): waits up to timeout_s for the
// file to hold a port number.
Status ReadPortFile(const std::string& path, double timeout_s, int* port);
// Writes the port atomically (temp file + rename).
Status WritePortFile(const std::string& path, int port);

std::string FloatBytes(const float* v, size_t n);
std::string ByteBytes(const uint8_t* v, size_t n);
// Errors name `what` and the sizes.
Status ToFloats(const std::string& b, size_t n, const char* what, float* out);
Status ToBytes(const std::string& b, size_t n, const char* what, uint8_t* out);

}  // namespace wire
}  // namespace agent
}  // namespace navsafe
