// navsafe-agent: train a PPO policy in process, or run (evaluate) one.
//
//   navsafe-agent train --env configs/profiles/table1.pbtxt --variant dz
//                       [--agent agent.pbtxt] --out-dir runs/dz [--total-steps N]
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
// main() parses the command line (CLI11, navsafe/agent/cli_flags.h) and runs
// one app function; --help of each subcommand lists its flags; SIGINT/SIGTERM stop training after
// the current update (a checkpoint is written). Exit status: 0 ok, 1 error, 2 bad command line.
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
#include "navsafe/agent/cli_flags.h"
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
namespace acli = navsafe::agent::cli;

std::atomic<bool> g_stop{false};
void OnSignal(int) { g_stop.store(true); }

using acli::FlagSpec;
using acli::FlagValues;

// The subcommand being run, for usage errors found after parsing.
const CLI::App* g_cmd = nullptr;

int Fail(const Status& st) {
  std::fprintf(stderr, "navsafe-agent: %s\n", st.ToString().c_str());
  return 1;
}

int Usage(const std::string& err) { return navsafe::cli::UsageError(g_cmd, err); }

const std::vector<FlagSpec>& TrainSpecs() {
  static const std::vector<FlagSpec> v = [] {
    std::vector<FlagSpec> f = {
        {"--env", "PROFILE", "Env profile (EnvConfig .pbtxt); required"},
        {"--variant", "raw|sz|dz", "The variant (default: the agent config's)"},
        {"--agent", "AGENT_CFG", "Agent config (AgentConfig .pbtxt)"},
        {"--out-dir", "DIR", "Run directory (checkpoints, train_log.jsonl); required", {"--out"}},
        {"--total-steps", "N", "Env steps to train for"},
        {"--seed", "S", "Seed of the run"},
        {"--resume", "CKPT", "Continue from this checkpoint"},
        {"--init", "CKPT",
         "Start from this checkpoint's weights (warm start: a new optimiser and counters; the "
         "network must match, the variant may differ)"},
        {"--threads", "1|2", "Threads"},
        {"--num-envs", "N", "Environments per rollout"},
        {"--quiet", "", "No progress lines"},
        {"--backend", "inprocess|dds", "Where the envs run (default inprocess)"},
    };
#ifdef NAVSAFE_AGENT_WITH_DDS
    f.insert(f.end(), acli::DdsFlagSpecs().begin(), acli::DdsFlagSpecs().end());
#endif
    return f;
  }();
  return v;
}

const std::vector<FlagSpec>& RunSpecs() {
  static const std::vector<FlagSpec> v = {
      {"--checkpoint", "CKPT", "The policy; required"},
      {"--episodes", "N", "Episodes to play (default 500)"},
      {"--deterministic", "", "The deterministic action (the default)"},
      {"--stochastic", "", "Sample the actions"},
      {"--action", "mean|expected", "Which deterministic action"},
      {"--set", "paper|hard|crossing|dense|circle|...|random",
       "Episode set (default paper; the crowd sets of docs/scenarios.md)"},
      {"--humans", "N", "People per episode (--set random only)"},
      {"--env", "PROFILE", "Env profile instead of the checkpoint's"},
      {"--seed", "S", "Base seed of the evaluation stream"},
      {"--threads", "1|2", "Threads (default 2)"},
      {"--num-envs", "N", "Environments played at once"},
      {"--backend", "inprocess|dds", "Where the envs run (default inprocess)"},
  };
  return v;
}

int Train(FlagValues& a) {
  std::string err;
  if (!a.Has("--env")) return Usage("train needs --env");
  if (!a.Has("--out-dir")) return Usage("train needs --out-dir");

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

  if (a.Has("--resume") && a.Has("--init")) {
    return Usage(
        "--resume and --init: give one (--resume continues a run, --init starts a new one)");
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
    st = acli::DdsBackendOptionsFromFlags(a.kv, &dopt);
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
  to.out_dir = a.kv["--out-dir"];
  to.progress = !a.On("--quiet");
  to.stop = &g_stop;
  Trainer trainer(to, backend.get(), &par);
  st = trainer.Init();
  if (!st.ok()) return Fail(st);
  if (a.Has("--resume")) {
    st = trainer.Resume(a.kv["--resume"]);
    if (!st.ok()) return Fail(st);
    spdlog::info("resumed from {} at {} env steps, update {}", a.kv["--resume"],
                 trainer.env_steps(), trainer.updates());
  } else if (a.Has("--init")) {
    st = trainer.InitFrom(a.kv["--init"]);
    if (!st.ok()) return Fail(st);
    spdlog::info("warm start from {}", a.kv["--init"]);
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

int Run(FlagValues& a) {
  std::string err;
  if (!a.Has("--checkpoint")) return Usage("run needs --checkpoint");
  if (a.On("--deterministic") && a.On("--stochastic"))
    return Usage("--deterministic and --stochastic exclude each other");
  EvalOptions eo;
  eo.deterministic = !a.On("--stochastic");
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
  CLI::App app("Train a PPO policy in process, or run (evaluate) one.", "navsafe-agent");
  navsafe::cli::Configure(&app);
  app.require_subcommand(1);
  app.footer("Exit status: 0 ok, 1 error, 2 bad command line.");
  FlagValues train_v, run_v;
  CLI::App* train = app.add_subcommand("train", "Train a policy (PPO)");
  acli::AddFlags(train, TrainSpecs(), &train_v);
  CLI::App* run = app.add_subcommand("run", "Evaluate a policy");
  acli::AddFlags(run, RunSpecs(), &run_v);
#ifdef NAVSAFE_AGENT_WITH_DDS
  // run --backend dds takes these too; without it they are refused.
  std::vector<FlagSpec> run_dds_only;
  for (const FlagSpec& f : acli::RunDdsSpecs()) {
    bool known = false;
    for (const FlagSpec& g : RunSpecs()) known = known || g.name == f.name;
    if (!known) run_dds_only.push_back(f);
  }
  acli::AddFlags(run, run_dds_only, &run_v);
  acli::DdsCommands dds(&app);
#endif
  if (argc == 2 && std::string(argv[1]) == "help") {
    std::printf("%s", app.help().c_str());
    return 0;
  }
  if (const int rc = navsafe::cli::Parse(&app, argc, argv); rc >= 0) return rc;
  if (train->parsed()) {
    g_cmd = train;
    return Train(train_v);
  }
  g_cmd = run;
#ifdef NAVSAFE_AGENT_WITH_DDS
  const std::string backend = run_v.Get("--backend", "inprocess");
  if (run->parsed() && backend != "inprocess" && backend != "dds") {
    return Usage("--backend must be inprocess or dds, not '" + backend + "'");
  }
  if (run->parsed() && backend == "dds") {
    // The in-process evaluation's own flags do not apply over DDS.
    for (const char* f : {"--set", "--humans", "--env", "--num-envs"}) {
      if (run_v.Has(f)) return Usage(std::string(f) + " applies to run without --backend dds");
    }
    std::signal(SIGINT, OnSignal);
    std::signal(SIGTERM, OnSignal);
    return acli::RunDdsMain(run, run_v, &g_stop);
  }
  if (run->parsed()) {
    const std::vector<std::string> given = acli::GivenAmong(run_v, run_dds_only);
    if (!given.empty()) return Usage(given.front() + " applies to run --backend dds only");
    return Run(run_v);
  }
  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);
  return dds.Run(&g_stop);
#else
  if (run->parsed()) {
    if (run_v.Has("--backend") && run_v.Get("--backend") != "inprocess") {
      return Usage("--backend dds: this navsafe-agent was built without the DDS service");
    }
    return Run(run_v);
  }
  return 2;
#endif
}
