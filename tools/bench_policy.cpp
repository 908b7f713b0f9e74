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
#include "navsafe/common/record.h"
#include "navsafe/common/scenario.h"
#include "navsafe/evaluator/aggregate.h"
#include "navsafe/evaluator/env_adapter.h"
#include "navsafe/evaluator/episode.h"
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
struct View {
  navsafe::eval::Aggregator agg;
  bool encounter = false;  // a paired set (encounter or gap)
};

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

  // The episodes: scenario files once each, else the benchmark set.
  std::shared_ptr<const navsafe::StaticWorld> world;
  st = navsafe::BuildConfigWorld(*model, &world);
  if (!st.ok()) return st;
  std::vector<std::shared_ptr<const navsafe::Scenario>> files;
  for (const auto& f : opt.scenarios) {
    auto sc = std::make_shared<navsafe::Scenario>();
    st = navsafe::LoadScenarioFile(*model, f, sc.get());
    if (!st.ok()) return st;
    files.push_back(sc);
  }
  const int total = files.empty() ? opt.episodes : static_cast<int>(files.size());
  // paper, hard or crossing (the encounter and gap sets do not use it).
  navsafe::BenchmarkSet set = navsafe::PaperBenchmarkSet();
  navsafe::BenchmarkSetByName(opt.set, &set);
  if (opt.humans >= 0) set.num_humans = opt.humans;

  navsafe::eval::AggregateConfig acfg;
  acfg.label = (opt.label.empty() ? variant : opt.label) + label_suffix;
  acfg.variant = variant;
  acfg.profile = model->cfg.profile();
  acfg.set_name = !files.empty()           ? "scenarios"
                  : opt.set == "encounter" ? "encounter"
                  : opt.set == "gap"       ? "encounter-gap"
                                           : navsafe::BenchmarkSetLabel(set);
  const int num_classes = static_cast<int>(model->classes.size());
  // The gap set's groups: every ordered pair of distinct classes.
  std::vector<std::vector<int>> groups;
  if (opt.set == "gap") {
    for (int a = 0; a < num_classes; ++a) {
      for (int b = 0; b < num_classes; ++b) {
        if (a != b) groups.push_back({a, b});
      }
    }
  } else {
    for (int a = 0; a < num_classes; ++a) groups.push_back({a});
  }
  const bool encounter = files.empty() && (opt.set == "encounter" || opt.set == "gap");
  out->agg = navsafe::eval::Aggregator(acfg);
  navsafe::eval::Aggregator& agg = out->agg;
  navsafe::RecordWriter rec;
  if (!opt.records.empty()) {
    st = rec.Open(opt.records);
    if (!st.ok()) return st;
  }

  // A record stream holds one episode after the other: record with one env.
  const int n = opt.records.empty() ? std::min(opt.num_envs, total) : 1;
  std::vector<std::unique_ptr<navsafe::Env>> envs;
  std::vector<navsafe::eval::EpisodeAccumulator> accs(n);
  std::vector<int> episode_of(n, -1);
  int next = 0, done = 0;
  navsafe::eval::WorldSample sample;
  auto start_next = [&](int i) -> Status {
    if (next >= total) {
      episode_of[i] = -1;
      return Status::Ok();
    }
    const int k = next++;
    std::shared_ptr<const navsafe::Scenario> sc;
    // Encounter episodes come in groups of one per class sharing a seed.
    const uint64_t index = encounter ? uint64_t(k) / groups.size() : uint64_t(k);
    const uint64_t seed = navsafe::EpisodeSeed(navsafe::SeedStream::kEvaluation, opt.seed, index);
    if (!files.empty()) {
      sc = files[k];
    } else if (encounter) {
      auto gen = std::make_shared<navsafe::Scenario>();
      NAVSAFE_RETURN_IF_ERROR(navsafe::GenerateEncounterScenario(
          *model, world, groups[size_t(k) % groups.size()], seed, gen.get()));
      sc = gen;
    } else {
      auto gen = std::make_shared<navsafe::Scenario>();
      NAVSAFE_RETURN_IF_ERROR(
          navsafe::GenerateBenchmarkScenario(*model, world, set, seed, gen.get()));
      sc = gen;
    }
    NAVSAFE_RETURN_IF_ERROR(envs[i]->Reset(sc, seed, k));
    episode_of[i] = k;
    NAVSAFE_RETURN_IF_ERROR(
        accs[i].Start({"inprocess", static_cast<uint32_t>(i), static_cast<uint64_t>(k)},
                      navsafe::eval::InfoFromEnv(*envs[i])));
    navsafe::eval::SampleFromEnv(*envs[i], nullptr, false, &sample);
    accs[i].Add(sample);
    if (!opt.records.empty()) return rec.BeginEpisode(*envs[i]);
    return Status::Ok();
  };
  for (int i = 0; i < n; ++i) {
    envs.push_back(std::make_unique<navsafe::Env>(model));
    envs.back()->SetEvaluationMode(true);
    st = start_next(i);
    if (!st.ok()) return st;
  }
  const int dim = envs[0]->layout().size;
  std::vector<float> obs(size_t(n) * dim);
  std::vector<navsafe::Action> actions(n);
  navsafe::Rng rng(opt.seed);
  std::vector<int> active;
  while (done < total) {
    active.clear();
    for (int i = 0; i < n; ++i) {
      if (episode_of[i] < 0) continue;
      std::copy(envs[i]->observation(), envs[i]->observation() + dim,
                obs.data() + size_t(active.size()) * dim);
      active.push_back(i);
    }
    policy->Act(obs.data(), static_cast<int>(active.size()), opt.deterministic, &rng, box,
                actions.data(), nullptr);
    for (size_t j = 0; j < active.size(); ++j) {
      const int i = active[j];
      const navsafe::StepInfo info = envs[i]->Step(actions[j]);
      navsafe::eval::SampleFromEnv(*envs[i], &info, false, &sample);
      accs[i].Add(sample);
      if (!opt.records.empty()) NAVSAFE_RETURN_IF_ERROR(rec.AddStep(*envs[i], info));
      if (!info.done) continue;
      navsafe::eval::EpisodeEnd end;
      end.outcome = info.outcome;
      end.steps = envs[i]->state().step;
      agg.Add(accs[i].End(end));
      if (!opt.records.empty()) {
        NAVSAFE_RETURN_IF_ERROR(
            rec.EndEpisode(info.outcome, envs[i]->state().step, envs[i]->state().path_length_m));
      }
      ++done;
      st = start_next(i);
      if (!st.ok()) return st;
    }
  }
  if (!opt.records.empty()) NAVSAFE_RETURN_IF_ERROR(rec.Close());

  out->encounter = encounter;
  return Status::Ok();
}

// The paired-gap section of a table (encounter and gap sets).
std::string PairedGapsSection(const navsafe::eval::Aggregator& agg) {
  return "\n**Paired class gaps** (" + agg.config().set_name +
         "): per seed, the difference of the classes' minimum distances over "
         "the same geometry; mean over seeds with the t interval.\n\n" +
         navsafe::eval::PairedGapsMarkdown(
             {{agg.config().label, navsafe::eval::PairedClassGaps(agg.episodes())}});
}

// Writes a view's result.json, episodes.csv and (its) table1.md to `dir`.
Status WriteView(const std::string& dir, const navsafe::eval::Aggregator& agg,
                 const navsafe::eval::AggregateResult& res, const std::string& table) {
  if (std::system(("mkdir -p '" + dir + "'").c_str()) != 0) {
    return Status::IoError("cannot create " + dir);
  }
  Status w = navsafe::eval::WriteTextFile(dir + "/result.json", navsafe::eval::AggregateJson(res));
  if (w.ok()) {
    w = navsafe::eval::WriteTextFile(dir + "/episodes.csv",
                                     navsafe::eval::EpisodesCsv(agg.episodes()));
  }
  if (w.ok()) w = navsafe::eval::WriteTextFile(dir + "/table1.md", table);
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
    std::string table = navsafe::eval::TableOneMarkdown({res}, true);
    // The semantic-margin statistic: class gaps paired by geometry.
    if (v.encounter) table += PairedGapsSection(v.agg);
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
