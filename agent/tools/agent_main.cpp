// navsafe-agent: train a PPO policy in process, or run (evaluate) one.
//
//   navsafe-agent train --env configs/profiles/table1.pbtxt --variant dz
//                       [--agent agent.pbtxt] --out runs/dz [--total-steps N]
//                       [--seed S] [--resume runs/dz/latest.ckpt] [--threads 2]
//                       [--num-envs N] [--quiet] [--backend inprocess|dds [DDS flags]]
//   navsafe-agent run --checkpoint runs/dz/final.ckpt [--episodes 500]
//                     [--deterministic | --stochastic] [--set paper|hard|crossing|random]
//                     [--humans N] [--env profile.pbtxt] [--seed S]
//                     [--threads 2] [--num-envs 16]
//
// With the DDS service built (NAVSAFE_AGENT_WITH_DDS): `train --backend dds`,
// `run --backend dds`, `learn`, `act` and `env-config` (navsafe/agent/dds_cli.h).
//
// main() parses the command line into an options struct and runs one app
// function; SIGINT/SIGTERM stop training after the current update (a
// checkpoint is written). Exit status: 0 ok, 1 error, 2 bad command line.
#include <spdlog/spdlog.h>

#include <atomic>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "navsafe/agent/agent_config.h"
#include "navsafe/agent/backend.h"
#include "navsafe/agent/checkpoint.h"
#include "navsafe/agent/evaluate.h"
#include "navsafe/agent/trainer.h"
#include "navsafe/common/cli.h"
#include "navsafe/common/model.h"
#ifdef NAVSAFE_AGENT_WITH_DDS
#include "navsafe/agent/dds_backend.h"
#include "navsafe/agent/dds_cli.h"
#endif

namespace {

using namespace navsafe;
using namespace navsafe::agent;

std::atomic<bool> g_stop{false};
void OnSignal(int) { g_stop.store(true); }

const char* kUsage =
    "usage:\n"
    "  navsafe-agent train --env PROFILE --variant raw|sz|dz [--agent AGENT_CFG] --out DIR\n"
    "                      [--total-steps N] [--seed S] [--resume CKPT] [--threads 1|2]\n"
    "                      [--num-envs N] [--quiet] [--backend inprocess|dds]\n"
    "  navsafe-agent run --checkpoint CKPT [--episodes N] [--deterministic|--stochastic]\n"
    "                    [--action mean|expected]\n"
    "                    [--set paper|hard|crossing|random] [--humans N] [--env PROFILE]\n"
    "                    [--seed S]\n"
    "                    [--threads 1|2] [--num-envs N]\n";

struct Args {
  std::map<std::string, std::string> kv;
  std::vector<std::string> flags;
  bool Has(const std::string& k) const { return kv.count(k) > 0; }
  bool Flag(const std::string& f) const {
    for (const auto& x : flags)
      if (x == f) return true;
    return false;
  }
};

bool ParseArgs(int argc, char** argv, const std::vector<std::string>& valued,
               const std::vector<std::string>& boolean, Args* out, std::string* err) {
  for (int i = 2; i < argc; ++i) {
    const std::string a = argv[i];
    bool known = false;
    for (const auto& v : valued) {
      if (a == v) {
        if (i + 1 >= argc) {
          *err = a + " needs a value";
          return false;
        }
        out->kv[a] = argv[++i];
        known = true;
        break;
      }
    }
    if (known) continue;
    for (const auto& b : boolean) {
      if (a == b) {
        out->flags.push_back(a);
        known = true;
        break;
      }
    }
    if (!known) {
      *err = "unknown argument '" + a + "'";
      return false;
    }
  }
  return true;
}

int Fail(const Status& st) {
  std::fprintf(stderr, "navsafe-agent: %s\n", st.ToString().c_str());
  return 1;
}

int Usage(const std::string& err) {
  std::fprintf(stderr, "navsafe-agent: %s\n%s", err.c_str(), kUsage);
  return 2;
}

std::vector<std::string> TrainFlags() {
  std::vector<std::string> v = {"--env",  "--variant", "--agent",   "--out",      "--total-steps",
                                "--seed", "--resume",  "--threads", "--num-envs", "--backend"};
#ifdef NAVSAFE_AGENT_WITH_DDS
  v.insert(v.end(), cli::TrainDdsFlags().begin(), cli::TrainDdsFlags().end());
#endif
  return v;
}

int Train(int argc, char** argv) {
  Args a;
  std::string err;
  if (!ParseArgs(argc, argv, TrainFlags(), {"--quiet"}, &a, &err)) return Usage(err);
  if (!a.Has("--env")) return Usage("train needs --env");
  if (!a.Has("--out")) return Usage("train needs --out");

  pb::AgentConfig agent = DefaultAgentConfig();
  if (a.Has("--agent")) {
    const Status st = LoadAgentConfig(a.kv["--agent"], &agent);
    if (!st.ok()) return Fail(st);
  }
  pb::Variant variant = agent.variant();
  if (a.Has("--variant")) {
    const Status st = ParseVariant(a.kv["--variant"], &variant);
    if (!st.ok()) return Usage(st.message());
  }
  long long v = 0;
  if (a.Has("--total-steps")) {
    if (!ParseIntArg("--total-steps", a.kv["--total-steps"], 1, 1LL << 50, &v, &err))
      return Usage(err);
    agent.mutable_trainer()->set_total_steps(v);
  }
  if (a.Has("--seed")) {
    if (!ParseIntArg("--seed", a.kv["--seed"], 0, 1LL << 62, &v, &err)) return Usage(err);
    agent.mutable_trainer()->set_seed(uint64_t(v));
  }
  if (a.Has("--threads")) {
    if (!ParseIntArg("--threads", a.kv["--threads"], 1, 2, &v, &err)) return Usage(err);
    agent.mutable_trainer()->set_threads(int(v));
  }
  if (a.Has("--num-envs")) {
    if (!ParseIntArg("--num-envs", a.kv["--num-envs"], 1, 4096, &v, &err)) return Usage(err);
    agent.mutable_ppo()->set_num_envs(int(v));
  }

  config::EnvConfig env;
  Status st = LoadEnvConfig(a.kv["--env"], &env);
  if (!st.ok()) return Fail(st);
  ApplyVariant(variant, &agent, &env);
  st = ValidateAgentConfig(agent, a.Has("--agent") ? a.kv["--agent"] : "command line");
  if (!st.ok()) return Fail(st);
  auto model = std::make_shared<Model>();
  st = BuildModel(env, a.kv["--env"], model.get());
  if (!st.ok()) return Fail(st);

  // A resumed run starts its envs from a fresh seed (see ResumeEnvSeed).
  int64_t resume_updates = 0;
  if (a.Has("--resume")) {
    pb::Checkpoint c;
    st = ReadCheckpointFile(a.kv["--resume"], &c);
    if (!st.ok()) return Fail(st);
    resume_updates = c.updates();
  }
  Parallel2 par(agent.trainer().threads() == 2);
  VecEnvOptions vo;
  vo.num_envs = agent.ppo().num_envs();
  vo.base_seed = ResumeEnvSeed(agent.trainer().seed(), resume_updates);
  vo.stream = SeedStream::kTraining;
  std::unique_ptr<EnvBackend> backend;
  const std::string backend_name = a.Has("--backend") ? a.kv["--backend"] : "inprocess";
  if (backend_name == "dds") {
#ifdef NAVSAFE_AGENT_WITH_DDS
    DdsBackendOptions dopt;
    st = cli::DdsBackendOptionsFromFlags(a.kv, &dopt);
    if (!st.ok()) return Usage(st.message());
    dopt.num_envs = a.Has("--num-envs") ? agent.ppo().num_envs() : 0;  // 0: all the servers'
    dopt.base_seed = vo.base_seed;
    std::unique_ptr<DdsBackend> dds;
    st = DdsBackend::Create(dopt, model, &dds);
    if (!st.ok()) return Fail(st);
    agent.mutable_ppo()->set_num_envs(dds->num_envs());
    backend = std::move(dds);
#else
    return Usage("--backend dds: this navsafe-agent was built without the DDS service");
#endif
  } else if (backend_name == "inprocess") {
    backend = std::make_unique<InProcessBackend>(model, vo, &par);
  } else {
    return Usage("--backend '" + backend_name + "': expected inprocess or dds");
  }

  TrainerOptions to;
  to.agent = agent;
  to.env = model->cfg;
  to.out_dir = a.kv["--out"];
  to.progress = !a.Flag("--quiet");
  to.stop = &g_stop;
  Trainer trainer(to, backend.get(), &par);
  st = trainer.Init();
  if (!st.ok()) return Fail(st);
  if (a.Has("--resume")) {
    st = trainer.Resume(a.kv["--resume"]);
    if (!st.ok()) return Fail(st);
    spdlog::info("resumed from {} at {} env steps, update {}", a.kv["--resume"],
                 trainer.env_steps(), trainer.updates());
  }
  spdlog::info("training {} on {} ({} envs × {} steps per update, {} thread(s)) → {}",
               VariantName(variant), a.kv["--env"], agent.ppo().num_envs(),
               agent.ppo().rollout_steps(), agent.trainer().threads(), to.out_dir);
  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);
  st = trainer.Train(agent.trainer().total_steps());
  if (!st.ok()) return Fail(st);
  spdlog::info("{} at {} env steps; checkpoint {}/latest.ckpt", g_stop.load() ? "stopped" : "done",
               trainer.env_steps(), to.out_dir);
  return 0;
}

int Run(int argc, char** argv) {
  Args a;
  std::string err;
  if (!ParseArgs(argc, argv,
                 {"--checkpoint", "--episodes", "--set", "--humans", "--env", "--seed", "--threads",
                  "--num-envs", "--action"},
                 {"--deterministic", "--stochastic"}, &a, &err))
    return Usage(err);
  if (!a.Has("--checkpoint")) return Usage("run needs --checkpoint");
  if (a.Flag("--deterministic") && a.Flag("--stochastic"))
    return Usage("--deterministic and --stochastic exclude each other");
  EvalOptions eo;
  eo.deterministic = !a.Flag("--stochastic");
  long long v = 0;
  if (a.Has("--episodes")) {
    if (!ParseIntArg("--episodes", a.kv["--episodes"], 1, 100000000, &v, &err)) return Usage(err);
    eo.episodes = int(v);
  }
  if (a.Has("--seed")) {
    if (!ParseIntArg("--seed", a.kv["--seed"], 0, 1LL << 62, &v, &err)) return Usage(err);
    eo.seed = uint64_t(v);
  }
  if (a.Has("--num-envs")) {
    if (!ParseIntArg("--num-envs", a.kv["--num-envs"], 1, 4096, &v, &err)) return Usage(err);
    eo.num_envs = int(v);
  }
  int threads = 2;
  if (a.Has("--threads")) {
    if (!ParseIntArg("--threads", a.kv["--threads"], 1, 2, &v, &err)) return Usage(err);
    threads = int(v);
  }
  const std::string set = a.Has("--set") ? a.kv["--set"] : "paper";
  if (set == "random") {
    eo.benchmark = false;
  } else if (!BenchmarkSetByName(set, &eo.set)) {
    return Usage("--set '" + set + "': expected paper, hard, crossing or random");
  }
  if (a.Has("--humans")) {
    if (set != "random") return Usage("--humans applies to --set random only");
    if (!ParseIntArg("--humans", a.kv["--humans"], 0, 1000, &v, &err)) return Usage(err);
    eo.num_humans = int(v);
  }

  pb::Checkpoint ckpt;
  Status st = ReadCheckpointFile(a.kv["--checkpoint"], &ckpt);
  if (!st.ok()) return Fail(st);
  // The benchmark sets play the empty arena whatever obstacles training had;
  // --set random plays the training distribution itself.
  config::EnvConfig env = eo.benchmark ? BenchmarkEnvOf(ckpt.env()) : ckpt.env();
  std::string env_source = a.kv["--checkpoint"] + " (env)";
  if (a.Has("--env")) {
    st = LoadEnvConfig(a.kv["--env"], &env);
    if (!st.ok()) return Fail(st);
    // The observation must be the one the policy was trained on.
    pb::AgentConfig agent = ckpt.agent();
    ApplyVariant(agent.variant(), &agent, &env);
    env_source = a.kv["--env"];
  }
  auto model = std::make_shared<Model>();
  st = BuildModel(env, env_source, model.get());
  if (!st.ok()) return Fail(st);
  std::unique_ptr<Policy> policy;
  st = MakePolicyFromCheckpoint(ckpt, MakeObsLayout(*model), &policy);
  if (!st.ok()) return Fail(Status::InvalidArgument(a.kv["--checkpoint"] + ": " + st.message()));
  Parallel2 par(threads == 2);
  policy->SetParallel(&par);
  if (a.Has("--action")) {
    Policy::DeterministicAction act;
    st = ParseDeterministicAction(a.kv["--action"], &act);
    if (!st.ok()) return Usage(st.message());
    policy->set_deterministic_action(act);
  }
  EvalResult r;
  st = Evaluate(policy.get(), model, eo, &par, &r);
  if (!st.ok()) return Fail(st);
  std::printf(
      "variant %s, set %s, %d episodes (%s): success %d (%.2f%%), collision %d (%.2f%%), "
      "timeout %d (%.2f%%), other %d\n"
      "mean return %.3f, mean steps %.1f, successful: time to goal %.2f s (sim), path %.2f m\n",
      VariantName(ckpt.agent().variant()), set.c_str(), r.episodes,
      !eo.deterministic ? "stochastic"
      : policy->deterministic_action() == Policy::DeterministicAction::kExpected
          ? "deterministic, expected action"
          : "deterministic",
      r.success, 100.0 * r.success / r.episodes, r.collision, 100.0 * r.collision / r.episodes,
      r.timeout, 100.0 * r.timeout / r.episodes, r.other, r.mean_return, r.mean_steps,
      r.mean_time_to_goal_s, r.mean_path_length_m);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) return Usage("missing command");
  const std::string cmd = argv[1];
  if (cmd == "help" || WantsHelp(argc, argv)) {
    std::printf("%s", kUsage);
#ifdef NAVSAFE_AGENT_WITH_DDS
    std::printf("%s", cli::kDdsUsage);
#endif
    return 0;
  }
#ifdef NAVSAFE_AGENT_WITH_DDS
  if (cmd == "learn" || cmd == "act" || (cmd == "run" && cli::WantsDdsBackend(argc, argv))) {
    std::signal(SIGINT, OnSignal);
    std::signal(SIGTERM, OnSignal);
    if (cmd == "learn") return cli::LearnMain(argc, argv, &g_stop);
    if (cmd == "act") return cli::ActMain(argc, argv, &g_stop);
    return cli::RunDdsMain(argc, argv, &g_stop);
  }
  if (cmd == "env-config") return cli::EnvConfigMain(argc, argv);
#endif
  if (cmd == "train") return Train(argc, argv);
  if (cmd == "run") return Run(argc, argv);
  return Usage("unknown command '" + cmd + "'");
}
