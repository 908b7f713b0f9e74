// Same-host lockstep channel: a POSIX shared-memory segment holding two
// single-producer single-consumer rings of fixed-size messages, one from a
// navsafe-server to the client that drives its batched envs ("down":
// observation batches) and one back ("up": action batches). Control,
// discovery, liveliness and every other topic stay on DDS. The server
// advertises an offer segment (no data: a client maps it to learn that it
// can) and creates one data segment per grant, for one client
// (docs/protocol.md, "Shared-memory lockstep"), so no ring ever has two
// consumers.
//
// Why: Fast DDS 2.9 spends ~50 us of CPU per sample per direction on this
// machine (docs/performance.md); a ring in shared memory moves a batch in a
// few us, and a consumer that polls for a bounded time before sleeping on a
// futex answers in well under one.
//
// Layout (native byte order: both ends run on one host): a Header, then the
// down slots, then the up slots. A slot is a 64-byte-aligned record of an
// 8-byte length word and its payload. Rings count messages with free-running
// 32-bit indices (head: written, tail: read); a consumer that sees
// head - tail > slots treats the ring as corrupt.
//
// Thread-safety: one producer and one consumer per ring at a time (callers
// serialise more); the Segment object itself is thread-compatible.
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <string>

#include "navsafe/common/status.h"

namespace navsafe {
namespace shm {

inline constexpr uint32_t kVersion = 2;
inline constexpr uint32_t kMaxSlots = 1024;
inline constexpr uint32_t kMaxSlotBytes = 64u << 20;

enum class Dir { kDown, kUp };  // server -> client, client -> server

struct Spec {
  uint64_t server_instance = 0;
  uint64_t epoch = 0;  // the grant this segment serves (0: the offer, no data)
  uint32_t down_slots = 8;
  uint32_t down_slot_bytes = 0;
  uint32_t up_slots = 8;
  uint32_t up_slot_bytes = 0;
};

class Segment {
 public:
  // Server side: creates (O_EXCL, mode 0600) and maps `name` ("/navsafe-...").
  static Status Create(const std::string& name, const Spec& spec, std::unique_ptr<Segment>* out);
  // Client side: maps an existing segment and checks its header against the
  // file size and the expected server instance.
  static Status Open(const std::string& name, uint64_t server_instance,
                     std::unique_ptr<Segment>* out);
  ~Segment();  // unmaps; the creator also unlinks the name
  Segment(const Segment&) = delete;
  Segment& operator=(const Segment&) = delete;

  const std::string& name() const { return name_; }
  const Spec& spec() const { return spec_; }
  uint32_t slot_bytes(Dir d) const {
    return d == Dir::kDown ? spec_.down_slot_bytes : spec_.up_slot_bytes;
  }

  uint64_t epoch() const { return spec_.epoch; }

  // Producer: the payload area of the next free slot, or nullptr when the
  // ring is full (or corrupt). CommitWrite publishes `bytes` of it.
  uint8_t* BeginWrite(Dir d);
  void CommitWrite(Dir d, uint32_t bytes);
  // Consumer: the oldest unread message, or nullptr when there is none.
  // *corrupt is set when the indices or the length are impossible (the ring
  // is then skipped to its head). EndRead frees the slot.
  const uint8_t* BeginRead(Dir d, uint32_t* bytes, bool* corrupt);
  void EndRead(Dir d);
  bool Empty(Dir d) const;

  // Consumer: waits until a message is there. Polls for spin_ns, then sleeps
  // on a futex until timeout_ns has passed since the call. true: a message.
  // Threads that must stop use short timeouts and check their own flag.
  bool Wait(Dir d, int64_t spin_ns, int64_t timeout_ns);
  // Consumer: while polling is on, producers skip the futex wake (the caller
  // polls the ring itself); turning it off wakes a sleeper if messages wait.
  void SetPolling(Dir d, bool on);

  struct Ring;

 private:
  Segment() = default;
  Ring* ring(Dir d) const;
  uint8_t* slot(Dir d, uint32_t index) const;

  std::string name_;
  bool owner_ = false;
  int lock_fd_ = -1;  // creator: holds a shared flock (liveness for cleaners)
  Spec spec_;
  uint8_t* base_ = nullptr;
  size_t size_ = 0;
  size_t down_off_ = 0, up_off_ = 0, down_stride_ = 0, up_stride_ = 0;
};

// One spin-wait iteration's pause: lets a sibling hardware thread (the
// peer stepping its envs) run.
inline void CpuRelax() {
#if defined(__x86_64__) || defined(__i386__)
  __builtin_ia32_pause();
#endif
}

// The host's identity for "same host" decisions: the kernel's boot id
// (/proc/sys/kernel/random/boot_id); "" when unreadable.
std::string BootId();

}  // namespace shm
}  // namespace navsafe
