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
#include "navsafe/common/model.h"

namespace navsafe {
namespace agent {
namespace cli {

const char* const kDdsUsage =
    "  navsafe-agent train --backend dds ... [DDS flags]   (envs of navsafe-servers)\n"
    "  navsafe-agent run --backend dds --checkpoint CKPT [--deterministic|--stochastic]\n"
    "                    [--action mean|expected]\n"
    "                    [--episodes N] [--reset] [--takeover] [--seed S] [--threads 1|2]\n"
    "                    [--idle-timeout S] [--quiet] [DDS flags]\n"
    "  navsafe-agent learn --env PROFILE --variant raw|sz|dz [--agent AGENT_CFG] --out DIR\n"
    "                      [--total-steps N] [--seed S] [--resume CKPT] [--threads 1|2]\n"
    "                      [--num-envs N] [--port P] [--port-file F] [--workers W]\n"
    "                      [--bind ADDR]\n"
    "                      [--fragments-per-update K] [--worker-timeout S] [--quiet]\n"
    "  navsafe-agent act [--port P | --port-file F] [--host HOST] [--backend inprocess|dds]\n"
    "                    [--threads 1|2] [--name NAME] [--connect-timeout S] [DDS flags]\n"
    "  navsafe-agent env-config --env PROFILE --variant raw|sz|dz [--out FILE]\n"
    "DDS flags: [--servers N] [--server-ids ID,ID] [--domain D] [--partition P]\n"
    "           [--transport shm_udp|udp|loopback|discovery] [--seeding backend|server]\n"
    "           [--step-timeout S] [--discovery-timeout S]\n"
    "(flags override NAVSAFE_DOMAIN_ID / NAVSAFE_PARTITION / NAVSAFE_TRANSPORT; NAVSAFE_SHM=0\n"
    " keeps batched envs off the servers' shared-memory channel, DDS only; the learner's\n"
    " port: --port, else NAVSAFE_LEARNER_PORT, else 17017; it listens on --bind, default\n"
    " 127.0.0.1: another address exposes an unauthenticated port, for trusted networks only)\n";

namespace {

constexpr int kDefaultLearnerPort = 17017;

const std::vector<std::string> kDdsValued = {"--servers",      "--server-ids",       "--domain",
                                             "--partition",    "--transport",        "--seeding",
                                             "--step-timeout", "--discovery-timeout"};

struct Flags {
  std::map<std::string, std::string> kv;
  std::set<std::string> on;
  bool Has(const std::string& k) const { return kv.count(k) != 0; }
  std::string Get(const std::string& k, const std::string& def = "") const {
    auto it = kv.find(k);
    return it == kv.end() ? def : it->second;
  }
  bool On(const std::string& f) const { return on.count(f) != 0; }
};

bool Parse(int argc, char** argv, std::vector<std::string> valued,
           const std::vector<std::string>& boolean, Flags* out, std::string* err) {
  for (int i = 2; i < argc; ++i) {
    const std::string a = argv[i];
    if (std::find(valued.begin(), valued.end(), a) != valued.end()) {
      if (i + 1 >= argc) {
        *err = a + " needs a value";
        return false;
      }
      out->kv[a] = argv[++i];
    } else if (std::find(boolean.begin(), boolean.end(), a) != boolean.end()) {
      out->on.insert(a);
    } else {
      *err = "unknown argument '" + a + "'";
      return false;
    }
  }
  return true;
}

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

int Usage(const std::string& err) {
  std::fprintf(stderr, "navsafe-agent: %s\nusage:\n%s", err.c_str(), kDdsUsage);
  return 2;
}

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

const std::vector<std::string>& TrainDdsFlags() {
  static const std::vector<std::string> v = [] {
    std::vector<std::string> f = {"--backend"};
    f.insert(f.end(), kDdsValued.begin(), kDdsValued.end());
    return f;
  }();
  return v;
}

bool WantsDdsBackend(int argc, char** argv) {
  for (int i = 2; i + 1 < argc; ++i) {
    if (std::string(argv[i]) == "--backend" && std::string(argv[i + 1]) == "dds") return true;
  }
  return false;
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

int RunDdsMain(int argc, char** argv, const std::atomic<bool>* stop) {
  Flags a;
  std::string err;
  std::vector<std::string> valued = {"--backend", "--checkpoint",   "--episodes", "--seed",
                                     "--threads", "--idle-timeout", "--action"};
  valued.insert(valued.end(), kDdsValued.begin(), kDdsValued.end());
  if (!Parse(argc, argv, valued,
             {"--deterministic", "--stochastic", "--reset", "--takeover", "--quiet"}, &a, &err)) {
    return Usage(err);
  }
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
    st = ParseDeterministicAction(a.kv["--action"], &ro.action);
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

int LearnMain(int argc, char** argv, const std::atomic<bool>* stop) {
  Flags a;
  std::string err;
  if (!Parse(argc, argv,
             {"--env", "--variant", "--agent", "--out", "--total-steps", "--seed", "--resume",
              "--threads", "--num-envs", "--port", "--port-file", "--workers", "--bind",
              "--fragments-per-update", "--worker-timeout"},
             {"--quiet"}, &a, &err)) {
    return Usage(err);
  }
  if (!a.Has("--env")) return Usage("learn needs --env");
  if (!a.Has("--out")) return Usage("learn needs --out");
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
  lo.out_dir = a.Get("--out");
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

int ActMain(int argc, char** argv, const std::atomic<bool>* stop) {
  Flags a;
  std::string err;
  std::vector<std::string> valued = {"--port", "--port-file", "--backend",        "--threads",
                                     "--name", "--host",      "--connect-timeout"};
  valued.insert(valued.end(), kDdsValued.begin(), kDdsValued.end());
  if (!Parse(argc, argv, valued, {}, &a, &err)) return Usage(err);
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

int EnvConfigMain(int argc, char** argv) {
  Flags a;
  std::string err;
  if (!Parse(argc, argv, {"--env", "--variant", "--out"}, {}, &a, &err)) return Usage(err);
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

}  // namespace cli
}  // namespace agent
}  // namespace navsafe
