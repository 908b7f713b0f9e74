// navsafe: starts and supervises the processes of one navsafe job on this
// machine, forwards SIGINT/SIGTERM, and leaves nothing running.
//
//   navsafe demo    [--episodes 50] [--policy policies/table1/dz.ckpt] [--port 8080]
//                   [--out out/demo] [--planner agent|example]
//   navsafe eval    --policy CKPT [--episodes 500] [--set paper|hard|crossing] [--out DIR] [--port
//   0]
//                   [--planner agent|example] [--label NAME] [--variant raw|sz|dz]
//   navsafe train   --variant raw|sz|dz [--profile table1|paper] [--servers N]
//                   [--steps N] [--out DIR]
//   navsafe compare RESULT.json... [--out FILE]
//
// Every job gets its own DDS domain id and partition (NAVSAFE_DOMAIN_ID /
// NAVSAFE_PARTITION, derived from the launcher's pid unless set), so jobs
// and test runs on one machine never see each other. Child logs go to
// <out>/<name>.log; the evaluator's output is shown on the terminal.
#include <signal.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "navsafe/common/cli.h"
#include "navsafe/common/file_io.h"
#include "navsafe/server/child_process.h"

namespace {

using navsafe::Status;
using navsafe::server::ChildProcess;

std::atomic<int> g_signal{0};
void OnSignal(int sig) { g_signal = sig; }

bool Exists(const std::string& p) { return ::access(p.c_str(), X_OK) == 0; }

std::string SelfDir() {
  char buf[4096];
  const ssize_t n = ::readlink("/proc/self/exe", buf, sizeof(buf) - 1);
  if (n <= 0) return ".";
  std::string p(buf, n);
  return p.substr(0, p.find_last_of('/'));
}

// A sibling program: next to the launcher (installed layout), in the build
// tree's module folders, or on PATH.
std::string FindProgram(const std::string& name) {
  const std::string self = SelfDir();
  for (const std::string& dir : {self, self + "/../server", self + "/../agent",
                                 self + "/../evaluator", self + "/../common"}) {
    if (Exists(dir + "/" + name)) return dir + "/" + name;
  }
  return name;  // execvp searches PATH
}

std::string SourceRoot() {
  // Configs are found relative to the working directory, else next to the
  // installed binaries (/opt/navsafe/bin/../configs).
  if (::access("configs/profiles/table1.pbtxt", R_OK) == 0) return ".";
  const std::string up = SelfDir() + "/..";
  if (::access((up + "/configs/profiles/table1.pbtxt").c_str(), R_OK) == 0) return up;
  return SelfDir() + "/../..";
}

struct Args {
  std::map<std::string, std::string> kv;
  std::vector<std::string> positional;
  std::string Get(const std::string& k, const std::string& def) const {
    auto it = kv.find(k);
    return it == kv.end() ? def : it->second;
  }
};

bool ParseArgs(int argc, char** argv, const std::vector<std::string>& flags, Args* out,
               std::string* err) {
  for (int i = 0; i < argc; ++i) {
    std::string a = argv[i];
    if (a.rfind("--", 0) != 0) {
      out->positional.push_back(a);
      continue;
    }
    a = a.substr(2);
    bool known = false;
    for (const auto& f : flags) known = known || f == a;
    if (!known) {
      *err = "unknown flag --" + a;
      return false;
    }
    if (i + 1 >= argc) {
      *err = "--" + a + " needs a value";
      return false;
    }
    out->kv[a] = argv[++i];
  }
  return true;
}

// The processes of one job, stopped in reverse start order.
class Supervisor {
 public:
  explicit Supervisor(std::string out_dir) : out_(std::move(out_dir)) {
    const char* d = std::getenv("NAVSAFE_DOMAIN_ID");
    const char* p = std::getenv("NAVSAFE_PARTITION");
    env_["NAVSAFE_DOMAIN_ID"] = d ? d : std::to_string(10 + ::getpid() % 200);
    env_["NAVSAFE_PARTITION"] = p ? p : "navsafe-job-" + std::to_string(::getpid());
  }
  ~Supervisor() { StopAll(); }

  const std::map<std::string, std::string>& env() const { return env_; }

  // `show`: output on the terminal instead of a log file.
  Status Start(const std::string& name, const std::vector<std::string>& argv, bool show = false) {
    auto c = std::make_unique<ChildProcess>();
    const std::string log = show ? "" : out_ + "/" + name + ".log";
    Status st = c->Start(argv, env_, log);
    if (!st.ok()) return Status::Internal(name + ": " + st.message());
    std::fprintf(stderr, "[navsafe] started %-10s pid %d%s%s\n", name.c_str(), c->pid(),
                 show ? "" : "  log ", show ? "" : log.c_str());
    names_.push_back(name);
    procs_.push_back(std::move(c));
    return Status::Ok();
  }

  // Waits until `name` exits (returns its exit code), a signal arrives (-1),
  // or another process exits unexpectedly (-2, naming it in *who).
  int WaitFor(const std::string& name, std::string* who) {
    while (true) {
      if (g_signal) return -1;
      for (size_t i = 0; i < procs_.size(); ++i) {
        if (procs_[i]->running()) continue;
        int code = 0;
        procs_[i]->Wait(0.0, &code);
        if (names_[i] == name) return code;
        *who = names_[i];
        return -2;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
  }

  void StopAll() {
    for (size_t i = procs_.size(); i-- > 0;) {
      if (procs_[i]->running()) {
        procs_[i]->Stop(5.0);
        std::fprintf(stderr, "[navsafe] stopped %s\n", names_[i].c_str());
      }
    }
    procs_.clear();
    names_.clear();
  }

  std::string LogTail(const std::string& name) const {
    std::ifstream in(out_ + "/" + name + ".log");
    std::stringstream ss;
    ss << in.rdbuf();
    const std::string s = ss.str();
    return s.size() > 2000 ? s.substr(s.size() - 2000) : s;
  }

 private:
  std::string out_;
  std::map<std::string, std::string> env_;
  std::vector<std::string> names_;
  std::vector<std::unique_ptr<ChildProcess>> procs_;
};

int Usage(FILE* out = stderr);

int Fail(const std::string& msg) {
  std::fprintf(stderr, "navsafe: %s\n", msg.c_str());
  return 1;
}

void PrintFile(const std::string& path) {
  std::ifstream in(path);
  if (!in) return;
  std::cout << in.rdbuf() << std::flush;
}

// The env config a checkpoint was trained with, as written beside it:
// policies/table1/dz.ckpt -> dz.env_config.pbtxt; runs/x/latest.ckpt ->
// runs/x/env_config.pbtxt. Empty when neither exists.
std::string PolicyEnvConfig(const std::string& ckpt) {
  std::string stem = ckpt;
  if (stem.size() > 5 && stem.compare(stem.size() - 5, 5, ".ckpt") == 0) {
    stem.resize(stem.size() - 5);
  }
  const std::string sibling = stem + ".env_config.pbtxt";
  if (::access(sibling.c_str(), R_OK) == 0) return sibling;
  const auto slash = ckpt.find_last_of('/');
  const std::string dir = slash == std::string::npos ? "." : ckpt.substr(0, slash);
  const std::string run = dir + "/env_config.pbtxt";
  if (::access(run.c_str(), R_OK) == 0) return run;
  return "";
}

// The evaluation server config (configs/server/) whose seed stream plays
// the benchmark set `set` ("" for an unknown set).
std::string EvaluationServerConfig(const std::string& set) {
  if (set == "paper") return "evaluation.pbtxt";
  if (set == "hard") return "evaluation_hard.pbtxt";
  if (set == "crossing") return "evaluation_crossing.pbtxt";
  return "";
}

// Server + planner + evaluator in benchmark mode; then the report.
int RunEvaluation(const Args& a, const std::string& default_out, int default_episodes, bool demo) {
  const std::string root = SourceRoot();
  const std::string out = a.Get("out", default_out);
  const std::string episodes = a.Get("episodes", std::to_string(default_episodes));
  const std::string set = a.Get("set", "paper");
  // The server must play the set the evaluator counts: each set has its
  // evaluation server config (stream_benchmark with benchmark_hard /
  // benchmark_crossing), else the evaluator waits for episodes that never come.
  const std::string server_config = EvaluationServerConfig(set);
  if (server_config.empty()) {
    Fail("--set must be paper, hard or crossing, got '" + set + "'");
    return Usage();
  }
  if (const navsafe::Status st = navsafe::MakeOutDir(out); !st.ok()) return Fail(st.message());
  std::string planner = a.Get("planner", "agent");
  std::string policy = a.Get("policy", root + "/policies/table1/dz.ckpt");
  if (planner == "agent" && ::access(policy.c_str(), R_OK) != 0) {
    std::fprintf(stderr,
                 "[navsafe] no trained policy at %s: using the example planner instead "
                 "(goal seeking with reactive avoidance)\n",
                 policy.c_str());
    planner = "example";
  }
  if (planner != "agent" && planner != "example") return Fail("--planner must be agent or example");
  const std::string label = a.Get("label", planner == "agent" ? "dz (shipped)" : "example planner");
  // The zone that counts for Table I's t_* columns (the policy's own reward).
  const std::string variant = a.Get("variant", planner == "agent" ? "dz" : "raw");

  Supervisor sup(out);
  std::fprintf(stderr, "[navsafe] DDS domain %s, partition %s\n",
               sup.env().at("NAVSAFE_DOMAIN_ID").c_str(),
               sup.env().at("NAVSAFE_PARTITION").c_str());
  // Our agent needs the server to observe as its policy was trained (dz:
  // dynamic zone radii): the checkpoint's env config beside it.
  std::vector<std::string> server = {FindProgram("navsafe-server"), "--config",
                                     root + "/configs/server/" + server_config};
  if (planner == "agent") {
    const std::string env = PolicyEnvConfig(policy);
    if (env.empty()) {
      std::fprintf(stderr,
                   "[navsafe] no env config beside %s (<name>.env_config.pbtxt or "
                   "env_config.pbtxt): the server uses the table1 profile\n",
                   policy.c_str());
    } else {
      // Training's random obstacles stay out of the benchmark's empty arena.
      server.insert(server.end(),
                    {"--env-config", env + "," + root + "/configs/eval/empty_arena.pbtxt"});
    }
  }
  Status st = sup.Start("server", server);
  // The evaluator first, so that it has matched the server's world-state
  // topic before the planner's reset starts the first episodes (otherwise
  // their first steps are missed and they count as incomplete).
  if (st.ok()) {
    st = sup.Start("evaluator",
                   {FindProgram("navsafe-eval"), "benchmark", "--set", set, "--episodes", episodes,
                    "--label", label, "--variant", variant, "--port",
                    a.Get("port", demo ? "8080" : "0"), "--out-dir", out},
                   /*show=*/true);
  }
  if (st.ok()) {
    std::this_thread::sleep_for(std::chrono::seconds(2));
    if (planner == "agent") {
      st = sup.Start("agent", {FindProgram("navsafe-agent"), "run", "--backend", "dds",
                               "--checkpoint", policy, "--deterministic", "--reset"});
    } else {
      // Until stopped: the evaluator decides when the set is done.
      st = sup.Start("planner", {FindProgram("navsafe-example-planner"), "--episodes", "0"});
    }
  }
  if (!st.ok()) return Fail(st.ToString());
  std::string who;
  const int code = sup.WaitFor("evaluator", &who);
  if (code == -1) {
    std::fprintf(stderr, "[navsafe] interrupted: stopping\n");
    return 130;
  }
  if (code == -2) {
    const std::string tail = sup.LogTail(who);
    sup.StopAll();
    return Fail(who + " exited unexpectedly; its log ends with:\n" + tail);
  }
  sup.StopAll();
  if (code != 0) return Fail("the evaluator failed (exit " + std::to_string(code) + ")");

  // Trajectories of the paper's six qualitative scenarios (Fig. 3) for the
  // report, with the same policy in process.
  std::vector<std::string> report_args = {
      FindProgram("navsafe-eval"), "report", "--result",
      out + "/result.json",        "--out",  out + "/report.html"};
  if (planner == "agent") {
    std::vector<std::string> tracks = {FindProgram("navsafe-bench-policy"), "--checkpoint", policy,
                                       "--records", out + "/scenarios.navrec"};
    for (const char* s : {"side_3", "side_6", "side_9", "front_3", "front_6", "front_9"}) {
      tracks.push_back("--scenario");
      tracks.push_back(root + "/configs/scenarios/" + s + ".json");
    }
    ChildProcess tr;
    int trc = 1;
    if (tr.Start(tracks, {}, out + "/scenarios.log").ok()) tr.Wait(120, &trc);
    if (trc == 0) {
      report_args.insert(report_args.end(), {"--tracks", out + "/scenarios.navrec"});
    }
    const std::string curve = policy.substr(0, policy.rfind('.')) + ".train_log.jsonl";
    if (::access(curve.c_str(), R_OK) == 0) {
      report_args.insert(report_args.end(), {"--training-log", curve});
    }
  }
  ChildProcess report;
  st = report.Start(report_args, {}, out + "/report.log");
  int rc = 1;
  if (st.ok()) report.Wait(120, &rc);
  std::printf("\n");
  PrintFile(out + "/table1.md");
  std::printf("\nresults: %s/result.json  episodes: %s/episodes.csv\n", out.c_str(), out.c_str());
  if (rc == 0)
    std::printf("report:  %s/report.html\n", out.c_str());
  else
    std::fprintf(stderr, "[navsafe] report failed, see %s/report.log\n", out.c_str());
  return 0;
}

int CmdTrain(const Args& a) {
  const std::string root = SourceRoot();
  const std::string variant = a.Get("variant", "dz");
  const std::string profile = a.Get("profile", "table1");
  const std::string out = a.Get("out", "runs/" + variant + "_" + profile);
  long long servers = 0;
  std::string err;
  if (!navsafe::ParseIntArg("--servers", a.Get("servers", "0"), 0, 64, &servers, &err)) {
    Fail(err);
    return Usage();
  }
  if (const navsafe::Status st = navsafe::MakeOutDir(out); !st.ok()) return Fail(st.message());
  Supervisor sup(out);
  std::vector<std::string> train = {FindProgram("navsafe-agent"),
                                    "train",
                                    "--env",
                                    root + "/configs/profiles/" + profile + ".pbtxt",
                                    "--variant",
                                    variant,
                                    "--agent",
                                    root + "/configs/agent/" + variant + ".pbtxt",
                                    "--out",
                                    out,
                                    "--total-steps",
                                    a.Get("steps", "6000000")};
  if (::access((out + "/latest.ckpt").c_str(), R_OK) == 0) {
    train.push_back("--resume");
    train.push_back(out + "/latest.ckpt");
  }
  // The servers run the learner's env (the profile with the variant's
  // rewards and observation), written by navsafe-agent env-config.
  const std::string server_env = out + "/server_env_config.pbtxt";
  if (servers > 0) {
    ChildProcess gen;
    int code = -1;
    Status st = gen.Start({FindProgram("navsafe-agent"), "env-config", "--env",
                           root + "/configs/profiles/" + profile + ".pbtxt", "--variant", variant,
                           "--out", server_env},
                          {}, out + "/env-config.log");
    if (!st.ok() || !gen.Wait(30.0, &code) || code != 0) {
      gen.Kill();
      return Fail("navsafe-agent env-config failed:\n" + gen.ReadLog());
    }
  }
  for (int i = 0; i < servers; ++i) {
    Status st = sup.Start("server" + std::to_string(i),
                          {FindProgram("navsafe-server"), "--config",
                           root + "/configs/server/lockstep.pbtxt", "--env-config", server_env});
    if (!st.ok()) return Fail(st.ToString());
  }
  if (servers > 0) {
    train.insert(train.end(), {"--backend", "dds", "--servers", std::to_string(servers)});
  }
  Status st = sup.Start("learner", train, /*show=*/true);
  if (!st.ok()) return Fail(st.ToString());
  std::string who;
  const int code = sup.WaitFor("learner", &who);
  if (code == -2) return Fail(who + " exited unexpectedly:\n" + sup.LogTail(who));
  return code == -1 ? 130 : code;
}

int CmdCompare(int argc, char** argv) {
  std::vector<std::string> args = {FindProgram("navsafe-eval"), "compare"};
  for (int i = 0; i < argc; ++i) args.push_back(argv[i]);
  ChildProcess c;
  Status st = c.Start(args, {}, "");
  if (!st.ok()) return Fail(st.ToString());
  int rc = 1;
  while (!c.Wait(0.2, &rc)) {
    if (g_signal) c.Signal(SIGTERM);
  }
  return rc;
}

int Usage(FILE* out) {
  std::fprintf(
      out,
      "usage: navsafe demo|eval|train|compare [flags]\n"
      "  demo    [--episodes 50] [--policy CKPT] [--port 8080] [--out out/demo]\n"
      "          [--planner agent|example]\n"
      "  eval    [--policy CKPT] [--episodes 500] [--set paper|hard|crossing] [--out DIR]\n"
      "          [--planner agent|example] [--label NAME] [--port 0]\n"
      "  train   [--variant raw|sz|dz] [--profile table1|paper] [--servers N]\n"
      "          [--steps N] [--out DIR]\n"
      "  compare RESULT.json... [--out FILE]\n");
  return out == stderr ? 2 : 0;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) return Usage();
  if (navsafe::WantsHelp(argc, argv) || std::string(argv[1]) == "help") return Usage(stdout);
  struct sigaction sa {};
  sa.sa_handler = OnSignal;
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
  const std::string cmd = argv[1];
  Args a;
  std::string err;
  if (cmd == "compare") return CmdCompare(argc - 2, argv + 2);
  if (cmd == "demo" || cmd == "eval") {
    if (!ParseArgs(argc - 2, argv + 2,
                   {"episodes", "policy", "port", "out", "planner", "set", "label", "variant"}, &a,
                   &err)) {
      Fail(err);
      return Usage();
    }
    return cmd == "demo" ? RunEvaluation(a, "out/demo", 50, true)
                         : RunEvaluation(a, "out/eval", 500, false);
  }
  if (cmd == "train") {
    if (!ParseArgs(argc - 2, argv + 2, {"variant", "profile", "servers", "steps", "out"}, &a,
                   &err)) {
      Fail(err);
      return Usage();
    }
    return CmdTrain(a);
  }
  return Usage();
}
