// Episode recorders by format (navsafe/evaluator/recorder.h), the ROS 2
// schemas of the MCAP recordings and the MCAP episode recorder's contract:
// what a recorded episode holds, when the file appears, and its errors. The file as Foxglove's
// reader sees it is checked by ctest mcap_reader_* (tests/tools).
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <memory>
#include <set>
#include <string>

#include "navsafe/common/env.h"
#include "navsafe/common/mcap.h"
#include "navsafe/common/scenario.h"
#include "navsafe/evaluator/mcap_recorder.h"
#include "navsafe/evaluator/record_replay.h"
#include "navsafe/evaluator/recorder.h"
#include "navsafe/evaluator/results_io.h"
#include "navsafe/evaluator/ros2_schemas.h"

namespace navsafe {
namespace {

std::string TempPath(const std::string& name) {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  return std::string(::testing::TempDir()) + "navsafe_rec_" + std::to_string(::getpid()) + "_" +
         info->name() + "_" + name;
}

TEST(RecordFormat, ByNameOrForced) {
  RecordFormat f = RecordFormat::kNavrec;
  ASSERT_TRUE(ParseRecordFormat("mcap", &f).ok());
  EXPECT_EQ(f, RecordFormat::kMcap);
  ASSERT_TRUE(ParseRecordFormat("auto", &f).ok());
  EXPECT_EQ(f, RecordFormat::kAuto);
  const Status bad = ParseRecordFormat("bag", &f);
  EXPECT_EQ(bad.code(), Status::kInvalidArgument);
  EXPECT_NE(bad.message().find("auto|navrec|mcap"), std::string::npos);
  EXPECT_EQ(ResolveRecordFormat("out/ep.mcap", RecordFormat::kAuto), RecordFormat::kMcap);
  EXPECT_EQ(ResolveRecordFormat("out/ep.navrec", RecordFormat::kAuto), RecordFormat::kNavrec);
  EXPECT_EQ(ResolveRecordFormat("mcap", RecordFormat::kAuto), RecordFormat::kNavrec);
  EXPECT_EQ(ResolveRecordFormat("out/ep.mcap", RecordFormat::kNavrec), RecordFormat::kNavrec);
  EXPECT_EQ(ResolveRecordFormat("out/ep.rec", RecordFormat::kMcap), RecordFormat::kMcap);
}

TEST(Ros2Schemas, LaserScanIsItsDefinitionThenHeaderThenTime) {
  std::string text;
  ASSERT_TRUE(ros2::Ros2MsgSchema("sensor_msgs/msg/LaserScan", &text).ok());
  const std::string sep = std::string(80, '=') + "\n";
  EXPECT_EQ(text,
            "std_msgs/Header header\n"
            "float32 angle_min\nfloat32 angle_max\nfloat32 angle_increment\n"
            "float32 time_increment\nfloat32 scan_time\n"
            "float32 range_min\nfloat32 range_max\n"
            "float32[] ranges\nfloat32[] intensities\n" +
                sep + "MSG: std_msgs/msg/Header\nbuiltin_interfaces/Time stamp\nstring frame_id\n" +
                sep + "MSG: builtin_interfaces/msg/Time\nint32 sec\nuint32 nanosec\n");
}

TEST(Ros2Schemas, EveryTypeResolvesAndEachDependencyAppearsOnce) {
  for (const std::string& t : ros2::KnownRos2Types()) {
    std::string text;
    ASSERT_TRUE(ros2::Ros2MsgSchema(t, &text).ok()) << t;
    size_t at = 0;
    std::set<std::string> seen;
    while ((at = text.find("\nMSG: ", at)) != std::string::npos) {
      const size_t end = text.find('\n', at + 1);
      EXPECT_TRUE(seen.insert(text.substr(at + 6, end - at - 6)).second) << t;
      at = end;
    }
  }
  std::string text;
  ASSERT_TRUE(ros2::Ros2MsgSchema("visualization_msgs/msg/MarkerArray", &text).ok());
  for (const char* dep :
       {"visualization_msgs/msg/Marker", "visualization_msgs/msg/MeshFile",
        "visualization_msgs/msg/UVCoordinate", "sensor_msgs/msg/CompressedImage",
        "std_msgs/msg/ColorRGBA", "builtin_interfaces/msg/Duration", "geometry_msgs/msg/Pose"}) {
    EXPECT_NE(text.find(std::string("MSG: ") + dep + "\n"), std::string::npos) << dep;
  }
  EXPECT_EQ(ros2::Ros2MsgSchema("sensor_msgs/msg/Image", &text).code(), Status::kNotFound);
}

std::shared_ptr<Model> Paper() {
  auto m = std::make_shared<Model>();
  const Status st =
      LoadModel(std::string(NAVSAFE_SOURCE_DIR) + "/configs/profiles/paper.pbtxt", m.get());
  if (!st.ok()) throw std::runtime_error(st.ToString());
  return m;
}

// Plays one straight-to-goal episode of seed 3 into `rec`; its steps.
int32_t PlayOne(std::shared_ptr<Model> model, EpisodeRecorder* rec) {
  std::shared_ptr<const StaticWorld> world;
  EXPECT_TRUE(BuildConfigWorld(*model, &world).ok());
  auto sc = std::make_shared<Scenario>();
  EXPECT_TRUE(GenerateRandomScenario(*model, world, 5, 3, sc.get()).ok());
  Env env(model);
  EXPECT_TRUE(env.Reset(sc, 3, 0).ok());
  EXPECT_TRUE(rec->BeginEpisode(env).ok());
  StepInfo info;
  do {
    info = env.Step(StraightToGoalAction(env));
    EXPECT_TRUE(rec->AddStep(env, info).ok());
  } while (!info.done);
  EXPECT_TRUE(rec->EndEpisode(info.outcome, env.state().step, env.state().path_length_m).ok());
  return env.state().step;
}

TEST(McapEpisodeRecorder, AnEpisodeIsAMessageSetPerStepAndFivePerEpisode) {
  const std::string path = TempPath("one.mcap");
  std::unique_ptr<EpisodeRecorder> rec;
  ASSERT_TRUE(OpenEpisodeRecorder(path, RecordFormat::kAuto, &rec).ok());
  auto* mcap = dynamic_cast<McapEpisodeRecorder*>(rec.get());
  ASSERT_NE(mcap, nullptr);
  const int32_t steps = PlayOne(Paper(), rec.get());
  ASSERT_GT(steps, 10);
  // Flushed per episode: the chunk is on disk before Close().
  EXPECT_GE(mcap->writer().chunk_count(), 1u);
  EXPECT_FALSE(std::filesystem::exists(path));
  // Per step (the reset state included): scan, odom, tf, people, record;
  // per episode: world, two episode events, the record's header and footer.
  EXPECT_EQ(mcap->writer().message_count(), uint64_t(5 * (steps + 1) + 5));
  ASSERT_TRUE(rec->Close().ok());
  EXPECT_TRUE(std::filesystem::exists(path));
  EXPECT_FALSE(std::filesystem::exists(path + ".partial"));
  std::filesystem::remove(path);
}

TEST(McapEpisodeRecorder, ANavrecNameGetsTheNavrecWriter) {
  std::unique_ptr<EpisodeRecorder> rec;
  const std::string path = TempPath("one.navrec");
  ASSERT_TRUE(OpenEpisodeRecorder(path, RecordFormat::kAuto, &rec).ok());
  EXPECT_NE(dynamic_cast<RecordWriter*>(rec.get()), nullptr);
  PlayOne(Paper(), rec.get());
  ASSERT_TRUE(rec->Close().ok());
  std::vector<EpisodeRecord> eps;
  ASSERT_TRUE(ReadRecords(path, &eps).ok());
  ASSERT_EQ(eps.size(), 1u);
  EXPECT_TRUE(eps[0].complete);
  std::filesystem::remove(path);
}

TEST(McapEpisodeRecorder, ReplaysToTheSameResultsAsTheNavrecOfTheSameEpisodes) {
  // navsafe-eval replay, report --tracks and serve-replay read an MCAP
  // recording's /navsafe/record channel: the same entries as a .navrec.
  std::vector<std::string> csv;
  for (const char* name : {"two.navrec", "two.mcap"}) {
    const std::string path = TempPath(name);
    std::unique_ptr<EpisodeRecorder> rec;
    ASSERT_TRUE(OpenEpisodeRecorder(path, RecordFormat::kAuto, &rec).ok());
    auto model = Paper();
    PlayOne(model, rec.get());
    PlayOne(model, rec.get());
    ASSERT_TRUE(rec->Close().ok());
    eval::ReplayOptions opt;
    opt.source = "same";
    std::vector<eval::EpisodeResult> eps;
    eval::ReplayStats st;
    ASSERT_TRUE(eval::ReplayRecordFile(path, opt, &eps, &st).ok()) << name;
    EXPECT_EQ(eps.size(), 2u) << name;
    EXPECT_FALSE(st.read.truncated) << name;
    EXPECT_EQ(st.read.orphan_entries, 0) << name;
    csv.push_back(eval::EpisodesCsv(eps));
    std::filesystem::remove(path);
  }
  EXPECT_EQ(csv[0], csv[1]);
  EXPECT_NE(csv[0].find("success"), std::string::npos) << csv[0];
}

TEST(McapEpisodeRecorder, AnMcapFileWithoutNavsafeRecordsIsRefusedForReplay) {
  const std::string path = TempPath("foreign.mcap");
  mcap::Writer w;
  ASSERT_TRUE(w.Open(path).ok());
  uint16_t c = 0;
  ASSERT_TRUE(w.AddChannel(0, "/x", "json", {}, &c).ok());
  ASSERT_TRUE(w.WriteMessage(c, 0, 0, "{}", 2).ok());
  ASSERT_TRUE(w.Close().ok());
  std::vector<eval::EpisodeResult> eps;
  const Status st = eval::ReplayRecordFile(path, eval::ReplayOptions(), &eps, nullptr);
  EXPECT_EQ(st.code(), Status::kInvalidArgument);
  EXPECT_NE(st.message().find("not a navsafe recording"), std::string::npos) << st.ToString();
}

TEST(McapEpisodeRecorder, MangledRecordingsAreErrorsOrCutsNeverCrashes) {
  // The record_fuzz seed, mutated deterministically: every result is a
  // Status (under the sanitizer builds, also no memory error).
  std::ifstream in(std::string(NAVSAFE_SOURCE_DIR) + "/tests/fuzz/corpus/record_fuzz/v1.mcap",
                   std::ios::binary);
  const std::string seed((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  ASSERT_GT(seed.size(), 100u);
  const std::string path = TempPath("mangled.mcap");
  uint64_t x = 88172645463325252ull;  // xorshift64
  auto next = [&] {
    x ^= x << 13;
    x ^= x >> 7;
    x ^= x << 17;
    return x;
  };
  int errors = 0, cut = 0;
  for (int i = 0; i < 600; ++i) {
    std::string b = seed;
    const int edits = 1 + int(next() % 4);
    for (int k = 0; k < edits; ++k) {
      const size_t at = 8 + next() % (b.size() - 8);  // keep the magic: reach the parser
      if (next() % 5 == 0) {
        b.resize(at);
      } else {
        b[at] = char(next() & 0xff);
      }
    }
    std::ofstream(path, std::ios::binary | std::ios::trunc) << b;
    std::vector<eval::EpisodeResult> eps;
    eval::ReplayStats st;
    const Status s = eval::ReplayRecordFile(path, eval::ReplayOptions(), &eps, &st);
    errors += !s.ok();
    cut += s.ok() && st.read.truncated;
  }
  // Most mutations hit a chunk (its CRC) or a length; some only cut.
  EXPECT_GT(errors, 100);
  EXPECT_GT(cut, 10);
  std::filesystem::remove(path);
}

TEST(McapEpisodeRecorder, ABadPathIsAnErrorNamingIt) {
  std::unique_ptr<EpisodeRecorder> rec;
  const std::string path = TempPath("missing_dir") + "/x.mcap";
  const Status st = OpenEpisodeRecorder(path, RecordFormat::kAuto, &rec);
  ASSERT_FALSE(st.ok());
  EXPECT_EQ(st.code(), Status::kIoError);
  EXPECT_NE(st.message().find(path), std::string::npos) << st.ToString();
}

TEST(McapEpisodeRecorder, CallsOutOfOrderAreErrorsNotCrashes) {
  McapEpisodeRecorder rec;
  ASSERT_TRUE(rec.Open(TempPath("order.mcap")).ok());
  EXPECT_FALSE(rec.EndEpisode(Outcome::kSuccess, 0, 0.0).ok());
  Env env(Paper());
  StepInfo info;
  EXPECT_FALSE(rec.AddStep(env, info).ok());
  EXPECT_TRUE(rec.Close().ok());
}

}  // namespace
}  // namespace navsafe
