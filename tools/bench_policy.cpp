// navsafe-bench-policy: the results benchmark of a trained policy, in
// process. Runs the SPEC §8 benchmark set (or scenario files) from the
// evaluation seed stream with the deterministic policy and judges every
// episode with the evaluator's own metrics (Table I: success, collision,
// per-class distances and zone times in both conventions, Fig. 4), writing
// result.json, episodes.csv and table1.md. The DDS path (navsafe eval)
// gives the same statistics through the service; this one is for quick
// checks, the class-shuffle and semantic-stream ablations and unseen
// scenario files.
//
//   navsafe-bench-policy --checkpoint policies/table1/dz.ckpt [--episodes 500]
//       [--set paper|hard|crossing|encounter|gap] [--seed 1] [--scenario FILE]...
//       [--class-shuffle 2,1,0|random|derange] [--shuffle-keeps-radius] [--human-range M]
//       [--env-overlay FILE[,FILE...]]
//       [--label NAME] [--out-dir DIR] [--records FILE]
//       [--stochastic | --action mean|expected] [--shuffle-ablation] [--shuffle-ceiling]
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "navsafe/agent/agent_config.h"
#include "navsafe/agent/checkpoint.h"
#include "navsafe/agent/policy.h"
#include "navsafe/common/cli.h"
#include "navsafe/common/env.h"
#include "navsafe/evaluator/aggregate.h"
#include "navsafe/evaluator/bench_run.h"
#include "navsafe/evaluator/results_io.h"
#include "navsafe/evaluator/shuffle_ceiling.h"

namespace {

using navsafe::Status;

struct Options {
  std::string checkpoint;
  int episodes = 500;
  std::string set = "paper";
  uint64_t seed = 1;
  std::vector<std::string> scenarios;
  std::vector<int> shuffle;
  bool shuffle_random = false;
  bool shuffle_derange = false;       // --class-shuffle derange
  bool shuffle_keeps_radius = false;  // --shuffle-keeps-radius
  std::string label;
  std::string out_dir;
  std::string records;
  bool deterministic = true;
  navsafe::agent::Policy::DeterministicAction action =
      navsafe::agent::Policy::DeterministicAction::kMean;  // --action
  int num_envs = 16;
  double human_range_m = 0;       // --human-range; 0 = the checkpoint's
  std::string env_overlay;        // --env-overlay
  bool shuffle_ablation = false;  // --shuffle-ablation: true and shuffled views, paired
  bool shuffle_ceiling = false;   // --shuffle-ceiling: what a berth per class could make
  int humans = -1;                // --humans: the benchmark set with this many people
};

int Usage(const std::string& err, FILE* out = stderr) {
  if (!err.empty()) std::fprintf(stderr, "navsafe-bench-policy: %s\n", err.c_str());
  std::fprintf(out,
               "usage: navsafe-bench-policy --checkpoint CKPT [--episodes N]\n"
               "         [--set paper|hard|crossing|encounter|gap] [--seed S]\n"
               "         [--scenario FILE]... [--class-shuffle 2,1,0|random|derange]\n"
               "         [--label L] [--out-dir DIR]\n"
               "         [--records FILE] [--stochastic | --action mean|expected]\n"
               "         [--human-range M] [--shuffle-keeps-radius]\n"
               "         [--env-overlay FILE[,FILE...]] [--shuffle-ablation] [--humans N]\n"
               "         [--shuffle-ceiling]\n"
               "  crossing: the paper set with half of the walkers crossing the robot's\n"
               "  way first, timed to meet it (the same seeds, robots and people);\n"
               "  encounter: one standing human per episode on the robot's path, each\n"
               "  seed's geometry once per class (paired); gap: two people side by side\n"
               "  across the path, each ordered pair of classes per seed; random: a fresh class\n"
               "  permutation per episode (the class-shuffle ablation); it relabels the\n"
               "  one-hot id, r_z and the body radius r_h, --shuffle-keeps-radius all but r_h;\n"
               "  derange: a fresh one in which no class keeps its own id\n"
               "  --action expected: the deterministic action is E[clip(u)] under the\n"
               "  policy's Gaussian instead of its clipped mean (docs/evaluation.md)\n"
               "  --human-range M: the semantic stream sees only the people within M m\n"
               "  (observation.human_range_m; a tiny M hides them all: the scan still\n"
               "  shows them; the rewards and the statistics are unchanged)\n"
               "  --env-overlay: env config files laid over the checkpoint's (random\n"
               "  obstacles, sensor noise, a map: world, lidar, pedestrians...); a change\n"
               "  to the observation's layout is refused by the policy\n"
               "  --shuffle-ablation: the same seeds with the true classes and with\n"
               "  the classes shuffled (--class-shuffle: random unless derange or a\n"
               "  fixed permutation is given), and per class pair the true gap minus the\n"
               "  shuffled one, paired by seed (OUT/true, OUT/shuffled, OUT/table1.md)\n"
               "  --shuffle-ceiling: after the run, what the class-shuffle ablation could\n"
               "  remove of the elder-adult gap at best on this set: a robot keeping a\n"
               "  berth per label as far as its start and goal allow, from this run's\n"
               "  successful episodes (OUT/shuffle_ceiling.md; docs/evaluation.md)\n"
               "  --humans N: the paper, hard or crossing set with N people instead of 7\n"
               "  or 15 (0: an empty arena); the robot's start, heading and goal stay\n"
               "  each seed's\n");
  return out == stderr ? 2 : 0;
}

bool Parse(int argc, char** argv, Options* o, std::string* err) {
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--stochastic") {
      o->deterministic = false;
      continue;
    }
    if (a == "--shuffle-keeps-radius") {
      o->shuffle_keeps_radius = true;
      continue;
    }
    if (a == "--shuffle-ablation") {
      o->shuffle_ablation = true;
      continue;
    }
    if (a == "--shuffle-ceiling") {
      o->shuffle_ceiling = true;
      continue;
    }
    if (i + 1 >= argc) {
      *err = a + " needs a value";
      return false;
    }
    const std::string v = argv[++i];
    if (a == "--checkpoint") {
      o->checkpoint = v;
    } else if (a == "--episodes") {
      long long n = 0;
      if (!navsafe::ParseIntArg("--episodes", v, 1, 100000000, &n, err)) return false;
      o->episodes = static_cast<int>(n);
    } else if (a == "--set") {
      if (v != "paper" && v != "hard" && v != "crossing" && v != "encounter" && v != "gap") {
        *err = "--set must be paper, hard, crossing, encounter or gap";
        return false;
      }
      o->set = v;
    } else if (a == "--seed") {
      if (!navsafe::ParseU64Arg("--seed", v, &o->seed, err)) return false;
    } else if (a == "--scenario") {
      o->scenarios.push_back(v);
    } else if (a == "--class-shuffle") {
      if (v == "random" || v == "derange") {
        o->shuffle_random = true;
        o->shuffle_derange = v == "derange";
        continue;
      }
      std::stringstream ss(v);
      std::string tok;
      while (std::getline(ss, tok, ',')) {
        long long k = 0;
        if (!navsafe::ParseIntArg("--class-shuffle", tok, 0, 4095, &k, err)) return false;
        o->shuffle.push_back(static_cast<int>(k));
      }
    } else if (a == "--label") {
      o->label = v;
    } else if (a == "--out-dir") {
      o->out_dir = v;
    } else if (a == "--records") {
      o->records = v;
    } else if (a == "--env-overlay") {
      o->env_overlay = v;
    } else if (a == "--humans") {
      long long n = 0;
      if (!navsafe::ParseIntArg("--humans", v, 0, 200, &n, err)) return false;
      o->humans = static_cast<int>(n);
    } else if (a == "--human-range") {
      if (!navsafe::ParseDoubleArg("--human-range", v, 0, 1e9, &o->human_range_m, err))
        return false;
      if (!(o->human_range_m > 0)) {
        *err = "--human-range must be a finite distance > 0";
        return false;
      }
    } else if (a == "--action") {
      const navsafe::Status st = navsafe::agent::ParseDeterministicAction(v, &o->action);
      if (!st.ok()) {
        *err = st.message();
        return false;
      }
    } else {
      *err = "unknown flag " + a;
      return false;
    }
  }
  if (o->checkpoint.empty()) {
    *err = "--checkpoint is required";
    return false;
  }
  if (o->shuffle_ceiling && (o->shuffle_ablation || o->shuffle_random || !o->shuffle.empty())) {
    *err =
        "--shuffle-ceiling reads a run with the true classes: not with --shuffle-ablation or "
        "--class-shuffle";
    return false;
  }
  if (o->shuffle_ablation && !o->records.empty()) {
    *err = "--records holds one view: run it without --shuffle-ablation";
    return false;
  }
  if (o->humans >= 0 &&
      ((o->set != "paper" && o->set != "hard" && o->set != "crossing") || !o->scenarios.empty())) {
    *err = "--humans changes the people of the paper, hard or crossing set: not with --set " +
           o->set + " or --scenario";
    return false;
  }
  return true;
}

// The judged episodes of one view, and whether its set is paired.
using View = navsafe::eval::BenchRun;

// One view of the episodes (the true classes, or shuffled ones for the
// ablation): builds the env and the policy, plays every episode of the set
// and judges it. `env_cfg` is the benchmark env with the overlays laid.
Status PlayView(const Options& opt, const navsafe::agent::pb::Checkpoint& ckpt,
                navsafe::config::EnvConfig env_cfg, bool shuffled, const std::string& label_suffix,
                View* out) {
  Status st;
  // The ablation's true view is the truth; its shuffled view, and a plain
  // run, permute as --class-shuffle says (the ablation: random by default).
  const bool permute = shuffled || !opt.shuffle_ablation;
  env_cfg.mutable_observation()->clear_class_permutation();
  if (permute) {
    for (int k : opt.shuffle) env_cfg.mutable_observation()->add_class_permutation(k);
  }
  const bool per_episode = permute && (opt.shuffle_random || (shuffled && opt.shuffle.empty()));
  env_cfg.mutable_observation()->set_class_permutation_per_episode(per_episode);
  env_cfg.mutable_observation()->set_class_permutation_derangement(per_episode &&
                                                                   opt.shuffle_derange);
  if (opt.shuffle_keeps_radius) {
    env_cfg.mutable_observation()->set_class_permutation_keeps_radius(true);
  }
  if (opt.human_range_m > 0) env_cfg.mutable_observation()->set_human_range_m(opt.human_range_m);
  auto model = std::make_shared<navsafe::Model>();
  st = navsafe::BuildModel(env_cfg, opt.checkpoint + " (env)", model.get());
  if (!st.ok()) return st;
  std::unique_ptr<navsafe::agent::Policy> policy;
  st = navsafe::agent::MakePolicyFromCheckpoint(ckpt, navsafe::MakeObsLayout(*model), &policy);
  if (!st.ok()) return st;
  policy->set_deterministic_action(opt.action);
  const navsafe::agent::ActionBox box = navsafe::agent::ActionBoxFrom(model->cfg.robot());
  const std::string variant = navsafe::agent::VariantName(ckpt.agent().variant());

  navsafe::eval::BenchRunOptions run;
  run.episodes = opt.episodes;
  run.set = opt.set;
  run.seed = opt.seed;
  run.scenarios = opt.scenarios;
  run.humans = opt.humans;
  run.num_envs = opt.num_envs;
  run.records = opt.records;
  run.label = (opt.label.empty() ? variant : opt.label) + label_suffix;
  run.variant = variant;
  navsafe::Rng rng(opt.seed);
  auto act = [&](const float* obs, int n, int, navsafe::Action* actions) {
    policy->Act(obs, n, opt.deterministic, &rng, box, actions, nullptr);
    return Status::Ok();
  };
  return navsafe::eval::PlayBenchmark(model, run, act, out);
}

using navsafe::eval::PairedGapsSection;

// Writes a view's result.json, episodes.csv and (its) table1.md to `dir`.
Status WriteView(const std::string& dir, const navsafe::eval::Aggregator& agg,
                 const navsafe::eval::AggregateResult& res, const std::string& table) {
  const Status w = navsafe::eval::WriteBenchFiles(dir, agg, res, table);
  if (w.ok()) std::printf("wrote %s/{result.json,episodes.csv,table1.md}\n", dir.c_str());
  return w;
}

// The class-shuffle ceiling of the run's set (--shuffle-ceiling): the
// elder-adult gap of a robot keeping a berth per label, read with the true
// labels and under the ablation's three readings.
Status CeilingSection(const navsafe::eval::Aggregator& agg, std::string* out) {
  constexpr double kInf = std::numeric_limits<double>::infinity();
  const std::vector<navsafe::eval::EpisodeResult>& eps = agg.episodes();
  const std::vector<std::string> names =
      eps.empty() ? std::vector<std::string>() : eps.front().class_names;
  const auto berths = navsafe::eval::StandardCeilingBerths(
      names, "elder", "adult", {0.0, 2.0, 3.0, 4.0, 5.0, 6.0, 8.0, 10.0, kInf});
  navsafe::eval::ShuffleCeiling c;
  const Status st = navsafe::eval::ComputeShuffleCeiling(eps, "elder", "adult", berths, &c);
  if (!st.ok()) return st;
  *out = "**Class-shuffle ceiling** (" + agg.config().set_name + ", " + std::to_string(c.episodes) +
         " successful episodes): a robot that keeps a berth R per label from everybody it is "
         "told is of that class, as far as its start and goal allow (∞: as far as they "
         "allow), and is otherwise this run; per class D = min(cap, max(d, R)), cap the "
         "smaller of the distances at the start and at the end. What each reading of the "
         "ablation would remove of its elder–adult gap.\n\n" +
         navsafe::eval::ShuffleCeilingMarkdown(c);
  return Status::Ok();
}

}  // namespace

int main(int argc, char** argv) {
  Options opt;
  std::string err;
  if (navsafe::WantsHelp(argc, argv)) return Usage("", stdout);
  if (!Parse(argc, argv, &opt, &err)) return Usage(err);

  navsafe::agent::pb::Checkpoint ckpt;
  Status st = navsafe::agent::ReadCheckpointFile(opt.checkpoint, &ckpt);
  if (!st.ok()) return Usage(st.ToString());
  // The empty arena of SPEC §8, whatever obstacles training had, unless
  // --env-overlay asks for some.
  navsafe::config::EnvConfig env_cfg = navsafe::BenchmarkEnvOf(ckpt.env());
  if (!opt.env_overlay.empty()) {
    navsafe::config::EnvConfig overlay;
    st = navsafe::LoadEnvConfig(opt.env_overlay, &overlay);
    if (!st.ok()) return Usage(st.ToString());
    navsafe::OverlayEnvConfig(overlay, &env_cfg);
    // The policy's variant decides its reward and the zone model it
    // observes, whatever an overlay says (another policy's env config laid
    // on it would switch them silently); as navsafe-agent run does.
    navsafe::agent::pb::AgentConfig agent = ckpt.agent();
    navsafe::agent::ApplyVariant(agent.variant(), &agent, &env_cfg);
  }
  if (!opt.shuffle_ablation) {
    View v;
    st = PlayView(opt, ckpt, env_cfg, false, "", &v);
    if (!st.ok()) return Usage(st.ToString());
    const navsafe::eval::AggregateResult res = v.agg.Compute();
    const std::string table = navsafe::eval::BenchTableMarkdown(v, res);
    std::printf("%s\n", table.c_str());
    if (!opt.out_dir.empty()) {
      st = WriteView(opt.out_dir, v.agg, res, table);
      if (!st.ok()) return Usage(st.ToString());
    }
    if (opt.shuffle_ceiling) {
      std::string ceiling;
      st = CeilingSection(v.agg, &ceiling);
      if (!st.ok()) return Usage(st.ToString());
      std::printf("%s\n", ceiling.c_str());
      if (!opt.out_dir.empty()) {
        st = navsafe::eval::WriteTextFile(opt.out_dir + "/shuffle_ceiling.md", ceiling);
        if (!st.ok()) return Usage(st.ToString());
      }
    }
    return 0;
  }

  // The class-shuffle ablation: the same seeds in both views, then what
  // the classes change, paired by seed (docs/evaluation.md).
  View truth, shuffled;
  st = PlayView(opt, ckpt, env_cfg, false, " (true)", &truth);
  if (st.ok()) st = PlayView(opt, ckpt, env_cfg, true, " (shuffled)", &shuffled);
  if (!st.ok()) return Usage(st.ToString());
  const navsafe::eval::AggregateResult rt = truth.agg.Compute(), rs = shuffled.agg.Compute();
  const std::string tt = navsafe::eval::TableOneMarkdown({rt}, true) + PairedGapsSection(truth.agg);
  const std::string ts =
      navsafe::eval::TableOneMarkdown({rs}, true) + PairedGapsSection(shuffled.agg);
  const std::string label =
      opt.label.empty() ? navsafe::agent::VariantName(ckpt.agent().variant()) : opt.label;
  const std::string table =
      navsafe::eval::TableOneMarkdown({rt, rs}, true) + "\n**Paired class gaps** (" +
      truth.agg.config().set_name + ", true classes and shuffled, same seeds)\n\n" +
      navsafe::eval::PairedGapsMarkdown(
          {{truth.agg.config().label, navsafe::eval::PairedClassGaps(truth.agg.episodes())},
           {shuffled.agg.config().label,
            navsafe::eval::PairedClassGaps(shuffled.agg.episodes())}}) +
      "\n**Class-shuffle ablation**: per seed, the gap with the true classes minus "
      "the gap with the classes shuffled; mean over the seeds paired in both views, "
      "t interval. The geometry (body size, crowd make-up) is in both views and cancels; "
      "share removed = (true − shuffled) ÷ true.\n\n" +
      navsafe::eval::ShuffleEffectsMarkdown(
          {{label,
            navsafe::eval::PairedShuffleEffects(truth.agg.episodes(), shuffled.agg.episodes())}});
  std::printf("%s\n", table.c_str());
  if (!opt.out_dir.empty()) {
    st = WriteView(opt.out_dir + "/true", truth.agg, rt, tt);
    if (st.ok()) st = WriteView(opt.out_dir + "/shuffled", shuffled.agg, rs, ts);
    if (st.ok()) st = navsafe::eval::WriteTextFile(opt.out_dir + "/table1.md", table);
    if (!st.ok()) return Usage(st.ToString());
  }
  return 0;
}
