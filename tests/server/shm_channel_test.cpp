// The shared-memory lockstep channel without a server: rings carry
// messages in order across wrap-around, a full ring refuses writes,
// impossible indices and lengths are detected, foreign or mismatched
// segments are refused on open, the message codecs round-trip and refuse
// malformed messages, and a sleeping consumer is woken by a write.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <sys/mman.h>
#include <sys/resource.h>
#include <unistd.h>

#include <csignal>

#include <atomic>
#include <chrono>
#include <cstring>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "navsafe/idl/shm_lockstep.h"

namespace navsafe {
namespace shm {
namespace {

std::string UniqueName(const std::string& what) {
  std::random_device rd;
  return "/navsafe-test-" + what + "-" + std::to_string(getpid()) + "-" + std::to_string(rd());
}

Spec SmallSpec(uint32_t slots, uint32_t bytes) {
  Spec s;
  s.server_instance = 42;
  s.epoch = 3;
  s.down_slots = s.up_slots = slots;
  s.down_slot_bytes = s.up_slot_bytes = bytes;
  return s;
}

// The payload as the consumer sees it, "" when there is none.
std::string ReadOne(Segment* seg, Dir d) {
  uint32_t n = 0;
  bool corrupt = false;
  const uint8_t* p = seg->BeginRead(d, &n, &corrupt);
  EXPECT_FALSE(corrupt);
  if (p == nullptr) return "";
  std::string s(reinterpret_cast<const char*>(p), n);
  seg->EndRead(d);
  return s;
}

bool WriteOne(Segment* seg, Dir d, const std::string& payload) {
  uint8_t* p = seg->BeginWrite(d);
  if (p == nullptr) return false;
  std::memcpy(p, payload.data(), payload.size());
  seg->CommitWrite(d, uint32_t(payload.size()));
  return true;
}

TEST(ShmChannelTest, RingsCarryMessagesInOrderAcrossWrapAround) {
  const std::string name = UniqueName("order");
  std::unique_ptr<Segment> server, client;
  ASSERT_TRUE(Segment::Create(name, SmallSpec(4, 64), &server).ok());
  ASSERT_TRUE(Segment::Open(name, 42, &client).ok());
  EXPECT_EQ(client->epoch(), 3u);
  EXPECT_EQ(client->slot_bytes(Dir::kDown), 64u);
  for (int i = 0; i < 50; ++i) {
    // Up to the ring's depth in flight, then drained: indices wrap many times.
    const int burst = 1 + i % 4;
    for (int b = 0; b < burst; ++b) {
      ASSERT_TRUE(WriteOne(server.get(), Dir::kDown, "down " + std::to_string(i * 10 + b)));
      ASSERT_TRUE(WriteOne(client.get(), Dir::kUp, "up " + std::to_string(i * 10 + b)));
    }
    for (int b = 0; b < burst; ++b) {
      EXPECT_EQ(ReadOne(client.get(), Dir::kDown), "down " + std::to_string(i * 10 + b));
      EXPECT_EQ(ReadOne(server.get(), Dir::kUp), "up " + std::to_string(i * 10 + b));
    }
    EXPECT_TRUE(client->Empty(Dir::kDown));
    EXPECT_EQ(ReadOne(client.get(), Dir::kDown), "");
  }
}

TEST(ShmChannelTest, FullRingRefusesWritesUntilAMessageIsRead) {
  const std::string name = UniqueName("full");
  std::unique_ptr<Segment> server, client;
  ASSERT_TRUE(Segment::Create(name, SmallSpec(2, 16), &server).ok());
  ASSERT_TRUE(Segment::Open(name, 42, &client).ok());
  EXPECT_TRUE(WriteOne(server.get(), Dir::kDown, "a"));
  EXPECT_TRUE(WriteOne(server.get(), Dir::kDown, "b"));
  EXPECT_EQ(server->BeginWrite(Dir::kDown), nullptr);  // two unread: full
  EXPECT_EQ(ReadOne(client.get(), Dir::kDown), "a");
  EXPECT_TRUE(WriteOne(server.get(), Dir::kDown, "c"));
  EXPECT_EQ(ReadOne(client.get(), Dir::kDown), "b");
  EXPECT_EQ(ReadOne(client.get(), Dir::kDown), "c");
}

TEST(ShmChannelTest, ImpossibleIndicesOrLengthsAreDetectedAndSkipped) {
  const std::string name = UniqueName("corrupt");
  std::unique_ptr<Segment> server, client;
  ASSERT_TRUE(Segment::Create(name, SmallSpec(4, 32), &server).ok());
  ASSERT_TRUE(Segment::Open(name, 42, &client).ok());
  // A length word beyond the slot: what a foreign writer could leave.
  uint8_t* p = client->BeginWrite(Dir::kUp);
  ASSERT_NE(p, nullptr);
  client->CommitWrite(Dir::kUp, 1000);
  uint32_t n = 0;
  bool corrupt = false;
  EXPECT_EQ(server->BeginRead(Dir::kUp, &n, &corrupt), nullptr);
  EXPECT_TRUE(corrupt);
  EXPECT_TRUE(server->Empty(Dir::kUp));  // skipped to the head
  // The ring works again afterwards.
  ASSERT_TRUE(WriteOne(client.get(), Dir::kUp, "after"));
  EXPECT_EQ(ReadOne(server.get(), Dir::kUp), "after");
  // A head far ahead of the tail (more unread than slots).
  for (int i = 0; i < 3; ++i) ASSERT_TRUE(WriteOne(client.get(), Dir::kUp, "x"));
  {
    // Reach the ring through the mapping as a foreign process would.
    const int fd = shm_open(name.c_str(), O_RDWR, 0);
    ASSERT_GE(fd, 0);
    void* m = mmap(nullptr, 4096, PROT_READ | PROT_WRITE, MAP_SHARED, fd, 0);
    close(fd);
    ASSERT_NE(m, MAP_FAILED);
    // The up ring's head is the first word of the second Ring in the header;
    // find it by value: the up ring has seen 1 + 1 + 3 = 5 messages.
    auto* words = static_cast<uint32_t*>(m);
    int found = 0;
    for (int w = 0; w < 1024; ++w) {
      if (words[w] == 5u) {
        words[w] = 5u + 100u;
        ++found;
        break;
      }
    }
    ASSERT_EQ(found, 1);
    munmap(m, 4096);
  }
  EXPECT_EQ(server->BeginRead(Dir::kUp, &n, &corrupt), nullptr);
  EXPECT_TRUE(corrupt);
  EXPECT_TRUE(server->Empty(Dir::kUp));
}

TEST(ShmChannelTest, OpenRefusesMissingForeignTruncatedAndOtherInstances) {
  std::unique_ptr<Segment> seg;
  Status st = Segment::Open(UniqueName("missing"), 42, &seg);
  EXPECT_FALSE(st.ok());
  EXPECT_NE(st.message().find("shm_open"), std::string::npos) << st.message();

  const std::string name = UniqueName("real");
  std::unique_ptr<Segment> server;
  ASSERT_TRUE(Segment::Create(name, SmallSpec(2, 16), &server).ok());
  st = Segment::Open(name, 43, &seg);
  EXPECT_FALSE(st.ok());
  EXPECT_NE(st.message().find("another server instance"), std::string::npos) << st.message();
  // The name is taken: a second creator is refused, not merged.
  std::unique_ptr<Segment> twice;
  EXPECT_FALSE(Segment::Create(name, SmallSpec(2, 16), &twice).ok());

  // Not a navsafe channel: another program's shared memory.
  const std::string foreign = UniqueName("foreign");
  int fd = shm_open(foreign.c_str(), O_RDWR | O_CREAT | O_EXCL, 0600);
  ASSERT_GE(fd, 0);
  ASSERT_EQ(ftruncate(fd, 8192), 0);
  ASSERT_EQ(pwrite(fd, "not ours", 8, 0), 8);
  close(fd);
  st = Segment::Open(foreign, 42, &seg);
  EXPECT_FALSE(st.ok());
  EXPECT_NE(st.message().find("not a navsafe channel"), std::string::npos) << st.message();
  shm_unlink(foreign.c_str());

  // Truncated below its header, and shorter than its header describes.
  const std::string tiny = UniqueName("tiny");
  fd = shm_open(tiny.c_str(), O_RDWR | O_CREAT | O_EXCL, 0600);
  ASSERT_GE(fd, 0);
  ASSERT_EQ(ftruncate(fd, 16), 0);
  close(fd);
  st = Segment::Open(tiny, 42, &seg);
  EXPECT_FALSE(st.ok());
  EXPECT_NE(st.message().find("too small"), std::string::npos) << st.message();
  shm_unlink(tiny.c_str());

  const std::string cut = UniqueName("cut");
  std::unique_ptr<Segment> big;
  ASSERT_TRUE(Segment::Create(cut, SmallSpec(8, 4096), &big).ok());
  fd = shm_open(cut.c_str(), O_RDWR, 0);
  ASSERT_GE(fd, 0);
  ASSERT_EQ(ftruncate(fd, 4096), 0);
  close(fd);
  st = Segment::Open(cut, 42, &seg);
  EXPECT_FALSE(st.ok());
  EXPECT_NE(st.message().find("its header describes"), std::string::npos) << st.message();

  // Impossible geometry is refused at creation.
  EXPECT_FALSE(Segment::Create(UniqueName("zero"), SmallSpec(0, 16), &twice).ok());
  EXPECT_FALSE(Segment::Create(UniqueName("huge"), SmallSpec(2, kMaxSlotBytes + 1), &twice).ok());
}

TEST(ShmChannelTest, ASegmentThatCannotGrowIsAnErrorNotACrash) {
  // A file size limit stands in for a full /dev/shm: creation must fail
  // with a message (and leave no name behind), never leave a mapping whose
  // pages fault later.
  rlimit old{};
  ASSERT_EQ(getrlimit(RLIMIT_FSIZE, &old), 0);
  const auto prev = signal(SIGXFSZ, SIG_IGN);
  rlimit small = old;
  small.rlim_cur = 4096;
  ASSERT_EQ(setrlimit(RLIMIT_FSIZE, &small), 0);
  const std::string name = UniqueName("nospace");
  std::unique_ptr<Segment> seg;
  const Status st = Segment::Create(name, SmallSpec(16, 64 * 1024), &seg);
  setrlimit(RLIMIT_FSIZE, &old);
  signal(SIGXFSZ, prev);
  EXPECT_FALSE(st.ok());
  EXPECT_EQ(seg, nullptr);
  EXPECT_NE(st.message().find(name), std::string::npos) << st.message();
  const int fd = shm_open(name.c_str(), O_RDONLY, 0);
  EXPECT_LT(fd, 0) << "the failed segment's name was left behind";
  if (fd >= 0) close(fd);
}

// Every field set, each to a value of its own, so that a field the row
// layout drops or swaps shows.
msg::StepHeader HeaderOf(uint32_t env, uint32_t step) {
  msg::StepHeader h;
  const double b = 1000.0 * env + step;
  h.env_id(env);
  h.episode_id(1000 + env);
  h.step(step);
  h.sim_time_s(0.1 * step);
  h.reward().arrival(b + 0.01);
  h.reward().collision(b + 0.02);
  h.reward().progress(b + 0.03);
  h.reward().static_zone(b + 0.04);
  h.reward().dynamic_zone(b + 0.05);
  h.reward().near_obstacle(b + 0.06);
  h.reward().total(-0.25 * env);
  h.done(step % 3 == 0);
  h.truncated(step % 2 == 0);
  h.outcome(msg::OUTCOME_COLLISION);
  h.applied_v_mps(0.5);
  h.applied_w_radps(-0.125);
  h.action_source(msg::ACTION_HOLD);
  h.action_step(step + 7);
  h.action_clamped(step % 5 == 0);
  h.action_rejected(step % 4 == 0);
  h.robot().x_m(b + 0.1);
  h.robot().y_m(b + 0.2);
  h.robot().theta_rad(b + 0.3);
  h.robot().v_mps(b + 0.4);
  h.robot().w_radps(b + 0.5);
  h.goal_x_m(b + 0.6);
  h.goal_y_m(b + 0.7);
  h.min_scan_m(0.75f + float(env));
  h.num_humans_observed(env + 3);
  h.state_hash(0x1234567890abcdefull + env);
  return h;
}

TEST(ShmChannelTest, ObservationRowsRoundTripInChunksAndBadMessagesAreRefused) {
  const uint32_t dim = 37;  // odd: rows are padded to 8 bytes
  const int rows = 11;
  Spec spec = SmallSpec(8, ObsSlotBytes(4, int(dim)));  // 4 rows per message
  const std::string name = UniqueName("obs");
  std::unique_ptr<Segment> server, client;
  ASSERT_TRUE(Segment::Create(name, spec, &server).ok());
  ASSERT_TRUE(Segment::Open(name, 42, &client).ok());
  ObsWriter w(server.get(), dim);
  EXPECT_EQ(w.rows_per_message(), 4);
  for (int r = 0; r < rows; ++r) {
    float* dst = w.AddRow(HeaderOf(uint32_t(r), uint32_t(r * 2)));
    ASSERT_NE(dst, nullptr);
    for (uint32_t f = 0; f < dim; ++f) dst[f] = float(r) * 100.0f + float(f);
  }
  w.Flush();
  int seen = 0, messages = 0;
  uint32_t bytes = 0;
  bool corrupt = false;
  while (const uint8_t* p = client->BeginRead(Dir::kDown, &bytes, &corrupt)) {
    ObsMsgHeader h;
    Status st = ParseObsMsg(p, bytes, &h);
    ASSERT_TRUE(st.ok()) << st.ToString();
    EXPECT_EQ(h.epoch, 3u);
    EXPECT_EQ(h.server_instance, 42u);
    EXPECT_EQ(h.obs_dim, dim);
    EXPECT_EQ(h.row_bytes, RowBytes(dim));
    EXPECT_EQ(h.batch_seq, uint64_t(messages + 1));
    for (uint32_t k = 0; k < h.rows; ++k, ++seen) {
      msg::StepHeader got;
      ASSERT_TRUE(UnpackRowHeader(ObsRow(p, h, k), &got).ok());
      EXPECT_EQ(got, HeaderOf(uint32_t(seen), uint32_t(seen * 2)));
      const float* obs = ObsRowFloats(p, h, k);
      for (uint32_t f = 0; f < dim; ++f) ASSERT_EQ(obs[f], float(seen) * 100.0f + float(f));
    }
    // The same bytes, cut short, with a wrong row count or row size: refused.
    std::vector<uint8_t> bad(p, p + bytes);
    EXPECT_FALSE(ParseObsMsg(bad.data(), bytes - 1, &h).ok());
    EXPECT_FALSE(ParseObsMsg(bad.data(), 8, &h).ok());
    ObsMsgHeader lie;
    std::memcpy(&lie, bad.data(), sizeof(lie));
    lie.rows += 1;
    std::memcpy(bad.data(), &lie, sizeof(lie));
    EXPECT_FALSE(ParseObsMsg(bad.data(), bytes, &h).ok());
    lie.rows -= 1;
    lie.row_bytes -= 8;  // rows that would not hold their floats
    std::memcpy(bad.data(), &lie, sizeof(lie));
    EXPECT_FALSE(ParseObsMsg(bad.data(), bytes, &h).ok());
    lie.row_bytes += 8;
    lie.obs_dim = msg::BOUND_OBS_DIM + 1;
    std::memcpy(bad.data(), &lie, sizeof(lie));
    EXPECT_FALSE(ParseObsMsg(bad.data(), bytes, &h).ok());
    client->EndRead(Dir::kDown);
    ++messages;
  }
  EXPECT_FALSE(corrupt);
  EXPECT_EQ(seen, rows);
  EXPECT_EQ(messages, 3);  // 11 rows in messages of 4
}

TEST(ShmChannelTest, RowHeadersWithImpossibleEnumsOrFlagsAreRefused) {
  RowHeader r;
  PackRowHeader(HeaderOf(2, 6), &r);
  msg::StepHeader h;
  ASSERT_TRUE(UnpackRowHeader(r, &h).ok());
  RowHeader bad = r;
  bad.outcome = uint32_t(msg::OUTCOME_ABORTED) + 1;
  EXPECT_FALSE(UnpackRowHeader(bad, &h).ok());
  bad = r;
  bad.action_source = 0xffffffffu;
  EXPECT_FALSE(UnpackRowHeader(bad, &h).ok());
  bad = r;
  bad.truncated = 2;
  Status st = UnpackRowHeader(bad, &h);
  EXPECT_FALSE(st.ok());
  EXPECT_NE(st.message().find("env 2"), std::string::npos) << st.message();
}

TEST(ShmChannelTest, ObsWriterReportsAFullRing) {
  const uint32_t dim = 8;
  const std::string name = UniqueName("obsfull");
  std::unique_ptr<Segment> server;
  ASSERT_TRUE(Segment::Create(name, SmallSpec(2, ObsSlotBytes(1, int(dim))), &server).ok());
  ObsWriter w(server.get(), dim);
  ASSERT_EQ(w.rows_per_message(), 1);
  EXPECT_NE(w.AddRow(HeaderOf(0, 1)), nullptr);
  EXPECT_NE(w.AddRow(HeaderOf(1, 1)), nullptr);  // flushes the first
  EXPECT_EQ(w.AddRow(HeaderOf(2, 1)), nullptr);  // both slots taken
  w.Flush();
}

TEST(ShmChannelTest, ActionMessagesRoundTripAndBadOnesAreRefused) {
  const std::string name = UniqueName("act");
  std::unique_ptr<Segment> server, client;
  ASSERT_TRUE(Segment::Create(name, SmallSpec(4, ActSlotBytes(3)), &server).ok());
  ASSERT_TRUE(Segment::Open(name, 42, &client).ok());
  std::vector<ActEntry> a(7);
  for (size_t i = 0; i < a.size(); ++i)
    a[i] = {uint32_t(i), uint32_t(2 * i), 100 + i, 0.1 * i, -0.2};
  ASSERT_EQ(WriteActions(client.get(), 9, 1, a.data(), int(a.size())), 7);  // 3 messages
  size_t seen = 0;
  uint32_t bytes = 0;
  bool corrupt = false;
  while (const uint8_t* p = server->BeginRead(Dir::kUp, &bytes, &corrupt)) {
    ActMsgHeader h;
    const ActEntry* e = nullptr;
    ASSERT_TRUE(ParseActMsg(p, bytes, &h, &e).ok());
    EXPECT_EQ(h.epoch, 9u);
    for (uint32_t k = 0; k < h.count; ++k, ++seen) {
      EXPECT_EQ(e[k].env_id, a[seen].env_id);
      EXPECT_EQ(e[k].episode_id, a[seen].episode_id);
      EXPECT_EQ(e[k].v_mps, a[seen].v_mps);
    }
    EXPECT_FALSE(ParseActMsg(p, bytes - 1, &h, &e).ok());
    EXPECT_FALSE(ParseActMsg(p, 4, &h, &e).ok());
    server->EndRead(Dir::kUp);
  }
  EXPECT_EQ(seen, a.size());
  // A ring too small for the whole batch says how much went in: 4 slots of
  // 3 entries.
  std::vector<ActEntry> many(3 * 5);
  EXPECT_EQ(WriteActions(client.get(), 9, 2, many.data(), int(many.size())), 12);
}

TEST(ShmChannelTest, ASleepingConsumerIsWokenByAWriteAndTimesOutWithout) {
  const std::string name = UniqueName("wake");
  std::unique_ptr<Segment> server, client;
  ASSERT_TRUE(Segment::Create(name, SmallSpec(4, 16), &server).ok());
  ASSERT_TRUE(Segment::Open(name, 42, &client).ok());
  const auto t0 = std::chrono::steady_clock::now();
  EXPECT_FALSE(client->Wait(Dir::kDown, 0, 30 * 1000 * 1000));  // nothing: times out
  EXPECT_GE(std::chrono::steady_clock::now() - t0, std::chrono::milliseconds(25));
  std::thread writer([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(30));
    WriteOne(server.get(), Dir::kDown, "wake");
  });
  // Asleep on the futex (no polling) well before the write; woken by it,
  // long before the 20 s timeout.
  const auto t1 = std::chrono::steady_clock::now();
  EXPECT_TRUE(client->Wait(Dir::kDown, 0, int64_t(20) * 1000 * 1000 * 1000));
  EXPECT_LT(std::chrono::steady_clock::now() - t1, std::chrono::seconds(10));
  writer.join();
  EXPECT_EQ(ReadOne(client.get(), Dir::kDown), "wake");
  // Polling mode: the producer skips the wake-up; a poller sees the message.
  client->SetPolling(Dir::kDown, true);
  WriteOne(server.get(), Dir::kDown, "polled");
  EXPECT_TRUE(client->Wait(Dir::kDown, 1000 * 1000, 1000 * 1000));
  client->SetPolling(Dir::kDown, false);
  EXPECT_EQ(ReadOne(client.get(), Dir::kDown), "polled");
}

}  // namespace
}  // namespace shm
}  // namespace navsafe
