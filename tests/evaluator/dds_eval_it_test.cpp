// End to end over DDS, several processes: navsafe-server + the example
// planner + navsafe-eval. Benchmark mode over a seeded set produces the
// outputs and the HTML report; a restarted evaluator resumes from its
// persisted records without double counting; a server that dies leaves its
// running episode incomplete (neither success nor collision). Each test uses
// its own DDS domain and partition on the loopback transport and bounds
// every wait.
#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <map>
#include <set>
#include <string>
#include <thread>

#include "eval_test_util.h"
#include "navsafe/common/child_process.h"
#include "navsafe/common/scenario.h"
#include "navsafe/evaluator/json.h"
#include "navsafe/evaluator/results_io.h"

namespace navsafe {
namespace eval {
namespace {

const std::string kBin = NAVSAFE_BINARY_DIR;
const std::string kSrc = NAVSAFE_SOURCE_DIR;

std::string TempDir() { return testutil::MakeTempDir("navsafe_eval_dds"); }

// A domain per test process (ctest runs tests in parallel): 100..199.
int Domain(int salt) { return 100 + int((getpid() * 7 + salt) % 100); }

struct Rig {
  std::string dir;
  int domain;
  std::string partition;
  std::string server_id = "evalit";
  std::vector<std::string> Dds() const {
    return {"--domain", std::to_string(domain), "--partition",
            partition,  "--transport",          "loopback"};
  }
  // `hold`: a planner that leaves mid-episode leaves it paused (no action
  // timeout, client-lost policy PAUSE) instead of aborted.
  std::string ServerConfig(bool hold) const {
    const std::string p = dir + "/server.pbtxt";
    WriteTextFile(p, "env_config: \"" + kSrc +
                         "/configs/profiles/table1.pbtxt\"\n"
                         "num_envs: 1\nmode: MODE_LOCKSTEP\nthreads: 1\nevaluation_stream: true\n"
                         "stream_benchmark: true\nauto_reset: false\n" +
                         (hold ? "action_timeout_s: 0\nclient_lost_policy: CLIENT_LOST_PAUSE\n"
                               : "action_timeout_s: 5.0\ntimeout_policy: TIMEOUT_STOP\n"
                                 "client_lost_policy: CLIENT_LOST_RESET\n") +
                         "status_period_s: 0.5\nscenario_dir: \"" + kSrc +
                         "/configs/scenarios\"\n");
    return p;
  }
  std::vector<std::string> ServerArgv(bool hold = false) const {
    std::vector<std::string> a = {kBin + "/server/navsafe-server", "--config", ServerConfig(hold),
                                  "--server-id", server_id};
    for (const auto& s : Dds()) a.push_back(s);
    return a;
  }
  std::vector<std::string> PlannerArgv(int max_steps = 0) const {
    std::vector<std::string> a = {kBin + "/server/navsafe-example-planner",
                                  "--episodes",
                                  "0",
                                  "--steps",
                                  std::to_string(max_steps),
                                  "--server",
                                  server_id,
                                  "--timeout",
                                  "30"};
    for (const auto& s : Dds()) a.push_back(s);
    return a;
  }
  std::string Join(const std::vector<std::string>& v) const {
    std::string s;
    for (const auto& w : v) s += (s.empty() ? "" : " ") + w;
    return s;
  }
};

Rig MakeRig(int salt) {
  Rig r;
  r.dir = TempDir();
  r.domain = Domain(salt);
  r.partition = "evalit" + std::to_string(getpid()) + "_" + std::to_string(salt);
  return r;
}

// Runs navsafe-eval with `args`; returns its exit code (bounded by timeout_s).
// `env` adds to the environment (the commands it starts inherit it).
int RunEval(const Rig& rig, const std::vector<std::string>& args, const std::string& log,
            double timeout_s, const std::map<std::string, std::string>& env = {}) {
  server::ChildProcess p;
  std::vector<std::string> argv = {kBin + "/evaluator/navsafe-eval"};
  argv.insert(argv.end(), args.begin(), args.end());
  std::map<std::string, std::string> e = {{"NAVSAFE_SECURITY", ""}};
  for (const auto& [k, v] : env) e[k] = v;
  EXPECT_TRUE(p.Start(argv, e, rig.dir + "/" + log).ok());
  int code = -1;
  if (!p.Wait(timeout_s, &code)) {
    p.Kill();
    ADD_FAILURE() << "navsafe-eval timed out; log:\n" << p.ReadLog();
    return -1;
  }
  if (code != 0) std::printf("navsafe-eval log:\n%s\n", p.ReadLog().c_str());
  return code;
}

AggregateResult LoadResult(const std::string& path) {
  AggregateResult a;
  const Status st = LoadAggregateJson(path, &a);
  EXPECT_TRUE(st.ok()) << st.ToString();
  return a;
}

// navsafe-eval benchmark over `episodes` of the seeded set, driven by the
// example planner on a server the evaluator starts.
std::vector<std::string> BenchmarkArgs(const Rig& rig, int episodes, const std::string& out_dir) {
  std::vector<std::string> args = {"benchmark",
                                   "--episodes",
                                   std::to_string(episodes),
                                   "--label",
                                   "example",
                                   "--variant",
                                   "raw",
                                   "--config",
                                   kSrc + "/configs/profiles/table1.pbtxt",
                                   "--out-dir",
                                   out_dir,
                                   "--no-monitor",
                                   "--timeout",
                                   "60",
                                   "--server-cmd",
                                   rig.Join(rig.ServerArgv()),
                                   "--planner-cmd",
                                   rig.Join(rig.PlannerArgv())};
  for (const auto& s : rig.Dds()) args.push_back(s);
  return args;
}

// episodes.csv without its first column (the server key, which holds the
// server's random instance).
std::vector<std::string> CsvRowsWithoutServer(const std::string& path) {
  std::string csv;
  EXPECT_TRUE(ReadTextFile(path, &csv).ok()) << path;
  std::vector<std::string> rows;
  size_t at = 0;
  while (at < csv.size()) {
    size_t end = csv.find('\n', at);
    if (end == std::string::npos) end = csv.size();
    const std::string line = csv.substr(at, end - at);
    const size_t comma = line.find(',');
    rows.push_back(comma == std::string::npos ? line : line.substr(comma));
    at = end + 1;
  }
  return rows;
}

// With DDS Security (certificates from `navsafe security init` in the
// test): the evaluator, the server and the example planner it starts join
// with their roles' identities, and the benchmark finishes with every
// episode complete. An unsecured evaluator meets none of them.
TEST(DdsEval, SecuredBenchmarkRunsEndToEnd) {
  const Rig rig = MakeRig(9);
  const std::string sec = rig.dir + "/security";
  {
    server::ChildProcess init;
    ASSERT_TRUE(
        init.Start({kBin + "/tools/navsafe", "security", "init", sec}, {}, rig.dir + "/init.log")
            .ok());
    int code = -1;
    if (!init.Wait(60.0, &code)) init.Kill();
    ASSERT_EQ(code, 0) << init.ReadLog();
  }
  const std::map<std::string, std::string> secured = {{"NAVSAFE_SECURITY", sec}};
  ASSERT_EQ(RunEval(rig, BenchmarkArgs(rig, 3, rig.dir), "bench.log", 120, secured), 0);
  const AggregateResult a = LoadResult(rig.dir + "/result.json");
  EXPECT_EQ(a.episodes, 3);
  EXPECT_EQ(a.complete, 3);
  std::string log;
  ASSERT_TRUE(ReadTextFile(rig.dir + "/bench.log", &log).ok());
  EXPECT_NE(log.find("joins as role evaluator"), std::string::npos) << log;
}

TEST(DdsEval, BenchmarkProducesOutputsAndReport) {
  const Rig rig = MakeRig(1);
  ASSERT_EQ(RunEval(rig, BenchmarkArgs(rig, 8, rig.dir), "bench.log", 90), 0);
  const AggregateResult a = LoadResult(rig.dir + "/result.json");
  EXPECT_EQ(a.episodes, 8);
  EXPECT_EQ(a.complete, 8);
  EXPECT_EQ(a.success + a.collision + a.timeout + a.error, 8);
  ASSERT_EQ(a.classes.size(), 3u);
  for (const auto& c : a.classes)
    EXPECT_EQ(c.episodes_present, 8);    // 3 adults, 2 children, 2 elders
  EXPECT_EQ(a.zone_flag_mismatches, 0);  // our zone geometry agrees with the server's flags
  // The CSV lists the set in order: the first seed is index 0 of the
  // evaluation stream with base seed 1 (the same as navsafe-sim --benchmark).
  std::vector<EpisodeResult> none;
  std::string csv;
  ASSERT_TRUE(ReadTextFile(rig.dir + "/episodes.csv", &csv).ok());
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 9);
  // The report from these results.
  ASSERT_EQ(
      RunEval(rig,
              {"report", "--result", rig.dir + "/result.json", "--out", rig.dir + "/report.html"},
              "report.log", 30),
      0);
  std::string html;
  ASSERT_TRUE(ReadTextFile(rig.dir + "/report.html", &html).ok());
  EXPECT_NE(html.find("example"), std::string::npos);
  EXPECT_NE(html.find("<svg "), std::string::npos);
}

TEST(DdsEval, BatchAndPerEnvWorldTopicsGiveTheSameEpisodes) {
  // The world-state batch topic (the default) carries exactly the states of
  // the per-env topic: the same seeded episodes, measured from either, give
  // identical per-episode rows (samples, distances, zone times).
  std::vector<std::string> rows[2];
  const char* topics[2] = {"batch", "per-env"};
  for (int t = 0; t < 2; ++t) {
    const Rig rig = MakeRig(10 + t);
    // (An output folder that does not exist yet is created.)
    const std::string out = rig.dir + "/results/" + topics[t];
    std::vector<std::string> args = BenchmarkArgs(rig, 4, out);
    args.push_back("--world-topic");
    args.push_back(topics[t]);
    ASSERT_EQ(RunEval(rig, args, "bench.log", 90), 0) << topics[t];
    const AggregateResult a = LoadResult(out + "/result.json");
    EXPECT_EQ(a.complete, 4) << topics[t];
    rows[t] = CsvRowsWithoutServer(out + "/episodes.csv");
    std::string log;
    ASSERT_TRUE(ReadTextFile(rig.dir + "/bench.log", &log).ok());
    EXPECT_NE(
        log.find(std::string("world states from navsafe/world_state") + (t == 0 ? "_batch" : " (")),
        std::string::npos)
        << log;
  }
  ASSERT_EQ(rows[0].size(), 5u);  // header and 4 episodes
  EXPECT_EQ(rows[0], rows[1]);
}

TEST(DdsEval, RestartedEvaluatorResumesWithoutDoubleCounting) {
  const Rig rig = MakeRig(2);
  server::ChildProcess srv, planner;
  ASSERT_TRUE(srv.Start(rig.ServerArgv(), {}, rig.dir + "/server.log").ok());
  ASSERT_TRUE(planner.Start(rig.PlannerArgv(), {}, rig.dir + "/planner.log").ok());
  const std::string persist = rig.dir + "/episodes.jsonl";
  std::vector<std::string> args = {"benchmark", "--episodes", "6",     "--persist",
                                   persist,     "--out-dir",  rig.dir, "--no-monitor",
                                   "--timeout", "60"};
  for (const auto& s : rig.Dds()) args.push_back(s);
  ASSERT_EQ(RunEval(rig, args, "eval1.log", 90), 0);
  const AggregateResult first = LoadResult(rig.dir + "/result.json");
  EXPECT_EQ(first.complete, 6);

  // The second evaluator reloads the records; the server's TRANSIENT_LOCAL
  // episode events replay finished episodes to it: none is counted twice.
  ASSERT_EQ(RunEval(rig, args, "eval2.log", 90), 0);
  const AggregateResult second = LoadResult(rig.dir + "/result.json");
  EXPECT_EQ(second.episodes, 6);
  EXPECT_EQ(second.complete, 6);
  EXPECT_EQ(second.success, first.success);
  EXPECT_NEAR(second.d_avg_m.value, first.d_avg_m.value, 1e-9);
  // The persisted file holds every episode once.
  std::vector<EpisodeResult> lines;
  int64_t bad = 0;
  ASSERT_TRUE(LoadEpisodeLines(persist, &lines, &bad).ok());
  EXPECT_EQ(bad, 0);
  std::set<std::string> keys;
  for (const auto& r : lines) EXPECT_TRUE(keys.insert(r.key.ToString()).second) << r.key.ToString();
  planner.Stop(5.0);
  srv.Stop(5.0);
}

// A lockstep server on the dz policy's env (its observation's zone model)
// that starts no episode by itself; `server_line` adds to its config.
std::vector<std::string> SchedServerArgv(const Rig& rig, const std::string& server_line) {
  const std::string cfg = rig.dir + "/sched_server.pbtxt";
  WriteTextFile(cfg, "env_config: \"" + kSrc +
                         "/policies/table1/dz.env_config.pbtxt\"\n"
                         "num_envs: 2\nmode: MODE_LOCKSTEP\nthreads: 1\nauto_reset: false\n"
                         "action_timeout_s: 5.0\ntimeout_policy: TIMEOUT_STOP\n"
                         "client_lost_policy: CLIENT_LOST_RESET\nstatus_period_s: 0.5\n" +
                         server_line);
  std::vector<std::string> server = {kBin + "/server/navsafe-server", "--config", cfg,
                                     "--server-id", rig.server_id};
  for (const auto& d : rig.Dds()) server.push_back(d);
  return server;
}

// navsafe-eval benchmark --schedule over `episodes` of `set` on `server`
// (the DDS flags appended; no planner yet).
std::vector<std::string> SchedArgs(const Rig& rig, const std::string& set, int episodes,
                                   int timeout_s, const std::vector<std::string>& server) {
  std::vector<std::string> args = {"benchmark",
                                   "--set",
                                   set,
                                   "--schedule",
                                   "--episodes",
                                   std::to_string(episodes),
                                   "--variant",
                                   "dz",
                                   "--config",
                                   kSrc + "/configs/profiles/table1.pbtxt",
                                   "--out-dir",
                                   rig.dir,
                                   "--no-monitor",
                                   "--timeout",
                                   std::to_string(timeout_s),
                                   "--server-cmd",
                                   rig.Join(server)};
  for (const auto& d : rig.Dds()) args.push_back(d);
  return args;
}

// The evaluator schedules the seeded set itself (keep_owner resets through
// the control topic) on a server that never starts an episode by itself;
// our agent follows without resetting and keeps the envs. `set` is the
// evaluator's --set, `server_line` what the server config adds for it.
void ExpectScheduledBenchmark(const std::string& set, const std::string& server_line,
                              const std::string& set_name) {
  const Rig rig = MakeRig(set == "paper" ? 4 : 8);
  const std::vector<std::string> server = SchedServerArgv(rig, server_line);
  std::vector<std::string> planner = {
      kBin + "/agent/navsafe-agent",     "run",        "--backend", "dds", "--checkpoint",
      kSrc + "/policies/table1/dz.ckpt", "--episodes", "100000"};
  for (const auto& d : rig.Dds()) planner.push_back(d);
  std::vector<std::string> args = SchedArgs(rig, set, 6, 90, server);
  args.push_back("--planner-cmd");
  args.push_back(rig.Join(planner));
  ASSERT_EQ(RunEval(rig, args, "sched.log", 120), 0);
  const AggregateResult a = LoadResult(rig.dir + "/result.json");
  EXPECT_EQ(a.episodes, 6);
  EXPECT_EQ(a.complete, 6);
  EXPECT_EQ(a.config.set_name, set_name);
  // Exactly the set's seeds 0..5, whatever env played them.
  std::string csv;
  ASSERT_TRUE(ReadTextFile(rig.dir + "/episodes.csv", &csv).ok());
  std::set<std::string> want;
  for (uint64_t k = 0; k < 6; ++k)
    want.insert("," + std::to_string(EpisodeSeed(SeedStream::kEvaluation, 1, k)) + ",");
  for (const auto& w : want) EXPECT_NE(csv.find(w), std::string::npos) << w << "\n" << csv;
  // The planner drove them: it counts only episodes it acted in.
  std::string log;
  ASSERT_TRUE(ReadTextFile(rig.dir + "/sched.log", &log).ok());
  EXPECT_NE(log.find("scheduled 6 episode(s)"), std::string::npos) << log;
  std::string plog;
  ASSERT_TRUE(ReadTextFile(rig.dir + "/planner.log", &plog).ok());
  EXPECT_NE(plog.find("episode 6:"), std::string::npos) << plog;
}

// --schedule under DDS Security: the evaluator's control client joins as the
// scheduler (keep_owner RESETs only), the agent as the learner.
TEST(DdsEval, SecuredScheduledBenchmarkRunsEndToEnd) {
  const Rig rig = MakeRig(10);
  const std::string sec = rig.dir + "/security";
  {
    server::ChildProcess init;
    ASSERT_TRUE(
        init.Start({kBin + "/tools/navsafe", "security", "init", sec}, {}, rig.dir + "/init.log")
            .ok());
    int code = -1;
    if (!init.Wait(60.0, &code)) init.Kill();
    ASSERT_EQ(code, 0) << init.ReadLog();
  }
  const std::vector<std::string> server = SchedServerArgv(rig, "");
  std::vector<std::string> planner = {
      kBin + "/agent/navsafe-agent",     "run",        "--backend", "dds", "--checkpoint",
      kSrc + "/policies/table1/dz.ckpt", "--episodes", "100000"};
  for (const auto& d : rig.Dds()) planner.push_back(d);
  std::vector<std::string> args = SchedArgs(rig, "paper", 3, 90, server);
  args.push_back("--planner-cmd");
  args.push_back(rig.Join(planner));
  ASSERT_EQ(RunEval(rig, args, "sched.log", 120, {{"NAVSAFE_SECURITY", sec}}), 0);
  const AggregateResult a = LoadResult(rig.dir + "/result.json");
  EXPECT_EQ(a.episodes, 3);
  EXPECT_EQ(a.complete, 3);
  std::string log;
  ASSERT_TRUE(ReadTextFile(rig.dir + "/sched.log", &log).ok());
  EXPECT_NE(log.find("scheduled 3 episode(s)"), std::string::npos) << log;
  EXPECT_NE(log.find("joins as role scheduler"), std::string::npos) << log;
}

TEST(DdsEval, ScheduledBenchmarkStartsEveryEpisodeWhileThePlannerDrives) {
  ExpectScheduledBenchmark("paper", "", "benchmark-7 x6");
}

// The crossing set over DDS: the server's benchmark_crossing makes its
// RESET_BENCHMARK play it (EnvHostTest.BenchmarkResetPlaysTheHostsSet
// checks the people), the evaluator names it.
TEST(DdsEval, ScheduledCrossingSetOverDds) {
  ExpectScheduledBenchmark("crossing", "benchmark_crossing: true\n", "crossing-7 x6");
}

// A server that plays another set than the evaluator's --set (here the
// paper set, its config without benchmark_crossing) is told in the log and
// never scheduled: no paper episode is counted as a crossing one.
TEST(DdsEval, ScheduleSkipsAServerOfAnotherSet) {
  const Rig rig = MakeRig(9);
  const std::vector<std::string> args = SchedArgs(rig, "crossing", 2, 8, SchedServerArgv(rig, ""));
  EXPECT_EQ(RunEval(rig, args, "other_set.log", 60), 1);  // the set was not done
  std::string log;
  ASSERT_TRUE(ReadTextFile(rig.dir + "/other_set.log", &log).ok());
  EXPECT_NE(log.find("plays the paper set, not --set crossing"), std::string::npos) << log;
  EXPECT_NE(log.find("scheduled 0 episode(s)"), std::string::npos) << log;
  EXPECT_NE(log.find("1 server(s) not scheduled"), std::string::npos) << log;
}

// A scheduled benchmark with --persist that is killed (SIGKILL) and started
// again resumes: the seeds with a complete persisted result are not played
// again, the run ends with the whole set, and each seed is persisted once.
TEST(DdsEval, KilledScheduledBenchmarkResumesFromItsPersistedLines) {
  const Rig rig = MakeRig(11);
  server::ChildProcess srv, planner;
  ASSERT_TRUE(srv.Start(SchedServerArgv(rig, ""), {}, rig.dir + "/server.log").ok());
  std::vector<std::string> pl = {
      kBin + "/agent/navsafe-agent",     "run",        "--backend", "dds", "--checkpoint",
      kSrc + "/policies/table1/dz.ckpt", "--episodes", "100000"};
  for (const auto& d : rig.Dds()) pl.push_back(d);
  ASSERT_TRUE(planner.Start(pl, {}, rig.dir + "/planner.log").ok());
  const std::string persist = rig.dir + "/episodes.jsonl";
  const int kEpisodes = 8;
  std::vector<std::string> argv = {kBin + "/evaluator/navsafe-eval",
                                   "benchmark",
                                   "--set",
                                   "paper",
                                   "--schedule",
                                   "--episodes",
                                   std::to_string(kEpisodes),
                                   "--variant",
                                   "dz",
                                   "--config",
                                   kSrc + "/configs/profiles/table1.pbtxt",
                                   "--out-dir",
                                   rig.dir,
                                   "--no-monitor",
                                   "--timeout",
                                   "100",
                                   "--persist",
                                   persist};
  for (const auto& d : rig.Dds()) argv.push_back(d);
  auto persisted = [&] {
    std::vector<EpisodeResult> lines;
    int64_t bad = 0;
    LoadEpisodeLines(persist, &lines, &bad);
    return lines;
  };
  server::ChildProcess first;
  ASSERT_TRUE(first.Start(argv, {}, rig.dir + "/eval1.log").ok());
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(90);
  while (persisted().size() < 3 && std::chrono::steady_clock::now() < until && first.running())
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  ASSERT_TRUE(first.running()) << first.ReadLog();
  first.Kill();
  const size_t before = persisted().size();
  ASSERT_GE(before, 3u);
  std::set<uint64_t> done_before;
  for (const EpisodeResult& r : persisted())
    if (r.complete) done_before.insert(r.seed);
  ASSERT_LT(before, size_t(kEpisodes)) << "the run finished before the kill";

  server::ChildProcess second;
  ASSERT_TRUE(second.Start(argv, {}, rig.dir + "/eval2.log").ok());
  int code = -1;
  ASSERT_TRUE(second.Wait(120.0, &code)) << second.ReadLog();
  const std::string log = second.ReadLog();
  ASSERT_EQ(code, 0) << log;
  EXPECT_NE(log.find("resumed"), std::string::npos) << log;
  const AggregateResult a = LoadResult(rig.dir + "/result.json");
  EXPECT_EQ(a.episodes, kEpisodes);
  // Every episode counted is complete, except (seen on the loaded 2-core
  // machine, about 1 run in 6) one whose last world states came after the
  // evaluator's end grace: "missing tail", a known limit of the live
  // evaluator, not of resuming.
  int64_t tail_only = 0;
  for (const EpisodeResult& r : persisted()) {
    if (!r.complete && r.incomplete_reason.rfind("missing tail", 0) == 0) ++tail_only;
  }
  EXPECT_GE(a.complete + tail_only, kEpisodes);
  // The seeds finished before the kill were not played again (a.episodes
  // above: every seed has a result). (An episode in flight
  // at the kill may finish as well as its re-scheduled copy: the first
  // complete result per seed counts.)
  std::map<uint64_t, int> complete_per_seed;
  for (const EpisodeResult& r : persisted())
    if (r.complete) ++complete_per_seed[r.seed];
  for (int k = 0; k < kEpisodes; ++k) {
    const uint64_t seed = EpisodeSeed(SeedStream::kEvaluation, 1, uint64_t(k));
    if (done_before.count(seed)) {
      EXPECT_EQ(complete_per_seed[seed], 1) << "seed index " << k;
    }
  }
  planner.Stop(5.0);
  srv.Stop(5.0);
}

// A --persist file that cannot be appended to any more (its folder was
// removed mid-run) ends the run with an error naming it.
TEST(DdsEval, PersistFailureEndsTheRunWithAnError) {
  const Rig rig = MakeRig(12);
  server::ChildProcess srv, planner;
  ASSERT_TRUE(srv.Start(rig.ServerArgv(), {}, rig.dir + "/server.log").ok());
  ASSERT_TRUE(planner.Start(rig.PlannerArgv(), {}, rig.dir + "/planner.log").ok());
  const std::string pdir = rig.dir + "/persist";
  ASSERT_EQ(std::system(("mkdir -p " + pdir).c_str()), 0);
  const std::string persist = pdir + "/episodes.jsonl";
  std::vector<std::string> argv = {kBin + "/evaluator/navsafe-eval",
                                   "benchmark",
                                   "--episodes",
                                   "50",
                                   "--persist",
                                   persist,
                                   "--out-dir",
                                   rig.dir,
                                   "--no-monitor",
                                   "--timeout",
                                   "60"};
  for (const auto& s : rig.Dds()) argv.push_back(s);
  server::ChildProcess ev;
  ASSERT_TRUE(ev.Start(argv, {}, rig.dir + "/eval.log").ok());
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  std::string text;
  while (std::chrono::steady_clock::now() < until && ev.running()) {
    text.clear();
    ReadTextFile(persist, &text);
    if (!text.empty()) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  ASSERT_FALSE(text.empty()) << ev.ReadLog();
  ASSERT_EQ(std::system(("rm -rf " + pdir).c_str()), 0);
  int code = -1;
  ASSERT_TRUE(ev.Wait(90.0, &code)) << ev.ReadLog();
  const std::string log = ev.ReadLog();
  EXPECT_EQ(code, 1) << log;
  EXPECT_NE(log.find(persist), std::string::npos) << log;
  EXPECT_NE(log.find("--persist failed"), std::string::npos) << log;
  planner.Stop(5.0);
  srv.Stop(5.0);
}

// Without --schedule the servers play their own stream: the episodes of a
// server that plays the paper set do not count for --set crossing, though
// their seeds and crowds are the set's.
TEST(DdsEval, StreamEpisodesOfAnotherSetAreLeftOut) {
  const Rig rig = MakeRig(6);
  std::vector<std::string> args = BenchmarkArgs(rig, 4, rig.dir);
  args.insert(args.begin() + 1, {"--set", "crossing"});
  const auto t = std::find(args.begin(), args.end(), "--timeout");
  ASSERT_NE(t, args.end());
  *(t + 1) = "10";
  EXPECT_EQ(RunEval(rig, args, "stream_other.log", 60), 1);  // the set was not done
  std::string log;
  ASSERT_TRUE(ReadTextFile(rig.dir + "/stream_other.log", &log).ok());
  EXPECT_NE(log.find("0 / 4 episodes of the set"), std::string::npos) << log;
  EXPECT_NE(log.find("of another set or human count"), std::string::npos) << log;
}

TEST(DdsEval, DeadServerLeavesItsEpisodeIncomplete) {
  const Rig rig = MakeRig(3);
  server::ChildProcess srv, planner, ev;
  std::vector<std::string> args = {kBin + "/evaluator/navsafe-eval",
                                   "live",
                                   "--priority",
                                   "normal",  // not SCHED_IDLE beside parallel tests
                                   "--duration",
                                   "60",
                                   "--until-servers-gone",
                                   "--heartbeat-timeout",
                                   "1.5",
                                   "--out-dir",
                                   rig.dir,
                                   "--no-monitor"};
  for (const auto& s : rig.Dds()) args.push_back(s);
  ASSERT_TRUE(ev.Start(args, {}, rig.dir + "/eval.log").ok());
  ASSERT_TRUE(srv.Start(rig.ServerArgv(/*hold=*/true), {}, rig.dir + "/server.log").ok());
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));  // the evaluator matches
  // The planner plays 400 steps (a few whole episodes) and leaves in the
  // middle of one, which the server holds paused; then the server is killed
  // without a goodbye.
  ASSERT_TRUE(planner.Start(rig.PlannerArgv(400), {}, rig.dir + "/planner.log").ok());
  int pcode = -1;
  ASSERT_TRUE(planner.Wait(30, &pcode)) << planner.ReadLog();
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  srv.Signal(SIGKILL);
  int code = -1;
  // --duration bounds it; it normally ends as soon as the server is gone.
  ASSERT_TRUE(ev.Wait(80, &code)) << ev.ReadLog();
  EXPECT_EQ(code, 0) << ev.ReadLog();
  const AggregateResult a = LoadResult(rig.dir + "/result.json");
  EXPECT_GE(a.complete, 1) << ev.ReadLog();
  EXPECT_EQ(a.incomplete, 1) << ev.ReadLog();
  std::string csv;
  ASSERT_TRUE(ReadTextFile(rig.dir + "/episodes.csv", &csv).ok());
  EXPECT_NE(csv.find(",aborted,0,server 'evalit' lost,"), std::string::npos) << csv;
  // The aborted episode is neither a success nor a collision.
  EXPECT_EQ(a.success + a.collision + a.timeout + a.error, a.complete);
  // No --config: the env config came from the server (its profile and
  // fingerprint named in the log).
  const std::string log = ev.ReadLog();
  EXPECT_NE(log.find("env config taken from server 'evalit' (profile 'table1', fingerprint 0x"),
            std::string::npos)
      << log;
}

}  // namespace
}  // namespace eval
}  // namespace navsafe
