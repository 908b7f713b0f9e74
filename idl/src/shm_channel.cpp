#include "navsafe/idl/shm_channel.h"

#include <fcntl.h>
#include <linux/futex.h>
#include <sys/file.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <fstream>

#include "navsafe/idl/dds_setup.h"

namespace navsafe {
namespace shm {

namespace {

constexpr char kMagic[8] = {'N', 'A', 'V', 'S', 'H', 'M', '1', '\0'};
constexpr size_t kAlign = 64;

size_t RoundUp(size_t n) { return (n + kAlign - 1) / kAlign * kAlign; }

void FutexWait(std::atomic<uint32_t>* word, uint32_t expected, int64_t ns) {
  timespec ts{};
  ts.tv_sec = time_t(ns / 1000000000);
  ts.tv_nsec = long(ns % 1000000000);
  // Shared (not FUTEX_PRIVATE): the word lives in memory of two processes.
  syscall(SYS_futex, reinterpret_cast<uint32_t*>(word), FUTEX_WAIT, expected, &ts, nullptr, 0);
}

void FutexWakeAll(std::atomic<uint32_t>* word) {
  syscall(SYS_futex, reinterpret_cast<uint32_t*>(word), FUTEX_WAKE, 0x7fffffff, nullptr, nullptr,
          0);
}

}  // namespace

struct Segment::Ring {
  alignas(64) std::atomic<uint32_t> head;  // messages written; the futex word
  std::atomic<uint32_t> sleepers;          // consumers asleep on head
  std::atomic<uint32_t> polling;           // a consumer polls: no wake needed
  alignas(64) std::atomic<uint32_t> tail;  // messages read
};

namespace {

struct Header {
  char magic[8];
  uint32_t version;
  uint32_t header_bytes;
  uint64_t server_instance;
  uint64_t total_bytes;
  uint32_t down_slots, down_slot_bytes, up_slots, up_slot_bytes;
  uint64_t epoch;
  Segment::Ring down;
  Segment::Ring up;
};

static_assert(std::atomic<uint32_t>::is_always_lock_free, "futex words must be lock-free");

Header* HeaderOf(uint8_t* base) { return reinterpret_cast<Header*>(base); }

struct Geometry {
  size_t down_off, down_stride, up_off, up_stride, total;
};

Geometry GeometryOf(const Spec& s) {
  Geometry g;
  g.down_off = RoundUp(sizeof(Header));
  g.down_stride = RoundUp(8 + size_t(s.down_slot_bytes));
  g.up_off = g.down_off + g.down_stride * s.down_slots;
  g.up_stride = RoundUp(8 + size_t(s.up_slot_bytes));
  g.total = g.up_off + g.up_stride * s.up_slots;
  return g;
}

Status CheckSpec(const Spec& s, const std::string& name) {
  if (s.down_slots == 0 || s.up_slots == 0 || s.down_slots > kMaxSlots || s.up_slots > kMaxSlots ||
      s.down_slot_bytes == 0 || s.up_slot_bytes == 0 || s.down_slot_bytes > kMaxSlotBytes ||
      s.up_slot_bytes > kMaxSlotBytes) {
    return Status::InvalidArgument(
        "shared-memory segment " + name + ": impossible geometry (" + std::to_string(s.down_slots) +
        " x " + std::to_string(s.down_slot_bytes) + " B down, " + std::to_string(s.up_slots) +
        " x " + std::to_string(s.up_slot_bytes) + " B up)");
  }
  return Status::Ok();
}

std::string Errno(const char* what, const std::string& name) {
  return std::string(what) + " " + name + ": " + std::strerror(errno);
}

}  // namespace

Status Segment::Create(const std::string& name, const Spec& spec, std::unique_ptr<Segment>* out) {
  NAVSAFE_RETURN_IF_ERROR(CheckSpec(spec, name));
  const Geometry g = GeometryOf(spec);
  const int fd = shm_open(name.c_str(), O_RDWR | O_CREAT | O_EXCL | O_CLOEXEC, 0600);
  if (fd < 0) return Status::Unavailable(Errno("shm_open", name));
  // Reserve the pages now: a full /dev/shm (a container's is 64 MB) must
  // fail here, not as SIGBUS when a ring slot is first touched.
  const int err = posix_fallocate(fd, 0, off_t(g.total));
  if (err != 0) {
    const std::string e = "posix_fallocate " + name + " (" + std::to_string(g.total) +
                          " bytes): " + std::strerror(err);
    close(fd);
    shm_unlink(name.c_str());
    return Status::Unavailable(e);
  }
  // A shared lock held for the segment's life tells CleanZombieShm
  // (dds_setup.h) that its creator is alive, across PID namespaces.
  flock(fd, LOCK_SH);
  void* p = mmap(nullptr, g.total, PROT_READ | PROT_WRITE, MAP_SHARED, fd, 0);
  if (p == MAP_FAILED) {
    const std::string e = Errno("mmap", name);
    close(fd);
    shm_unlink(name.c_str());
    return Status::Unavailable(e);
  }
  std::unique_ptr<Segment> s(new Segment());
  s->name_ = name;
  s->owner_ = true;
  s->lock_fd_ = fd;
  s->spec_ = spec;
  s->base_ = static_cast<uint8_t*>(p);
  s->size_ = g.total;
  s->down_off_ = g.down_off;
  s->down_stride_ = g.down_stride;
  s->up_off_ = g.up_off;
  s->up_stride_ = g.up_stride;
  // A new file reads as zeros: indices and counters start at 0.
  Header* h = HeaderOf(s->base_);
  h->version = kVersion;
  h->header_bytes = uint32_t(sizeof(Header));
  h->server_instance = spec.server_instance;
  h->epoch = spec.epoch;
  h->total_bytes = g.total;
  h->down_slots = spec.down_slots;
  h->down_slot_bytes = spec.down_slot_bytes;
  h->up_slots = spec.up_slots;
  h->up_slot_bytes = spec.up_slot_bytes;
  // The magic last: a reader that sees it sees a complete header.
  std::atomic_thread_fence(std::memory_order_release);
  std::memcpy(h->magic, kMagic, sizeof(kMagic));
  *out = std::move(s);
  return Status::Ok();
}

Status Segment::Open(const std::string& name, uint64_t server_instance,
                     std::unique_ptr<Segment>* out) {
  const int fd = shm_open(name.c_str(), O_RDWR | O_CLOEXEC, 0);
  if (fd < 0) return Status::Unavailable(Errno("shm_open", name));
  struct stat st {};
  if (fstat(fd, &st) != 0 || size_t(st.st_size) < sizeof(Header)) {
    close(fd);
    return Status::InvalidArgument("shared-memory segment " + name + " is too small for a header");
  }
  const size_t size = size_t(st.st_size);
  void* p = mmap(nullptr, size, PROT_READ | PROT_WRITE, MAP_SHARED, fd, 0);
  close(fd);
  if (p == MAP_FAILED) return Status::Unavailable(Errno("mmap", name));
  std::unique_ptr<Segment> s(new Segment());
  s->name_ = name;
  s->base_ = static_cast<uint8_t*>(p);
  s->size_ = size;  // unmapped by the destructor on every error below
  const Header* h = HeaderOf(s->base_);
  if (std::memcmp(h->magic, kMagic, sizeof(kMagic)) != 0) {
    return Status::InvalidArgument("shared-memory segment " + name + " is not a navsafe channel");
  }
  std::atomic_thread_fence(std::memory_order_acquire);
  if (h->version != kVersion || h->header_bytes != sizeof(Header)) {
    return Status::InvalidArgument("shared-memory segment " + name + " has version " +
                                   std::to_string(h->version) + ", this build speaks " +
                                   std::to_string(kVersion));
  }
  if (h->server_instance != server_instance) {
    return Status::InvalidArgument("shared-memory segment " + name +
                                   " belongs to another server instance");
  }
  Spec spec;
  spec.server_instance = h->server_instance;
  spec.epoch = h->epoch;
  spec.down_slots = h->down_slots;
  spec.down_slot_bytes = h->down_slot_bytes;
  spec.up_slots = h->up_slots;
  spec.up_slot_bytes = h->up_slot_bytes;
  NAVSAFE_RETURN_IF_ERROR(CheckSpec(spec, name));
  const Geometry g = GeometryOf(spec);
  if (g.total != h->total_bytes || g.total > size) {
    return Status::InvalidArgument("shared-memory segment " + name + " is " + std::to_string(size) +
                                   " bytes, its header describes " + std::to_string(g.total));
  }
  s->spec_ = spec;
  s->down_off_ = g.down_off;
  s->down_stride_ = g.down_stride;
  s->up_off_ = g.up_off;
  s->up_stride_ = g.up_stride;
  *out = std::move(s);
  return Status::Ok();
}

Segment::~Segment() {
  if (base_ != nullptr) munmap(base_, size_);
  if (owner_) shm_unlink(name_.c_str());
  if (lock_fd_ >= 0) close(lock_fd_);
}

Segment::Ring* Segment::ring(Dir d) const {
  Header* h = HeaderOf(base_);
  return d == Dir::kDown ? &h->down : &h->up;
}

uint8_t* Segment::slot(Dir d, uint32_t index) const {
  const uint32_t n = d == Dir::kDown ? spec_.down_slots : spec_.up_slots;
  const size_t off = d == Dir::kDown ? down_off_ : up_off_;
  const size_t stride = d == Dir::kDown ? down_stride_ : up_stride_;
  return base_ + off + stride * (index % n);
}

uint8_t* Segment::BeginWrite(Dir d) {
  Ring* r = ring(d);
  const uint32_t n = d == Dir::kDown ? spec_.down_slots : spec_.up_slots;
  const uint32_t head = r->head.load(std::memory_order_relaxed);
  const uint32_t tail = r->tail.load(std::memory_order_acquire);
  if (head - tail >= n) return nullptr;  // full (or a corrupt tail)
  return slot(d, head) + 8;
}

void Segment::CommitWrite(Dir d, uint32_t bytes) {
  Ring* r = ring(d);
  const uint32_t head = r->head.load(std::memory_order_relaxed);
  uint8_t* s = slot(d, head);
  const uint64_t len = bytes;
  std::memcpy(s, &len, sizeof(len));
  // seq_cst pairs with the consumer's sleepers increment: either it sees
  // the new head before sleeping, or this sees it asleep and wakes it.
  r->head.fetch_add(1, std::memory_order_seq_cst);
  if (r->sleepers.load(std::memory_order_seq_cst) != 0 &&
      r->polling.load(std::memory_order_relaxed) == 0) {
    FutexWakeAll(&r->head);
  }
}

const uint8_t* Segment::BeginRead(Dir d, uint32_t* bytes, bool* corrupt) {
  Ring* r = ring(d);
  *corrupt = false;
  const uint32_t n = d == Dir::kDown ? spec_.down_slots : spec_.up_slots;
  const uint32_t tail = r->tail.load(std::memory_order_relaxed);
  const uint32_t head = r->head.load(std::memory_order_acquire);
  if (head == tail) return nullptr;
  const uint8_t* s = slot(d, tail);
  uint64_t len = 0;
  std::memcpy(&len, s, sizeof(len));
  if (head - tail > n || len > slot_bytes(d)) {
    *corrupt = true;
    r->tail.store(head, std::memory_order_release);
    return nullptr;
  }
  *bytes = uint32_t(len);
  return s + 8;
}

void Segment::EndRead(Dir d) { ring(d)->tail.fetch_add(1, std::memory_order_release); }

bool Segment::Empty(Dir d) const {
  const Ring* r = ring(d);
  return r->head.load(std::memory_order_acquire) == r->tail.load(std::memory_order_relaxed);
}

bool Segment::Wait(Dir d, int64_t spin_ns, int64_t timeout_ns) {
  Ring* r = ring(d);
  const int64_t start = dds::MonotonicNs();
  const uint32_t tail = r->tail.load(std::memory_order_relaxed);
  for (int k = 0;; ++k) {
    if (r->head.load(std::memory_order_acquire) != tail) return true;
    CpuRelax();
    if ((k & 63) == 63 && dds::MonotonicNs() - start >= spin_ns) break;
  }
  for (;;) {
    const int64_t left = timeout_ns - (dds::MonotonicNs() - start);
    if (left <= 0) return false;
    r->sleepers.fetch_add(1, std::memory_order_seq_cst);
    const uint32_t head = r->head.load(std::memory_order_seq_cst);
    if (head == tail) FutexWait(&r->head, head, left);
    r->sleepers.fetch_sub(1, std::memory_order_seq_cst);
    if (r->head.load(std::memory_order_acquire) != tail) return true;
  }
}

void Segment::SetPolling(Dir d, bool on) {
  Ring* r = ring(d);
  if (on) {
    r->polling.fetch_add(1, std::memory_order_seq_cst);
    return;
  }
  r->polling.fetch_sub(1, std::memory_order_seq_cst);
  if (!Empty(d) && r->sleepers.load(std::memory_order_seq_cst) != 0) FutexWakeAll(&r->head);
}

std::string BootId() {
  std::ifstream f("/proc/sys/kernel/random/boot_id");
  std::string id;
  if (!(f >> id)) return "";
  return id.substr(0, 39);
}

}  // namespace shm
}  // namespace navsafe
