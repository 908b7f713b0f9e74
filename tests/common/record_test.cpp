// .navrec version 2 (issue 28): every entry carries a CRC-32, so a flipped
// bit is reported as corrupt instead of being read as other numbers; a
// version-1 file (no magic, no checksum) is still read; write errors (a
// full disk) are reported by the writer; WriteFileAtomic leaves the old
// file in place on error.
#include <google/protobuf/util/delimited_message_util.h>
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <iterator>

#include "navsafe/common/file_io.h"
#include "navsafe/common/record.h"
#include "navsafe/common/vec_env.h"
#include "test_util.h"

namespace navsafe {
namespace {

using testing::LoadProfile;

std::string TempPath(const std::string& name) {
  return std::string(::testing::TempDir()) + "navsafe_" + std::to_string(::getpid()) + "_" + name;
}

std::string ReadAll(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

// Two episodes of 10 steps into `path`.
void WriteTwoEpisodes(const std::string& path) {
  auto m = LoadProfile("paper");
  VecEnvOptions opt;
  opt.num_envs = 1;
  VecEnv venv(m, opt);
  ASSERT_TRUE(venv.ResetAll().ok());
  Env& env = venv.env(0);
  RecordWriter w;
  ASSERT_TRUE(w.Open(path).ok());
  for (int e = 0; e < 2; ++e) {
    ASSERT_TRUE(w.BeginEpisode(env).ok());
    for (int t = 0; t < 10; ++t) ASSERT_TRUE(w.AddStep(env, env.Step(Action{0.5, 0.1})).ok());
    ASSERT_TRUE(w.EndEpisode(Outcome::kTimeout, 10, env.state().path_length_m).ok());
  }
  ASSERT_TRUE(w.Close().ok());
}

TEST(RecordV2Test, StartsWithTheMagicAndRoundTrips) {
  const std::string path = TempPath("v2.navrec");
  WriteTwoEpisodes(path);
  const std::string bytes = ReadAll(path);
  ASSERT_GE(bytes.size(), sizeof(kRecordMagicV2));
  EXPECT_EQ(bytes.substr(0, 8), std::string(kRecordMagicV2, 8));
  std::vector<EpisodeRecord> eps;
  bool truncated = true;
  ASSERT_TRUE(ReadRecords(path, &eps, &truncated).ok());
  EXPECT_FALSE(truncated);
  ASSERT_EQ(eps.size(), 2u);
  EXPECT_TRUE(eps[1].complete);
  EXPECT_EQ(eps[1].steps.size(), 11u);
}

// Every single flipped bit past the magic is either reported as corrupt or
// as a truncated tail (a length whose bits now point past the end): never
// read silently as other data.
TEST(RecordV2Test, AFlippedBitIsReportedAsCorrupt) {
  const std::string path = TempPath("flip.navrec");
  WriteTwoEpisodes(path);
  const std::string good = ReadAll(path);
  std::vector<EpisodeRecord> ref;
  ASSERT_TRUE(ReadRecords(path, &ref).ok());
  const std::string bad_path = TempPath("flip_bad.navrec");
  int corrupt = 0, truncated_n = 0;
  // Every 7th byte (all bits of it), to keep the test short.
  for (size_t i = sizeof(kRecordMagicV2); i < good.size(); i += 7) {
    for (int bit = 0; bit < 8; ++bit) {
      std::string b = good;
      b[i] = char(b[i] ^ (1 << bit));
      std::ofstream(bad_path, std::ios::binary | std::ios::trunc) << b;
      std::vector<EpisodeRecord> eps;
      bool truncated = false;
      const Status st = ReadRecords(bad_path, &eps, &truncated);
      if (!st.ok()) {
        EXPECT_EQ(st.code(), Status::kCorrupt) << st.ToString();
        ++corrupt;
        continue;
      }
      ASSERT_TRUE(truncated) << "byte " << i << " bit " << bit << " read silently";
      ++truncated_n;
    }
  }
  EXPECT_GT(corrupt, 0);
  // The message names the entry and its offset.
  std::string b = good;
  b[good.size() / 2] = char(b[good.size() / 2] ^ 0x10);
  std::ofstream(bad_path, std::ios::binary | std::ios::trunc) << b;
  std::vector<EpisodeRecord> eps;
  const Status st = ReadRecords(bad_path, &eps);
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.message().find("entry"), std::string::npos) << st.ToString();
  EXPECT_NE(st.message().find("byte"), std::string::npos) << st.ToString();
  (void)truncated_n;
}

TEST(RecordV2Test, VersionOneFilesAreStillRead) {
  // A version-1 stream: length-delimited entries, no magic, no checksum.
  const std::string path = TempPath("v1.navrec");
  {
    std::ofstream o(path, std::ios::binary | std::ios::trunc);
    record::RecordEntry h;
    h.mutable_header()->set_seed(42);
    record::RecordEntry s;
    s.mutable_step()->set_step(0);
    record::RecordEntry f;
    f.mutable_footer()->set_outcome(1);
    for (const auto* e : {&h, &s, &f})
      ASSERT_TRUE(google::protobuf::util::SerializeDelimitedToOstream(*e, &o));
  }
  std::vector<EpisodeRecord> eps;
  bool truncated = true;
  ASSERT_TRUE(ReadRecords(path, &eps, &truncated).ok());
  EXPECT_FALSE(truncated);
  ASSERT_EQ(eps.size(), 1u);
  EXPECT_EQ(eps[0].header.seed(), 42u);
  EXPECT_TRUE(eps[0].complete);
  // Appending to it keeps version 1 (no magic in the middle of the file).
  auto m = LoadProfile("paper");
  VecEnvOptions opt;
  opt.num_envs = 1;
  VecEnv venv(m, opt);
  ASSERT_TRUE(venv.ResetAll().ok());
  RecordWriter w;
  ASSERT_TRUE(w.Open(path, true).ok());
  ASSERT_TRUE(w.BeginEpisode(venv.env(0)).ok());
  ASSERT_TRUE(w.EndEpisode(Outcome::kTimeout, 0, 0.0).ok());
  ASSERT_TRUE(w.Close().ok());
  ASSERT_TRUE(ReadRecords(path, &eps, &truncated).ok());
  EXPECT_EQ(eps.size(), 2u);
}

// A version-1 entry whose length is beyond any entry's is corrupt, like in
// version 2; it used to be parsed under that length, so that a 33-byte file
// (found by record_fuzz) made protobuf reserve ~50 MB for a string it
// declared, per read.
TEST(RecordV2Test, VersionOneEntryLengthIsBounded) {
  const std::string path = TempPath("v1-huge.navrec");
  {
    std::ofstream o(path, std::ios::binary | std::ios::trunc);
    // Length 2^31 - 1, then field 5 (length-delimited) claiming ~70 MB.
    const unsigned char b[] = {0xff, 0xff, 0xff, 0xff, 0x07, 0x2a, 0xff, 0xff, 0xa4, 0x21, 0x00};
    o.write(reinterpret_cast<const char*>(b), sizeof(b));
  }
  std::vector<EpisodeRecord> eps;
  bool truncated = false;
  const Status st = ReadRecords(path, &eps, &truncated);
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.message().find("is impossible"), std::string::npos) << st.ToString();
  // A v1 file cut inside an entry still reads as truncated.
  {
    std::ofstream o(path, std::ios::binary | std::ios::trunc);
    record::RecordEntry h;
    h.mutable_header()->set_seed(7);
    ASSERT_TRUE(google::protobuf::util::SerializeDelimitedToOstream(h, &o));
    const unsigned char cut[] = {0x10, 0x0a};  // 16 bytes announced, 1 there
    o.write(reinterpret_cast<const char*>(cut), sizeof(cut));
  }
  ASSERT_TRUE(ReadRecords(path, &eps, &truncated).ok());
  EXPECT_TRUE(truncated);
  ASSERT_EQ(eps.size(), 1u);
  EXPECT_EQ(eps[0].header.seed(), 7u);
}

TEST(RecordV2Test, AFullDiskIsAWriteError) {
  auto m = LoadProfile("paper");
  VecEnvOptions opt;
  opt.num_envs = 1;
  VecEnv venv(m, opt);
  ASSERT_TRUE(venv.ResetAll().ok());
  RecordWriter w;
  ASSERT_TRUE(w.Open("/dev/full").ok());
  Status st = w.BeginEpisode(venv.env(0));
  for (int t = 0; t < 10 && st.ok(); ++t) st = w.AddStep(venv.env(0), venv.env(0).Step({0.3, 0}));
  if (st.ok()) st = w.EndEpisode(Outcome::kTimeout, 10, 0.0);
  EXPECT_FALSE(st.ok());
  EXPECT_EQ(st.code(), Status::kIoError);
  EXPECT_NE(st.message().find("/dev/full"), std::string::npos) << st.ToString();
}

TEST(FileIoTest, WriteFileAtomicReplacesOrLeavesTheOldFile) {
  const std::string dir = TempPath("atomic");
  ASSERT_TRUE(MakeOutDir(dir).ok());
  const std::string path = dir + "/result.json";
  ASSERT_TRUE(WriteFileAtomic(path, "old").ok());
  ASSERT_TRUE(WriteFileAtomic(path, "new contents").ok());
  EXPECT_EQ(ReadAll(path), "new contents");
  // A folder that cannot be written: an error naming the path, the old
  // file as it was, no temporary file left. (root ignores permissions:
  // then the write goes through, which proves nothing either way.)
  ASSERT_EQ(::chmod(dir.c_str(), 0555), 0);
  const bool root = ::geteuid() == 0;
  const Status st = WriteFileAtomic(path, "never");
  ::chmod(dir.c_str(), 0755);
  if (!root) {
    EXPECT_EQ(st.code(), Status::kIoError);
    EXPECT_NE(st.message().find(path), std::string::npos) << st.ToString();
    EXPECT_EQ(ReadAll(path), "new contents");
  }
  // /dev/full as the folder's stand-in is not possible; a path in a
  // missing folder is: an error, nothing created.
  const Status st2 = WriteFileAtomic(dir + "/missing/result.json", "x");
  EXPECT_EQ(st2.code(), Status::kIoError);
  EXPECT_NE(st2.message().find("unchanged"), std::string::npos) << st2.ToString();
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator(dir, ec))
    EXPECT_EQ(e.path().filename().string().find(".tmp-"), std::string::npos) << e.path();
}

}  // namespace
}  // namespace navsafe
