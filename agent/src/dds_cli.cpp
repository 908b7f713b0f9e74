#include "navsafe/agent/dds_cli.h"

#include <google/protobuf/text_format.h>
#include <spdlog/spdlog.h>

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <set>

#include "navsafe/agent/agent_config.h"
#include "navsafe/agent/checkpoint.h"
#include "navsafe/agent/dds_run.h"
#include "navsafe/agent/distributed.h"
#include "navsafe/client/client.h"
#include "navsafe/common/cli.h"
#include "navsafe/common/cli_app.h"
#include "navsafe/common/model.h"

namespace navsafe {
namespace agent {
namespace cli {

namespace {

constexpr int kDefaultLearnerPort = 17017;

using Flags = FlagValues;

// The subcommand being run, for usage errors found after parsing.
const CLI::App* g_cmd = nullptr;

bool Int(const Flags& f, const std::string& name, long long lo, long long hi, long long* out,
         std::string* err) {
  return !f.Has(name) || ParseIntArg(name, f.Get(name), lo, hi, out, err);
}

bool Seconds(const Flags& f, const std::string& name, double* out, std::string* err) {
  if (!f.Has(name)) return true;
  const std::string s = f.Get(name);
  char* end = nullptr;
  const double v = std::strtod(s.c_str(), &end);
  if (s.empty() || *end != '\0' || !(v > 0.0) || v > 1e6) {
    *err = name + " '" + s + "': expected seconds > 0";
    return false;
  }
  *out = v;
  return true;
}

std::vector<std::string> SplitIds(const std::string& s) {
  std::vector<std::string> v;
  std::string cur;
  for (char ch : s + ",") {
    if (ch == ',') {
      if (!cur.empty()) v.push_back(cur);
      cur.clear();
    } else {
      cur += ch;
    }
  }
  return v;
}

int Fail(const Status& st) {
  std::fprintf(stderr, "navsafe-agent: %s\n", st.ToString().c_str());
  return 1;
}

int Usage(const std::string& err) { return navsafe::cli::UsageError(g_cmd, err); }

// --port, else NAVSAFE_LEARNER_PORT, else the default.
bool LearnerPort(const Flags& f, long long* port, std::string* err) {
  *port = kDefaultLearnerPort;
  if (const char* v = std::getenv("NAVSAFE_LEARNER_PORT"); v != nullptr && *v != '\0') {
    char* end = nullptr;
    const long p = std::strtol(v, &end, 10);
    if (*end != '\0' || p < 0 || p > 65535) {
      *err = std::string("NAVSAFE_LEARNER_PORT='") + v + "' is not a port";
      return false;
    }
    *port = p;
  }
  return Int(f, "--port", 0, 65535, port, err);
}

// The agent + env configuration of `learn` (as `train` builds it).
Status TrainingConfig(const Flags& a, pb::AgentConfig* agent, std::shared_ptr<Model>* model,
                      std::string* usage_err) {
  *agent = DefaultAgentConfig();
  if (a.Has("--agent")) NAVSAFE_RETURN_IF_ERROR(LoadAgentConfig(a.Get("--agent"), agent));
  pb::Variant variant = agent->variant();
  if (a.Has("--variant")) {
    Status st = ParseVariant(a.Get("--variant"), &variant);
    if (!st.ok()) {
      *usage_err = st.message();
      return st;
    }
  }
  long long v = 0;
  if (!Int(a, "--total-steps", 1, 1LL << 50, &v, usage_err)) {
    return Status::InvalidArgument(*usage_err);
  }
  if (a.Has("--total-steps")) agent->mutable_trainer()->set_total_steps(v);
  if (!Int(a, "--seed", 0, 1LL << 62, &v, usage_err)) return Status::InvalidArgument(*usage_err);
  if (a.Has("--seed")) agent->mutable_trainer()->set_seed(uint64_t(v));
  if (!Int(a, "--threads", 1, 2, &v, usage_err)) return Status::InvalidArgument(*usage_err);
  if (a.Has("--threads")) agent->mutable_trainer()->set_threads(int(v));
  if (!Int(a, "--num-envs", 1, 65536, &v, usage_err)) return Status::InvalidArgument(*usage_err);
  if (a.Has("--num-envs")) agent->mutable_ppo()->set_num_envs(int(v));
  config::EnvConfig env;
  NAVSAFE_RETURN_IF_ERROR(LoadEnvConfig(a.Get("--env"), &env));
  ApplyVariant(variant, agent, &env);
  NAVSAFE_RETURN_IF_ERROR(
      ValidateAgentConfig(*agent, a.Has("--agent") ? a.Get("--agent") : "command line"));
  *model = std::make_shared<Model>();
  return BuildModel(env, a.Get("--env"), model->get());
}

}  // namespace

const std::vector<FlagSpec>& DdsFlagSpecs() {
  static const std::vector<FlagSpec> v = {
      {"--servers", "N", "Servers to use (default 1)"},
      {"--server-ids", "ID,ID", "Exactly these servers"},
      {"--domain", "D", "DDS domain id (over NAVSAFE_DOMAIN_ID)"},
      {"--partition", "P", "DDS partition (over NAVSAFE_PARTITION)"},
      {"--transport", "shm_udp|udp|loopback|discovery", "DDS transports (over NAVSAFE_TRANSPORT)"},
      {"--seeding", "backend|server", "Who seeds the episodes"},
      {"--step-timeout", "S", "Seconds to wait for a step's observations"},
      {"--discovery-timeout", "S", "Seconds to wait for the servers"},
  };
  return v;
}

const std::vector<FlagSpec>& RunDdsSpecs() {
  static const std::vector<FlagSpec> v = [] {
    std::vector<FlagSpec> f = {
        {"--backend", "inprocess|dds", "Where the envs run"},
        {"--checkpoint", "CKPT", "The policy; required"},
        {"--deterministic", "", "The deterministic action (the default)"},
        {"--stochastic", "", "Sample the actions"},
        {"--action", "mean|expected", "Which deterministic action"},
        {"--episodes", "N", "Episodes to play"},
        {"--reset", "", "--backend dds: reset the envs (take ownership) instead of following"},
        {"--takeover", "", "--backend dds: take envs another client owns"},
        {"--seed", "S", "Base seed"},
        {"--threads", "1|2", "Threads"},
        {"--idle-timeout", "S", "--backend dds: stop after this long without an observation"},
        {"--quiet", "", "--backend dds: no line per episode"},
    };
    f.insert(f.end(), DdsFlagSpecs().begin(), DdsFlagSpecs().end());
    return f;
  }();
  return v;
}

Status DdsBackendOptionsFromFlags(const std::map<std::string, std::string>& kv,
                                  DdsBackendOptions* out) {
  Flags f;
  f.kv = kv;
  DdsBackendOptions o;
  NAVSAFE_RETURN_IF_ERROR(
      ResolveDdsOptions(f.Get("--domain"), f.Get("--partition"), f.Get("--transport"), &o.dds));
  NAVSAFE_RETURN_IF_ERROR(client::ShmFromEnvironment(&o.shm));
  std::string err;
  long long v = 1;
  if (!Int(f, "--servers", 1, 64, &v, &err)) return Status::InvalidArgument(err);
  o.num_servers = int(v);
  if (f.Has("--server-ids")) {
    o.server_ids = SplitIds(f.Get("--server-ids"));
    if (o.server_ids.empty()) return Status::InvalidArgument("--server-ids: no id given");
  }
  if (f.Has("--seeding")) NAVSAFE_RETURN_IF_ERROR(ParseDdsSeeding(f.Get("--seeding"), &o.seeding));
  if (!Seconds(f, "--step-timeout", &o.step_timeout_s, &err) ||
      !Seconds(f, "--discovery-timeout", &o.discovery_timeout_s, &err)) {
    return Status::InvalidArgument(err);
  }
  *out = o;
  return Status::Ok();
}

int RunDdsMain(const CLI::App* cmd, const FlagValues& a, const std::atomic<bool>* stop) {
  g_cmd = cmd;
  std::string err;
  if (!a.Has("--checkpoint")) return Usage("run needs --checkpoint");
  if (a.On("--deterministic") && a.On("--stochastic")) {
    return Usage("--deterministic and --stochastic exclude each other");
  }
  DdsBackendOptions bo;
  Status st = DdsBackendOptionsFromFlags(a.kv, &bo);
  if (!st.ok()) return Usage(st.message());
  DdsRunOptions ro;
  ro.dds = bo.dds;
  ro.shm = bo.shm;
  ro.server_ids = bo.server_ids;
  ro.num_servers = bo.num_servers;
  ro.discovery_timeout_s = bo.discovery_timeout_s;
  ro.deterministic = !a.On("--stochastic");
  if (a.Has("--action")) {
    st = ParseDeterministicAction(a.Get("--action"), &ro.action);
    if (!st.ok()) return Usage(st.message());
  }
  ro.reset = a.On("--reset");
  ro.takeover = a.On("--takeover");
  ro.print_episodes = !a.On("--quiet");
  ro.stop = stop;
  long long v = 0;
  if (!Int(a, "--episodes", 1, 100000000, &v, &err)) return Usage(err);
  ro.episodes = int(v);
  v = 1;
  if (!Int(a, "--seed", 0, 1LL << 62, &v, &err)) return Usage(err);
  ro.seed = uint64_t(v);
  v = 1;
  if (!Int(a, "--threads", 1, 2, &v, &err)) return Usage(err);
  ro.threads = int(v);
  if (!Seconds(a, "--idle-timeout", &ro.idle_timeout_s, &err)) return Usage(err);
  pb::Checkpoint ckpt;
  st = ReadCheckpointFile(a.Get("--checkpoint"), &ckpt);
  if (!st.ok()) return Fail(st);
  DdsRunResult r;
  st = RunPolicyOverDds(ckpt, ro, &r);
  if (!st.ok()) return Fail(st);
  const double e = r.episodes > 0 ? 100.0 / r.episodes : 0.0;
  std::printf(
      "variant %s over DDS, %d env(s), %d episodes (%s, %s): success %d (%.2f%%), collision %d "
      "(%.2f%%), timeout %d (%.2f%%), other %d; %lld actions, %d claimed\n"
      "mean return %.3f, mean steps %.1f, successful: time to goal %.2f s (sim); stopped: %s\n",
      VariantName(ckpt.agent().variant()), r.envs, r.episodes,
      ro.deterministic ? "deterministic" : "stochastic", ro.reset ? "own resets" : "followed",
      r.success, r.success * e, r.collision, r.collision * e, r.timeout, r.timeout * e, r.other,
      (long long)r.actions, r.claimed, r.mean_return, r.mean_steps, r.mean_time_to_goal_s,
      r.stop_reason.c_str());
  std::fflush(stdout);
  return 0;
}

static int LearnMain(const FlagValues& a, const std::atomic<bool>* stop) {
  std::string err;
  if (!a.Has("--env")) return Usage("learn needs --env");
  if (!a.Has("--out-dir")) return Usage("learn needs --out-dir");
  LearnerOptions lo;
  std::shared_ptr<Model> model;
  Status st = TrainingConfig(a, &lo.agent, &model, &err);
  if (!st.ok()) return err.empty() ? Fail(st) : Usage(err);
  long long v = 0;
  if (!LearnerPort(a, &v, &err)) return Usage(err);
  lo.port = int(v);
  v = 1;
  if (!Int(a, "--workers", 1, 1024, &v, &err)) return Usage(err);
  lo.workers = int(v);
  v = 0;
  if (!Int(a, "--fragments-per-update", 1, 1024, &v, &err)) return Usage(err);
  lo.fragments_per_update = int(v);
  if (!Seconds(a, "--worker-timeout", &lo.worker_timeout_s, &err)) return Usage(err);
  lo.env = model->cfg;
  lo.env_source = a.Get("--env");
  lo.out_dir = a.Get("--out-dir");
  lo.port_file = a.Get("--port-file");
  lo.bind = a.Get("--bind", "127.0.0.1");
  lo.progress = !a.On("--quiet");
  lo.resume = a.Get("--resume");
  lo.stop = stop;
  Learner learner(lo);
  st = learner.Init();
  if (!st.ok()) return Fail(st);
  st = learner.Run(lo.agent.trainer().total_steps());
  const LearnerStats& s = learner.stats();
  spdlog::info(
      "learn: {} update(s), {} env steps; fragments: {} used, {} stale, {} rejected; {} "
      "worker(s) seen",
      s.updates, s.env_steps, s.fragments_used, s.fragments_stale, s.fragments_rejected,
      s.workers_seen);
  if (!st.ok()) return Fail(st);
  return 0;
}

static int ActMain(const FlagValues& a, const std::atomic<bool>* stop) {
  std::string err;
  WorkerOptions wo;
  wo.backend = a.Get("--backend", "inprocess");
  if (wo.backend != "inprocess" && wo.backend != "dds") {
    return Usage("--backend '" + wo.backend + "': expected inprocess or dds");
  }
  long long v = 0;
  if (a.Has("--port-file")) {
    wo.port_file = a.Get("--port-file");
    if (!Int(a, "--port", 1, 65535, &v, &err)) return Usage(err);
    wo.port = int(v);
  } else {
    if (!LearnerPort(a, &v, &err)) return Usage(err);
    if (v == 0) return Usage("act needs the learner's port (--port or --port-file)");
    wo.port = int(v);
  }
  v = 0;
  if (!Int(a, "--threads", 1, 2, &v, &err)) return Usage(err);
  wo.threads = int(v);
  if (!Seconds(a, "--connect-timeout", &wo.connect_timeout_s, &err)) return Usage(err);
  wo.name = a.Get("--name", "act");
  wo.host = a.Get("--host", "127.0.0.1");
  if (wo.backend == "dds") {
    Status st = DdsBackendOptionsFromFlags(a.kv, &wo.dds);
    if (!st.ok()) return Usage(st.message());
  }
  wo.stop = stop;
  WorkerStats ws;
  Status st = RunWorker(wo, &ws);
  spdlog::info("act: worker {}: {} fragment(s), {} env steps, last version {}", ws.worker_index,
               ws.fragments, ws.env_steps, ws.last_version);
  if (!st.ok()) return Fail(st);
  return 0;
}

static int EnvConfigMain(const FlagValues& a) {
  if (!a.Has("--env") || !a.Has("--variant")) return Usage("env-config needs --env and --variant");
  pb::Variant variant;
  Status st = ParseVariant(a.Get("--variant"), &variant);
  if (!st.ok()) return Usage(st.message());
  config::EnvConfig env;
  st = LoadEnvConfig(a.Get("--env"), &env);
  if (!st.ok()) return Fail(st);
  pb::AgentConfig agent = DefaultAgentConfig();
  ApplyVariant(variant, &agent, &env);
  Model model;
  st = BuildModel(env, a.Get("--env"), &model);
  if (!st.ok()) return Fail(st);
  config::EnvConfig out = model.cfg;
  // BuildModel resolved a relative map file against the profile's
  // directory; absolute, it stays findable from wherever the file goes.
  if (!out.world().map_yaml().empty()) {
    out.mutable_world()->set_map_yaml(
        std::filesystem::absolute(out.world().map_yaml()).lexically_normal().string());
  }
  std::string text;
  google::protobuf::TextFormat::PrintToString(out, &text);
  text = "# navsafe-agent env-config --env " + a.Get("--env") + " --variant " +
         VariantName(variant) + "\n# (the variant's reward and observation zone model applied)\n" +
         text;
  if (!a.Has("--out")) {
    std::fwrite(text.data(), 1, text.size(), stdout);
    return 0;
  }
  std::ofstream f(a.Get("--out"), std::ios::trunc);
  f << text;
  if (!f) return Fail(Status::IoError(a.Get("--out") + ": cannot write"));
  return 0;
}

DdsCommands::DdsCommands(CLI::App* app) {
  learn_ = app->add_subcommand(
      "learn", "Train as a learner that actors (act) feed over TCP (docs/deployment.md)");
  AddFlags(learn_,
           {
               {"--env", "PROFILE", "Env profile (EnvConfig .pbtxt); required"},
               {"--variant", "raw|sz|dz", "The variant (default: the agent config's)"},
               {"--agent", "AGENT_CFG", "Agent config (AgentConfig .pbtxt)"},
               {"--out-dir", "DIR", "Run directory; required", {"--out"}},
               {"--total-steps", "N", "Env steps to train for"},
               {"--seed", "S", "Seed of the run"},
               {"--resume", "CKPT", "Continue from this checkpoint"},
               {"--threads", "1|2", "Threads"},
               {"--num-envs", "N", "Environments per rollout"},
               {"--port", "P", "Port (else NAVSAFE_LEARNER_PORT, else 17017; 0: any free port)"},
               {"--port-file", "F", "Write the port listened on to this file"},
               {"--workers", "W", "Actors to wait for"},
               {"--bind", "ADDR",
                "Address to listen on (default 127.0.0.1; another exposes an unauthenticated "
                "port, for trusted networks only)"},
               {"--fragments-per-update", "K", "Rollout fragments per update"},
               {"--worker-timeout", "S", "An actor silent this long is dropped"},
               {"--quiet", "", "No progress lines"},
           },
           &learn_v_);
  act_ = app->add_subcommand("act", "Collect rollouts for a learner (learn)");
  std::vector<FlagSpec> act = {
      {"--port", "P", "The learner's port"},
      {"--port-file", "F", "Read the learner's port from this file"},
      {"--host", "HOST", "The learner's address (default 127.0.0.1)"},
      {"--backend", "inprocess|dds", "Where the envs run (default inprocess)"},
      {"--threads", "1|2", "Threads"},
      {"--name", "NAME", "This actor's name"},
      {"--connect-timeout", "S", "Seconds to wait for the learner"},
  };
  act.insert(act.end(), DdsFlagSpecs().begin(), DdsFlagSpecs().end());
  AddFlags(act_, act, &act_v_);
  env_config_ = app->add_subcommand(
      "env-config",
      "Print (or write) the env config a variant trains on: the profile with the "
      "variant's reward and observation zone model applied");
  AddFlags(env_config_,
           {
               {"--env", "PROFILE", "Env profile; required"},
               {"--variant", "raw|sz|dz", "The variant; required"},
               {"--out", "FILE", "Write here instead of stdout"},
           },
           &env_config_v_);
  app->footer(
      "DDS flags override NAVSAFE_DOMAIN_ID / NAVSAFE_PARTITION / NAVSAFE_TRANSPORT; "
      "NAVSAFE_SHM=0 keeps batched envs off the servers' shared-memory channel, DDS only. "
      "Exit status: 0 ok, 1 error, 2 bad command line.");
}

int DdsCommands::Run(const std::atomic<bool>* stop) {
  if (learn_->parsed()) {
    g_cmd = learn_;
    return LearnMain(learn_v_, stop);
  }
  if (act_->parsed()) {
    g_cmd = act_;
    return ActMain(act_v_, stop);
  }
  if (env_config_->parsed()) {
    g_cmd = env_config_;
    return EnvConfigMain(env_config_v_);
  }
  return 2;
}

}  // namespace cli
}  // namespace agent
}  // namespace navsafe
