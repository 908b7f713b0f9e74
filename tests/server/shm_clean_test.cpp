// CleanZombieShm: the shared-memory files of dead Fast DDS processes are
// removed, those of live ones (a real participant of this process included)
// and every other file are kept; NAVSAFE_CLEAN_ZOMBIE_SHM is parsed.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <sys/file.h>
#include <sys/time.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <set>
#include <string>
#include <thread>

#include "navsafe/idl/dds_setup.h"
#include "navsafe/idl/shm_channel.h"
#include "test_support.h"

namespace navsafe {
namespace dds {
namespace {

namespace fs = std::filesystem;

void MakeFile(const std::string& path, size_t bytes, bool old) {
  std::ofstream(path) << std::string(bytes, 'x');
  if (old) {
    const timeval tv[2] = {{std::time(nullptr) - 600, 0}, {std::time(nullptr) - 600, 0}};
    ASSERT_EQ(::utimes(path.c_str(), tv), 0) << path;
  }
}

TEST(ShmCleanTest, RemovesZombieSegmentsAndPortsKeepsLiveYoungAndForeignFiles) {
  const navsafe::testing::TestDds t = navsafe::testing::MakeTestDds("shm");
  const std::string d = t.dir;
  // A dead participant's segment and a dead listener's port.
  MakeFile(d + "/fastrtps_0123456789abcdef", 1000, true);
  MakeFile(d + "/fastrtps_0123456789abcdef_el", 0, true);
  MakeFile(d + "/fastrtps_port17011", 300, true);
  MakeFile(d + "/fastrtps_port17011_el", 0, true);
  MakeFile(d + "/sem.fastrtps_port17011_mutex", 32, true);
  // A live owner holds its lock.
  MakeFile(d + "/fastrtps_fedcba9876543210", 1000, true);
  MakeFile(d + "/fastrtps_fedcba9876543210_el", 0, true);
  const int held = ::open((d + "/fastrtps_fedcba9876543210_el").c_str(), O_RDONLY);
  ASSERT_GE(held, 0);
  ASSERT_EQ(::flock(held, LOCK_EX | LOCK_NB), 0);
  // Unlocked but just created: an owner may be about to lock it.
  MakeFile(d + "/fastrtps_00000000000000aa", 1000, false);
  MakeFile(d + "/fastrtps_00000000000000aa_el", 0, false);
  // Not Fast DDS segment names.
  MakeFile(d + "/fastrtps_notasegment_el", 0, true);
  MakeFile(d + "/fastrtps_portx1_el", 0, true);
  MakeFile(d + "/other.txt", 10, true);

  const ShmCleanResult r = CleanZombieShm(d, 10.0);
  EXPECT_EQ(r.segments_removed, 1);
  EXPECT_EQ(r.ports_removed, 1);
  EXPECT_EQ(r.in_use, 2);  // the held lock and the young one
  EXPECT_EQ(r.bytes_freed, 1000u + 300u + 32u);
  std::set<std::string> left;
  for (const auto& e : fs::directory_iterator(d)) left.insert(e.path().filename().string());
  const std::set<std::string> want = {"fastrtps_fedcba9876543210",
                                      "fastrtps_fedcba9876543210_el",
                                      "fastrtps_00000000000000aa",
                                      "fastrtps_00000000000000aa_el",
                                      "fastrtps_notasegment_el",
                                      "fastrtps_portx1_el",
                                      "other.txt"};
  EXPECT_EQ(left, want);

  // Once its owner is gone, the held one is a zombie as well.
  ::close(held);
  EXPECT_EQ(CleanZombieShm(d, 10.0).segments_removed, 1);
  EXPECT_FALSE(fs::exists(d + "/fastrtps_fedcba9876543210"));
  EXPECT_EQ(CleanZombieShm("/nonexistent/dir").in_use, 0);  // no directory: nothing to do
}

TEST(ShmCleanTest, ALiveParticipantsFilesSurviveInDevShm) {
  // Fast DDS must hold the lock the cleaner tests: the files a real
  // shared-memory participant of this process creates are all kept.
  // This process's lock files: the "_el" files it holds open (Fast DDS keeps
  // the descriptor of every lock it holds). Other test processes create and
  // delete theirs meanwhile, so a before/after listing of /dev/shm is no guide.
  auto my_locks = [] {
    std::set<std::string> s;
    std::error_code ec;
    for (fs::directory_iterator it("/proc/self/fd", ec), end; !ec && it != end; it.increment(ec)) {
      std::error_code lec;
      const fs::path target = fs::read_symlink(it->path(), lec);
      if (lec || target.parent_path() != "/dev/shm") continue;
      const std::string n = target.filename().string();
      if (n.rfind("fastrtps_", 0) == 0 && n.size() > 3 && n.substr(n.size() - 3) == "_el")
        s.insert(n);
    }
    return s;
  };
  ASSERT_TRUE(my_locks().empty());
  const navsafe::testing::TestDds t = navsafe::testing::MakeTestDds("shm-live");
  DdsOptions o;
  o.domain_id = t.domain;
  o.partition = t.partition;
  o.transport = Transport::kLoopback;
  o.clean_zombie_shm = false;
  fdds::DomainParticipant* p = nullptr;
  ASSERT_TRUE(CreateParticipant(o, nullptr, fdds::StatusMask::none(), &p).ok());
  const std::set<std::string> mine = my_locks();
  ASSERT_FALSE(mine.empty()) << "the participant made no shared-memory files";
  // Old enough for the cleaner (2 s), while another test's brand-new files
  // (younger than 2 s) stay protected.
  std::this_thread::sleep_for(std::chrono::milliseconds(2500));
  const ShmCleanResult r = CleanZombieShm("/dev/shm", 2.0);
  EXPECT_GE(r.in_use, int(mine.size()));
  for (const std::string& n : mine) {
    EXPECT_TRUE(fs::exists("/dev/shm/" + n)) << n;
    EXPECT_TRUE(fs::exists("/dev/shm/" + n.substr(0, n.size() - 3))) << n;
  }
  DeleteParticipant(p);
}

TEST(ShmCleanTest, LockstepChannelsOfDeadServersGoThoseOfLiveOnesStay) {
  // A live server's channel (Segment::Create holds a shared flock on it)
  // and one whose server died (no lock), both older than the cleaner's age.
  const std::string tag = std::to_string(getpid()) + "-" + std::to_string(std::random_device()());
  const std::string live = "navsafe-clean-live-" + tag, dead = "navsafe-clean-dead-" + tag;
  std::unique_ptr<shm::Segment> seg;
  shm::Spec spec;
  spec.server_instance = 1;
  spec.down_slot_bytes = spec.up_slot_bytes = 64;
  ASSERT_TRUE(shm::Segment::Create("/" + live, spec, &seg).ok());
  MakeFile("/dev/shm/" + dead, 4096, true);
  const timeval tv[2] = {{std::time(nullptr) - 600, 0}, {std::time(nullptr) - 600, 0}};
  ASSERT_EQ(::utimes(("/dev/shm/" + live).c_str(), tv), 0);
  const ShmCleanResult r = CleanZombieShm("/dev/shm", 10.0);
  EXPECT_GE(r.channels_removed, 1);
  EXPECT_FALSE(fs::exists("/dev/shm/" + dead));
  EXPECT_TRUE(fs::exists("/dev/shm/" + live));
  seg.reset();  // its server stops: the name goes with it
  EXPECT_FALSE(fs::exists("/dev/shm/" + live));
}

TEST(ShmCleanTest, EnvironmentSwitchesItOff) {
  DdsOptions o;
  EXPECT_TRUE(o.clean_zombie_shm);
  setenv("NAVSAFE_CLEAN_ZOMBIE_SHM", "0", 1);
  ASSERT_TRUE(ApplyEnvironment(&o).ok());
  EXPECT_FALSE(o.clean_zombie_shm);
  setenv("NAVSAFE_CLEAN_ZOMBIE_SHM", "yes", 1);
  const Status st = ApplyEnvironment(&o);
  EXPECT_EQ(st.code(), Status::kInvalidArgument);
  EXPECT_NE(st.message().find("NAVSAFE_CLEAN_ZOMBIE_SHM='yes'"), std::string::npos) << st.message();
  unsetenv("NAVSAFE_CLEAN_ZOMBIE_SHM");
}

}  // namespace
}  // namespace dds
}  // namespace navsafe
