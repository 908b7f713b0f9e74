// navsafe: starts and supervises the processes of one navsafe job on this
// machine, forwards SIGINT/SIGTERM, and leaves nothing running.
//
//   navsafe demo    [--episodes 50] [--policy policies/table1/dz.ckpt] [--port 8080]
//                   [--out out/demo] [--planner agent|example] [--set
//                   paper|hard|crossing|dense|circle|...]
//                   [--watch | --wait | --no-wait]
//   navsafe eval    [--policy CKPT] [--episodes 500] [--set paper|hard|crossing|dense|circle|...]
//   [--out DIR]
//                   [--port 0] [--planner agent|example] [--label NAME] [--variant raw|sz|dz]
//   navsafe train   [--variant raw|sz|dz] [--profile table1|paper] [--servers N]
//                   [--steps N] [--out DIR]
//   navsafe compare RESULT.json... [--out FILE] [--no-paper]
//   navsafe security init DIR [--days 365] [--ca-days 3650] [--reuse-ca | --force]
//   navsafe --version | navsafe [SUBCOMMAND] --help
//
// The command line goes through CLI11: -h/--help per subcommand on stdout
// (exit 0); a bad argument prints the error and that subcommand's usage on
// stderr (exit 2). Messages are coloured on a terminal only, never with
// NO_COLOR set.
//
// `navsafe demo` on a terminal (stdin and stdout, CI unset) or with --wait
// keeps its live page up after the report, with episodes at real time,
// until Ctrl-C / SIGTERM (exit 0); elsewhere, or with --no-wait, it ends
// after the report. --watch skips the benchmark.
//
// demo, eval and train take --security DIR (or NAVSAFE_SECURITY): every
// process they start then joins with DDS Security, each with its role's
// identity from DIR (docs/security.md); the launcher checks DIR first.
//
// Every job gets its own DDS domain id and partition (NAVSAFE_DOMAIN_ID /
// NAVSAFE_PARTITION, derived from the launcher's pid unless set), so jobs
// and test runs on one machine never see each other. Child logs go to
// <out>/<name>.log; the evaluator's output is shown on the terminal.
#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <CLI/CLI.hpp>

#include "navsafe/common/child_process.h"
#include "navsafe/common/cli.h"
#include "navsafe/common/file_io.h"
#include "navsafe/idl/security.h"
#include "navsafe_launcher_version.h"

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

// What `navsafe demo` and `navsafe eval` run (their flags).
struct EvalArgs {
  std::string episodes;  // default: demo 50, eval 500
  std::string policy;    // default: <root>/policies/table1/dz.ckpt
  std::string port;      // default: demo 8080, eval 0 (ephemeral)
  std::string out;       // default: out/demo, out/eval
  std::string planner = "agent";
  std::string set = "paper";
  std::string label, variant;
  // demo only: what happens after the benchmark (see Interactive()).
  bool watch = false;    // no benchmark: watch until Ctrl-C
  bool wait = false;     // keep watching after the benchmark, terminal or not
  bool no_wait = false;  // end after the benchmark, even on a terminal
};

struct TrainArgs {
  std::string variant = "dz", profile = "table1", servers = "0", steps = "6000000", out;
};

// Colour on a terminal only, and never with NO_COLOR set (no-color.org) or
// TERM=dumb.
bool UseColor(FILE* f) {
  const char* no = std::getenv("NO_COLOR");
  if (no != nullptr && *no != '\0') return false;
  const char* term = std::getenv("TERM");
  if (term != nullptr && std::string(term) == "dumb") return false;
  return ::isatty(::fileno(f)) == 1;
}

// "[navsafe] ..." on stderr (the tag bold cyan on a terminal).
void Note(const std::string& msg) {
  if (UseColor(stderr))
    std::fprintf(stderr, "\033[1;36m[navsafe]\033[0m %s\n", msg.c_str());
  else
    std::fprintf(stderr, "[navsafe] %s\n", msg.c_str());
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
    char line[512];
    std::snprintf(line, sizeof(line), "started %-10s pid %d%s%s", name.c_str(), c->pid(),
                  show ? "" : "  log ", show ? "" : log.c_str());
    Note(line);
    names_.push_back(name);
    procs_.push_back(std::move(c));
    return Status::Ok();
  }

  // Waits until `name` exits (returns its exit code), a signal arrives (-1),
  // or another process exits unexpectedly (-2, naming it in *who). With
  // `name` empty every exit is unexpected: only a signal ends it normally.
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
        Note("stopped " + names_[i]);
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

int Fail(const std::string& msg) {
  if (UseColor(stderr))
    std::fprintf(stderr, "\033[1;31mnavsafe: error:\033[0m %s\n", msg.c_str());
  else
    std::fprintf(stderr, "navsafe: error: %s\n", msg.c_str());
  return 1;
}

// A command-line error found after parsing: the message and the
// subcommand's usage on stderr, exit 2 (as CLI11's own errors).
int BadArgs(const CLI::App& sub, const std::string& msg) {
  Fail(msg);
  // The parent's help names the whole command ("navsafe demo ...").
  std::fputs((sub.get_parent() ? sub.get_parent()->help() : sub.help()).c_str(), stderr);
  return 2;
}

// Whether `port` on 127.0.0.1 can be bound now (the live page's port,
// checked before any process starts).
bool PortFree(int port) {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  if (fd < 0) return true;
  int yes = 1;
  ::setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &yes, sizeof(yes));
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = htons(uint16_t(port));
  const bool ok = ::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof(a)) == 0;
  ::close(fd);
  return ok;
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
  for (const char* s : {"hard", "crossing", "dense", "circle", "flows", "standing", "corridor",
                        "clutter", "fast", "crowd"}) {
    if (set == s) return "evaluation_" + set + ".pbtxt";
  }
  return "";
}

// The sets EvaluationServerConfig knows, for messages and help.
constexpr const char* kEvalSets =
    "paper, hard, crossing, dense, circle, flows, standing, corridor, clutter, fast or crowd";

// Someone is there to watch and to press Ctrl-C: stdin and stdout are
// terminals, and no CI system says otherwise (CI=...).
bool Interactive() {
  const char* ci = std::getenv("CI");
  if (ci != nullptr && *ci != '\0' && std::string(ci) != "0" && std::string(ci) != "false")
    return false;
  return ::isatty(STDIN_FILENO) == 1 && ::isatty(STDOUT_FILENO) == 1;
}

// What the demo's watch phase plays.
struct WatchPlan {
  std::string root, out, planner, policy;
  std::string env;   // the server's env config (also the evaluator's --config)
  std::string port;  // the live page's
  std::string label, variant;
  std::string record;  // agent: recorded episodes to replay ("" = record them first)
};

// The paper's six qualitative scenarios (Fig. 3), as scenario files.
std::vector<std::string> QualitativeScenarioArgs(const std::string& root) {
  std::vector<std::string> v;
  for (const char* s : {"side_3", "side_6", "side_9", "front_3", "front_6", "front_9"}) {
    v.push_back("--scenario");
    v.push_back(root + "/configs/scenarios/" + s + ".json");
  }
  return v;
}

// Keeps the live page up with episodes at the pace of real time until
// Ctrl-C / SIGTERM (exit 0 then). The example planner drives a real-time
// server (configs/server/watch.pbtxt) watched by `navsafe-eval live`; our
// agent drives lockstep servers only, so its episodes (the six qualitative
// scenarios, played by the same policy in process) are replayed to the page
// at 1 / dt by `navsafe-eval serve-replay --loop`.
int Watch(const WatchPlan& w) {
  Supervisor sup(w.out);
  Status st;
  if (w.planner == "agent") {
    std::string rec = w.record;
    if (rec.empty()) {
      rec = w.out + "/watch.navrec";
      std::vector<std::string> cmd = {FindProgram("navsafe-bench-policy"), "--checkpoint", w.policy,
                                      "--records", rec};
      for (const std::string& s : QualitativeScenarioArgs(w.root)) cmd.push_back(s);
      ChildProcess tr;
      int trc = 1;
      Note("recording the policy's episodes for the live page (" + w.out + "/watch.log)");
      if (!tr.Start(cmd, {}, w.out + "/watch.log").ok() || !tr.Wait(300, &trc) || trc != 0) {
        tr.Kill();
        return Fail("recording the policy's episodes failed; its log ends with:\n" + tr.ReadLog());
      }
    }
    st = sup.Start("replay",
                   {FindProgram("navsafe-eval"), "serve-replay", "--records", rec, "--rate", "10",
                    "--loop", "--config", w.env, "--port", w.port},
                   /*show=*/true);
    if (st.ok()) Note("watching: the policy's episodes replayed at real time (10 Hz)");
  } else {
    st = sup.Start("server", {FindProgram("navsafe-server"), "--config",
                              w.root + "/configs/server/watch.pbtxt", "--env-config", w.env});
    if (st.ok()) {
      st = sup.Start(
          "evaluator",
          // Normal priority: the page is what the user watches (live's
          // default, idle, yields to training and starves on a busy machine).
          {FindProgram("navsafe-eval"), "live", "--priority", "normal", "--config", w.env, "--port",
           w.port, "--label", w.label, "--variant", w.variant, "--out-dir", w.out + "/watch"},
          /*show=*/true);
    }
    if (st.ok()) {
      std::this_thread::sleep_for(std::chrono::seconds(2));
      st = sup.Start("planner", {FindProgram("navsafe-example-planner"), "--episodes", "0"});
    }
    if (st.ok()) Note("watching: benchmark episodes in real time (10 Hz)");
  }
  if (!st.ok()) return Fail(st.ToString());
  Note("the live page (address above) stays up until Ctrl-C");
  std::string who;
  if (sup.WaitFor("", &who) == -2) {
    const std::string tail = sup.LogTail(who);
    sup.StopAll();
    return Fail(who + " exited unexpectedly; its log ends with:\n" + tail);
  }
  sup.StopAll();
  Note("stopped watching");
  return 0;
}

// Server + planner + evaluator in benchmark mode; then the report.
int RunEvaluation(const CLI::App& cmd, const EvalArgs& a, bool demo) {
  const std::string root = SourceRoot();
  const std::string out = !a.out.empty() ? a.out : demo ? "out/demo" : "out/eval";
  const std::string episodes = !a.episodes.empty() ? a.episodes : demo ? "50" : "500";
  const std::string port = !a.port.empty() ? a.port : demo ? "8080" : "0";
  long long n = 0;
  std::string err;
  if (!navsafe::ParseIntArg("--episodes", episodes, 1, 100000000, &n, &err) ||
      !navsafe::ParseIntArg("--port", port, 0, 65535, &n, &err)) {
    return BadArgs(cmd, err);
  }
  // The server must play the set the evaluator counts: each set has its
  // evaluation server config (stream_benchmark with benchmark_hard /
  // benchmark_crossing), else the evaluator waits for episodes that never come.
  const std::string server_config = EvaluationServerConfig(a.set);
  if (server_config.empty()) {
    return BadArgs(cmd, std::string("--set must be ") + kEvalSets + ", got '" + a.set + "'");
  }
  // The live page's port, before anything starts.
  if (n > 0 && !PortFree(int(n))) {
    return Fail("cannot bind the live page to 127.0.0.1:" + port +
                ": the port is in use (another navsafe demo or evaluator?); pass --port 0 for a "
                "free port, or --port N for another one");
  }
  if (const navsafe::Status st = navsafe::MakeOutDir(out); !st.ok()) return Fail(st.message());
  std::string planner = a.planner;
  const std::string policy = !a.policy.empty() ? a.policy : root + "/policies/table1/dz.ckpt";
  if (planner == "agent" && ::access(policy.c_str(), R_OK) != 0) {
    Note("no trained policy at " + policy +
         ": using the example planner instead (goal seeking with reactive avoidance)");
    planner = "example";
  }
  const std::string label = !a.label.empty()     ? a.label
                            : planner == "agent" ? "dz (shipped)"
                                                 : "example planner";
  // The zone that counts for Table I's t_* columns (the policy's own reward).
  const std::string variant = !a.variant.empty() ? a.variant : planner == "agent" ? "dz" : "raw";

  Supervisor sup(out);
  Note("DDS domain " + sup.env().at("NAVSAFE_DOMAIN_ID") + ", partition " +
       sup.env().at("NAVSAFE_PARTITION"));
  // Our agent needs the server to observe as its policy was trained (dz:
  // dynamic zone radii): the checkpoint's env config beside it.
  std::vector<std::string> server = {FindProgram("navsafe-server"), "--config",
                                     root + "/configs/server/" + server_config};
  // The env the server plays, which the evaluator also reads (--config):
  // the walls, zones and classes the live page draws and the own-zone check
  // use. Without it the page shows bare dots.
  std::string server_env = root + "/configs/profiles/table1.pbtxt";  // evaluation*.pbtxt's
  if (planner == "agent") {
    const std::string env = PolicyEnvConfig(policy);
    if (env.empty()) {
      Note("no env config beside " + policy +
           " (<name>.env_config.pbtxt or env_config.pbtxt): the server uses the table1 profile");
    } else {
      // Training's random obstacles stay out of the benchmark's empty arena.
      server_env = env + "," + root + "/configs/eval/empty_arena.pbtxt";
      server.insert(server.end(), {"--env-config", server_env});
    }
  }
  WatchPlan watch{root, out, planner, policy, server_env, port, label, variant, ""};
  if (demo && a.watch) return Watch(watch);
  Status st = sup.Start("server", server);
  // The evaluator first, so that it has matched the server's world-state
  // topic before the planner's reset starts the first episodes (otherwise
  // their first steps are missed and they count as incomplete).
  if (st.ok()) {
    st = sup.Start("evaluator",
                   {FindProgram("navsafe-eval"), "benchmark", "--set", a.set, "--episodes",
                    episodes, "--label", label, "--variant", variant, "--port", port, "--out-dir",
                    out, "--config", server_env},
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
    Note("interrupted: stopping");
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
    for (const std::string& s : QualitativeScenarioArgs(root)) tracks.push_back(s);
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
    Note("report failed, see " + out + "/report.log");
  std::fflush(stdout);
  if (!demo || g_signal) return 0;
  if (a.no_wait || !(a.wait || Interactive())) {
    if (!a.no_wait)
      Note("not a terminal: the demo ends here (--wait keeps the live page up, watching)");
    return 0;
  }
  if (::access((out + "/scenarios.navrec").c_str(), R_OK) == 0)
    watch.record = out + "/scenarios.navrec";
  return Watch(watch);
}

int CmdTrain(const CLI::App& cmd, const TrainArgs& a) {
  const std::string root = SourceRoot();
  const std::string out = !a.out.empty() ? a.out : "runs/" + a.variant + "_" + a.profile;
  long long servers = 0, steps = 0;
  std::string err;
  if (!navsafe::ParseIntArg("--servers", a.servers, 0, 64, &servers, &err) ||
      !navsafe::ParseIntArg("--steps", a.steps, 1, 1000000000000LL, &steps, &err)) {
    return BadArgs(cmd, err);
  }
  const std::string variant = a.variant, profile = a.profile;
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
                                    a.steps};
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

int CmdCompare(const std::vector<std::string>& results, const std::string& out, bool no_paper) {
  std::vector<std::string> args = {FindProgram("navsafe-eval"), "compare"};
  args.insert(args.end(), results.begin(), results.end());
  if (!out.empty()) args.insert(args.end(), {"--out", out});
  if (no_paper) args.push_back("--no-paper");
  ChildProcess c;
  Status st = c.Start(args, {}, "");
  if (!st.ok()) return Fail(st.ToString());
  int rc = 1;
  while (!c.Wait(0.2, &rc)) {
    if (g_signal) c.Signal(SIGTERM);
  }
  return rc;
}

// `navsafe security init DIR`.
int CmdSecurityInit(const std::string& dir, const navsafe::dds::InitOptions& opt) {
  Status st = navsafe::dds::InitSecurityDir(dir, opt);
  if (!st.ok()) return Fail(st.message());
  std::printf("%s: CA %s, identities", dir.c_str(), opt.reuse_ca ? "kept" : "made");
  for (navsafe::dds::Role r : navsafe::dds::AllRoles()) {
    std::printf(" %s", navsafe::dds::RoleName(r));
  }
  std::printf(", governance.p7s and permissions.p7s signed by the CA\n");
  std::printf("use: NAVSAFE_SECURITY=%s (or --security %s); keep %s/ca/key.pem offline\n",
              dir.c_str(), dir.c_str(), dir.c_str());
  return 0;
}

// --security DIR or NAVSAFE_SECURITY: checked for the roles a job's
// processes use, then passed on to them in the environment (absolute).
int ApplySecurityFlag(const std::string& flag) {
  std::string dir = flag;
  if (dir.empty()) {
    const char* v = std::getenv("NAVSAFE_SECURITY");
    if (v == nullptr || *v == '\0') return 0;
    dir = v;
  }
  namespace nd = navsafe::dds;
  for (nd::Role r : {nd::Role::kServer, nd::Role::kLearner, nd::Role::kPlanner,
                     nd::Role::kEvaluator, nd::Role::kScheduler}) {
    Status st = nd::CheckSecurityFiles(dir, r);
    if (!st.ok()) return Fail(st.message());
  }
  std::error_code ec;
  const std::string abs = std::filesystem::absolute(dir, ec).lexically_normal().string();
  ::setenv("NAVSAFE_SECURITY", ec ? dir.c_str() : abs.c_str(), 1);
  Note("DDS Security on: " + (ec ? dir : abs));
  return 0;
}

// "navsafe <git describe> (<build type>, <ISA level>)".
std::string VersionString() {
  return std::string("navsafe ") + NAVSAFE_GIT_DESCRIBE + " (" + NAVSAFE_BUILD_TYPE + ", " +
         NAVSAFE_ISA_LEVEL + ")";
}

void AddEvalFlags(CLI::App* c, EvalArgs* a, bool demo) {
  c->add_option("--episodes", a->episodes,
                std::string("benchmark episodes (default ") + (demo ? "50" : "500") + ")")
      ->type_name("N");
  c->add_option("--policy", a->policy,
                "checkpoint the agent plays (default policies/table1/dz.ckpt; when absent, the "
                "example planner plays)")
      ->type_name("CKPT");
  c->add_option("--port", a->port,
                std::string("live page and /metrics port on 127.0.0.1 (default ") +
                    (demo ? "8080" : "0") + "; 0 = a free port)")
      ->type_name("PORT");
  c->add_option(
       "--out", a->out,
       std::string("results, report and logs (default ") + (demo ? "out/demo" : "out/eval") + ")")
      ->type_name("DIR");
  c->add_option("--planner", a->planner, "who drives: agent (the policy) or example")
      ->type_name("agent|example")
      ->check(CLI::IsMember({"agent", "example"}).description(""));
  c->add_option("--set", a->set,
                std::string("benchmark set: ") + kEvalSets + " (default paper; docs/scenarios.md)")
      ->type_name("SET");
  c->add_option("--label", a->label, "planner name in tables (default: dz (shipped))")
      ->type_name("NAME");
  c->add_option("--variant", a->variant,
                "raw|sz|dz: the zone that counts for Table I's t_* columns (default dz; raw "
                "for the example planner)")
      ->type_name("raw|sz|dz")
      ->check(CLI::IsMember({"raw", "sz", "dz"}).description(""));
}

void AddSecurityFlag(CLI::App* c, std::string* dir) {
  c->add_option("--security", *dir,
                "DDS Security on for every process, identities from DIR (`navsafe security "
                "init DIR`; default NAVSAFE_SECURITY; docs/security.md)")
      ->type_name("DIR");
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "navsafe: starts and supervises the processes of one navsafe job on this machine "
      "(its own DDS domain and partition), forwards Ctrl-C / SIGTERM and leaves nothing "
      "running.",
      "navsafe"};
  app.get_formatter()->label("Usage", "usage");
  app.get_formatter()->column_width(34);
  app.failure_message(CLI::FailureMessage::help);
  app.require_subcommand(1);
  app.set_version_flag("--version", VersionString(),
                       "print the version (git describe, build "
                       "type, ISA level) and exit");
  EvalArgs demo_args, eval_args;
  TrainArgs train_args;
  std::vector<std::string> compare_results;
  std::string compare_out;
  bool compare_no_paper = false;
  CLI::App* demo =
      app.add_subcommand("demo",
                         "the shipped policy on the benchmark set, with the live page, the Table I "
                         "comparison and the HTML report");
  AddEvalFlags(demo, &demo_args, true);
  demo->add_flag("--watch", demo_args.watch,
                 "no benchmark: keep the live page up with episodes at real time until Ctrl-C");
  demo->add_flag("--wait", demo_args.wait,
                 "after the benchmark, keep watching until Ctrl-C even without a terminal");
  demo->add_flag("--no-wait", demo_args.no_wait,
                 "end after the benchmark and the report, even on a terminal");
  demo->footer(
      "On a terminal (stdin and stdout, CI unset) the demo keeps its live page up after the "
      "benchmark, showing episodes at real time, until Ctrl-C; otherwise it ends after the "
      "report. The page draws walls, zones, scan and people from the server's env config.");
  CLI::App* eval = app.add_subcommand(
      "eval",
      "a policy (or the example planner) on a benchmark set over DDS: result.json, "
      "episodes.csv, table1.md and report.html");
  AddEvalFlags(eval, &eval_args, false);
  CLI::App* train = app.add_subcommand("train",
                                       "trains a policy (in process, or over "
                                       "--servers N navsafe-servers)");
  train->add_option("--variant", train_args.variant, "raw|sz|dz reward variant (default dz)")
      ->type_name("raw|sz|dz")
      ->check(CLI::IsMember({"raw", "sz", "dz"}).description(""));
  train
      ->add_option("--profile", train_args.profile,
                   "env profile configs/profiles/<name>.pbtxt (default table1)")
      ->type_name("NAME");
  train
      ->add_option("--servers", train_args.servers,
                   "DDS servers to start and train on; 0 = in process (default 0)")
      ->type_name("N");
  train->add_option("--steps", train_args.steps, "total env steps (default 6000000)")
      ->type_name("N");
  train->add_option("--out", train_args.out, "run folder (default runs/<variant>_<profile>)")
      ->type_name("DIR");
  CLI::App* compare = app.add_subcommand("compare", "Table I of result JSONs side by side");
  compare->add_option("results", compare_results, "result.json files")
      ->type_name("RESULT.json...")
      ->required();
  compare->add_option("--out", compare_out, "write the table to this file")->type_name("FILE");
  compare->add_flag("--no-paper", compare_no_paper, "without the paper's rows");
  CLI::App* security = app.add_subcommand(
      "security", "DDS Security: the CA, identities and signed documents (docs/security.md)");
  security->require_subcommand(1);
  CLI::App* sec_init = security->add_subcommand(
      "init",
      "makes DIR: a CA, one identity per role (server, learner, planner, evaluator, "
      "scheduler), and the governance and permissions documents signed by the CA");
  std::string sec_dir;
  navsafe::dds::InitOptions sec_opt;
  sec_init->add_option("dir", sec_dir, "directory to write")->type_name("DIR")->required();
  sec_init
      ->add_option("--days", sec_opt.identity_days,
                   "validity of the identities and permissions [days] (default 365)")
      ->type_name("N")
      ->check(CLI::Range(1, 36500));
  sec_init->add_option("--ca-days", sec_opt.ca_days, "validity of a new CA [days] (default 3650)")
      ->type_name("N")
      ->check(CLI::Range(1, 36500));
  sec_init->add_flag("--reuse-ca", sec_opt.reuse_ca,
                     "keep DIR's CA; issue new identities and documents (rotation)");
  sec_init->add_flag("--force", sec_opt.force, "replace DIR's CA as well (a new trust root)");
  sec_init->fallthrough(false);
  std::string demo_security, eval_security, train_security;
  AddSecurityFlag(demo, &demo_security);
  AddSecurityFlag(eval, &eval_security);
  AddSecurityFlag(train, &train_security);
  for (CLI::App* sub : {demo, eval, train, compare, security}) sub->fallthrough(false);

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    // Help and version on stdout (exit 0); errors, with the usage of the
    // subcommand at hand, on stderr (exit 2).
    const int rc = e.get_exit_code() == 0 ? app.exit(e) : (app.exit(e, std::cerr, std::cerr), 2);
    return rc;
  }
  struct sigaction sa {};
  sa.sa_handler = OnSignal;
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
  // The terminal closed (a watched demo's window): stop as for Ctrl-C,
  // leaving nothing running.
  sigaction(SIGHUP, &sa, nullptr);
  if (*sec_init) return CmdSecurityInit(sec_dir, sec_opt);
  const std::string& security_dir =
      *demo ? demo_security : (*eval ? eval_security : train_security);
  if ((*demo || *eval || *train) && ApplySecurityFlag(security_dir) != 0) return 1;
  if (*demo) return RunEvaluation(*demo, demo_args, true);
  if (*eval) return RunEvaluation(*eval, eval_args, false);
  if (*train) return CmdTrain(*train, train_args);
  return CmdCompare(compare_results, compare_out, compare_no_paper);
}
