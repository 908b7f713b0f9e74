// Unit tests of the learn/act plumbing without a network: the normaliser
// statistics merge (against hand-computed values) and the frame format
// over a socketpair (round trip, bad magic, oversized length, truncation);
// NAVSAFE_SHM into the DDS commands' options.
#include <gtest/gtest.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cstdlib>
#include <cstring>

#include "distributed_wire.h"
#include "navsafe/agent/dds_cli.h"
#include "navsafe/agent/distributed.h"
#include "navsafe/client/client.h"

namespace navsafe {
namespace agent {
namespace {

// NAVSAFE_SHM reaches the options of the DDS commands (train, act, run),
// whose clients do not read the environment themselves.
TEST(DdsFlagsTest, NavsafeShmChoosesTheChannel) {
  const char* had = std::getenv("NAVSAFE_SHM");
  const std::string saved = had != nullptr ? had : "";
  DdsBackendOptions o;
  unsetenv("NAVSAFE_SHM");
  ASSERT_TRUE(cli::DdsBackendOptionsFromFlags({}, &o).ok());
  EXPECT_TRUE(o.shm);  // the default
  setenv("NAVSAFE_SHM", "0", 1);
  ASSERT_TRUE(cli::DdsBackendOptionsFromFlags({}, &o).ok());
  EXPECT_FALSE(o.shm);
  setenv("NAVSAFE_SHM", "1", 1);
  ASSERT_TRUE(cli::DdsBackendOptionsFromFlags({}, &o).ok());
  EXPECT_TRUE(o.shm);
  setenv("NAVSAFE_SHM", "yes", 1);
  const Status st = cli::DdsBackendOptionsFromFlags({}, &o);
  EXPECT_FALSE(st.ok());
  EXPECT_NE(st.message().find("NAVSAFE_SHM"), std::string::npos) << st.message();
  bool shm = true;
  setenv("NAVSAFE_SHM", "0", 1);
  ASSERT_TRUE(client::ShmFromEnvironment(&shm).ok());
  EXPECT_FALSE(shm);
  if (had != nullptr) {
    setenv("NAVSAFE_SHM", saved.c_str(), 1);
  } else {
    unsetenv("NAVSAFE_SHM");
  }
}

pb::RunningStats Stats(double count, std::vector<double> mean, std::vector<double> var) {
  pb::RunningStats s;
  s.set_count(count);
  for (double m : mean) s.add_mean(m);
  for (double v : var) s.add_var(v);
  return s;
}

// {1, 3} (mean 2, var 1) merged with {5, 7, 9} (mean 7, var 8/3) is
// {1, 3, 5, 7, 9}: mean 5, population variance 8.
TEST(MergeNormalizerStateTest, MatchesTheStatisticsOfTheUnion) {
  pb::NormalizerState into, delta;
  *into.mutable_scan() = Stats(2, {2.0, 0.0}, {1.0, 0.0});
  *delta.mutable_scan() = Stats(3, {7.0, 0.0}, {8.0 / 3.0, 0.0});
  // An empty group in the learner takes the delta as is.
  *delta.mutable_robot() = Stats(4, {1.5}, {0.25});
  ASSERT_TRUE(MergeNormalizerState(delta, &into).ok());
  EXPECT_DOUBLE_EQ(into.scan().count(), 5.0);
  EXPECT_DOUBLE_EQ(into.scan().mean(0), 5.0);
  EXPECT_NEAR(into.scan().var(0), 8.0, 1e-12);
  EXPECT_DOUBLE_EQ(into.scan().mean(1), 0.0);
  EXPECT_DOUBLE_EQ(into.scan().var(1), 0.0);
  EXPECT_DOUBLE_EQ(into.robot().count(), 4.0);
  EXPECT_DOUBLE_EQ(into.robot().mean(0), 1.5);
  EXPECT_DOUBLE_EQ(into.robot().var(0), 0.25);
  // A delta without samples changes nothing.
  pb::NormalizerState before = into;
  ASSERT_TRUE(MergeNormalizerState(pb::NormalizerState(), &into).ok());
  EXPECT_EQ(into.SerializeAsString(), before.SerializeAsString());
}

TEST(MergeNormalizerStateTest, RejectsMismatchedOrNonFiniteDeltas) {
  pb::NormalizerState into, delta;
  *into.mutable_scan() = Stats(2, {2.0, 0.0}, {1.0, 0.0});
  *delta.mutable_scan() = Stats(3, {7.0}, {1.0});
  Status st = MergeNormalizerState(delta, &into);
  EXPECT_EQ(st.code(), Status::kInvalidArgument);
  EXPECT_NE(st.message().find("scan"), std::string::npos) << st.message();
  *delta.mutable_scan() = Stats(3, {7.0, std::nan("")}, {1.0, 1.0});
  EXPECT_EQ(MergeNormalizerState(delta, &into).code(), Status::kInvalidArgument);
  *delta.mutable_scan() = Stats(3, {7.0, 1.0}, {1.0, -1.0});
  EXPECT_EQ(MergeNormalizerState(delta, &into).code(), Status::kInvalidArgument);
}

// Listen and Connect on a named address: a dotted quad and a host name
// (localhost, from /etc/hosts) reach the same loopback listener; a host
// without an address is a clear error, not a crash or a hang.
TEST(WireAddressTest, ListensAndConnectsByAddressOrName) {
  int lfd = -1, port = 0;
  ASSERT_TRUE(wire::Listen("127.0.0.1", 0, &lfd, &port).ok());
  ASSERT_GT(port, 0);
  for (const char* host : {"127.0.0.1", "localhost"}) {
    int c = -1, s = -1;
    ASSERT_TRUE(wire::Connect(host, port, 5.0, &c).ok()) << host;
    ASSERT_TRUE(wire::Accept(lfd, 5.0, &s).ok()) << host;
    dist::Message m;
    m.mutable_fragment()->set_version(7);
    ASSERT_TRUE(wire::Send(c, m).ok());
    dist::Message got;
    ASSERT_TRUE(wire::Recv(s, 5.0, &got).ok());
    EXPECT_EQ(got.fragment().version(), 7);
    wire::Close(c);
    wire::Close(s);
  }
  wire::Close(lfd);
  in_addr ip{};
  const Status st = wire::ResolveIpv4("", &ip);
  EXPECT_EQ(st.code(), Status::kInvalidArgument);
  int fd = -1;
  EXPECT_EQ(wire::Listen("", 0, &fd, &port).code(), Status::kInvalidArgument);
}

class WireTest : public ::testing::Test {
 protected:
  void SetUp() override { ASSERT_EQ(::socketpair(AF_UNIX, SOCK_STREAM, 0, fd_), 0); }
  void TearDown() override {
    ::close(fd_[0]);
    ::close(fd_[1]);
  }
  int fd_[2] = {-1, -1};
};

// A header that announces 1 GiB and sends a few bytes used to make the
// reader allocate (and zero) the whole GiB before any byte arrived; the
// payload now grows as it arrives.
TEST_F(WireTest, AHugeFrameHeaderAllocatesOnlyWhatArrives) {
  struct rusage before {};
  ::getrusage(RUSAGE_SELF, &before);
  char head[16] = {'N', 'S', 'D', 'W', 0, 0, 0, 0};
  const uint64_t len = wire::kMaxFrame;  // the largest allowed
  std::memcpy(head + 8, &len, 8);
  ASSERT_EQ(::write(fd_[0], head, sizeof(head)), ssize_t(sizeof(head)));
  const std::string some(1000, 'x');
  ASSERT_EQ(::write(fd_[0], some.data(), some.size()), ssize_t(some.size()));
  ::shutdown(fd_[0], SHUT_WR);
  dist::Message got;
  const Status st = wire::Recv(fd_[1], 5.0, &got);
  EXPECT_EQ(st.code(), Status::kUnavailable) << st.ToString();
  struct rusage after {};
  ::getrusage(RUSAGE_SELF, &after);
  // ru_maxrss: the peak, in KiB.
  EXPECT_LT(after.ru_maxrss - before.ru_maxrss, 64 * 1024)
      << "peak RSS grew by " << (after.ru_maxrss - before.ru_maxrss) / 1024 << " MiB";
  // Above the limit: refused from the header alone.
  const uint64_t too_big = wire::kMaxFrame + 1;
  int p[2];
  ASSERT_EQ(::socketpair(AF_UNIX, SOCK_STREAM, 0, p), 0);
  std::memcpy(head + 8, &too_big, 8);
  ASSERT_EQ(::write(p[0], head, sizeof(head)), ssize_t(sizeof(head)));
  EXPECT_EQ(wire::Recv(p[1], 5.0, &got).code(), Status::kCorrupt);
  ::close(p[0]);
  ::close(p[1]);
}

TEST_F(WireTest, MessagesRoundTrip) {
  dist::Message m;
  dist::Fragment* f = m.mutable_fragment();
  f->set_version(42);
  const float v[3] = {1.5f, -2.0f, 3.25f};
  f->set_values(wire::FloatBytes(v, 3));
  ASSERT_TRUE(wire::Send(fd_[0], m).ok());
  dist::Message got;
  ASSERT_TRUE(wire::Recv(fd_[1], 1.0, &got).ok());
  ASSERT_TRUE(got.has_fragment());
  EXPECT_EQ(got.fragment().version(), 42);
  float back[3];
  ASSERT_TRUE(wire::ToFloats(got.fragment().values(), 3, "values", back).ok());
  EXPECT_EQ(std::memcmp(back, v, sizeof(v)), 0);
  EXPECT_EQ(wire::ToFloats(got.fragment().values(), 4, "values", back).code(),
            Status::kInvalidArgument);
}

TEST_F(WireTest, NothingToReadIsATimeoutNotAnError) {
  dist::Message got;
  bool timed_out = false;
  EXPECT_FALSE(wire::Recv(fd_[1], 0.05, &got, &timed_out).ok());
  EXPECT_TRUE(timed_out);
}

TEST_F(WireTest, ForeignBytesAreCorrupt) {
  const char junk[16] = "GET / HTTP/1.1\r";
  ASSERT_EQ(::write(fd_[0], junk, 16), 16);
  dist::Message got;
  bool timed_out = true;
  const Status st = wire::Recv(fd_[1], 1.0, &got, &timed_out);
  EXPECT_EQ(st.code(), Status::kCorrupt);
  EXPECT_FALSE(timed_out);
}

TEST_F(WireTest, OversizedFramesAreRefusedBeforeReading) {
  char head[16];
  const uint32_t magic = 0x5744534eu, zero = 0;
  const uint64_t len = wire::kMaxFrame + 1;
  std::memcpy(head, &magic, 4);
  std::memcpy(head + 4, &zero, 4);
  std::memcpy(head + 8, &len, 8);
  ASSERT_EQ(::write(fd_[0], head, 16), 16);
  dist::Message got;
  const Status st = wire::Recv(fd_[1], 1.0, &got);
  EXPECT_EQ(st.code(), Status::kCorrupt);
  EXPECT_NE(st.message().find("exceeds"), std::string::npos) << st.message();
}

TEST_F(WireTest, ATruncatedFrameIsAClosedConnection) {
  dist::Message m;
  m.mutable_stop()->set_reason("a reason long enough to be cut");
  ASSERT_TRUE(wire::Send(fd_[0], m).ok());
  // Read back the frame, resend only part of it on a fresh pair.
  char buf[256];
  const ssize_t n = ::read(fd_[1], buf, sizeof(buf));
  ASSERT_GT(n, 20);
  int p[2];
  ASSERT_EQ(::socketpair(AF_UNIX, SOCK_STREAM, 0, p), 0);
  ASSERT_EQ(::write(p[0], buf, size_t(n - 5)), n - 5);
  ::close(p[0]);
  dist::Message got;
  const Status st = wire::Recv(p[1], 1.0, &got);
  ::close(p[1]);
  EXPECT_EQ(st.code(), Status::kUnavailable);
  EXPECT_NE(st.message().find("closed"), std::string::npos) << st.message();
}

}  // namespace
}  // namespace agent
}  // namespace navsafe
