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
//       [--set paper|hard|crossing|dense|circle|flows|standing|corridor|clutter|fast|crowd|
//              encounter|gap|trio] [--seed 1] [--scenario FILE]...
//       [--planner policy|straight --env PROFILE] [--floor auto|on|off]
//       [--class-shuffle 2,1,0|random|derange] [--shuffle-keeps-radius] [--human-range M]
//       [--env-overlay FILE[,FILE...]]
//       [--label NAME] [--out-dir DIR] [--records FILE[.mcap]]
//       [--record-format auto|navrec|mcap]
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
#include "navsafe/common/cli_app.h"
#include "navsafe/common/env.h"
#include "navsafe/common/progress.h"
#include "navsafe/common/record.h"
#include "navsafe/common/scenario.h"
#include "navsafe/evaluator/aggregate.h"
#include "navsafe/evaluator/bench_run.h"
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
  navsafe::RecordFormat records_format = navsafe::RecordFormat::kAuto;
  bool deterministic = true;
  navsafe::agent::Policy::DeterministicAction action =
      navsafe::agent::Policy::DeterministicAction::kMean;  // --action
  int num_envs = 16;
  double human_range_m = 0;       // --human-range; 0 = the checkpoint's
  std::string env_overlay;        // --env-overlay
  bool shuffle_ablation = false;  // --shuffle-ablation: true and shuffled views, paired
  bool shuffle_ceiling = false;   // --shuffle-ceiling: what a berth per class could make
  int humans = -1;                // --humans: the benchmark set with this many people
  bool straight = false;          // --planner straight: the straight-to-goal planner
  std::string env_profile;        // --env: its env config (profile and overlays)
  std::string floor = "auto";     // --floor: the straight-to-goal floor beside the result
  std::string baseline;           // --baseline: a class-blind policy on the same seeds
};

// The command line into `o`; -1 to go on, else the exit code (2: a bad
// command line).
int Parse(int argc, char** argv, Options* o) {
  namespace cli = navsafe::cli;
  CLI::App app(
      "The results benchmark of a trained policy, in process: the benchmark set (or scenario "
      "files) from the evaluation seed stream, judged with the evaluator's metrics (Table I); "
      "writes result.json, episodes.csv and table1.md. Progress (rate, ETA) goes to stderr.",
      "navsafe-bench-policy");
  cli::Configure(&app);
  cli::AddString(&app, "--checkpoint", &o->checkpoint,
                 "The policy (required unless --planner straight)", "CKPT");
  cli::AddInt(&app, "--episodes", &o->episodes, 1, 100000000, "Episodes of the set");
  cli::AddParsedAs(
      &app, "--set",
      [o](const std::string& flag, const std::string& v) {
        navsafe::BenchmarkSet named;
        if (!navsafe::BenchmarkSetByName(v, &named) && v != "encounter" && v != "gap" &&
            v != "trio") {
          return flag + " must be one of " + navsafe::BenchmarkSetNames() +
                 "|encounter|gap|trio, not '" + v + "'";
        }
        o->set = v;
        return std::string();
      },
      "crossing: the paper set with half of the walkers crossing the robot's way first, timed "
      "to meet it (the same seeds, robots and people); encounter: one standing human per "
      "episode on the robot's path, each seed's geometry once per class (paired); gap: two "
      "people side by side across the path, each ordered pair of classes per seed; dense, "
      "circle ... crowd: the paper's density and the crowd suite (docs/scenarios.md); trio: an "
      "adult, a child and an elder standing around the path, the labels rotated over their "
      "spots (paired)",
      "SET")
      ->default_str("paper");
  cli::AddU64(&app, "--seed", &o->seed, "Base seed of the evaluation stream");
  cli::AddRepeated(&app, "--scenario", &o->scenarios,
                   "A scenario file played once (repeatable); replaces the set", "FILE");
  cli::AddParsed(
      &app, "--class-shuffle",
      [o](const std::string& v) {
        if (v == "random" || v == "derange") {
          o->shuffle_random = true;
          o->shuffle_derange = v == "derange";
          return std::string();
        }
        std::stringstream ss(v);
        std::string tok, err;
        o->shuffle.clear();
        while (std::getline(ss, tok, ',')) {
          long long k = 0;
          if (!navsafe::ParseIntArg("--class-shuffle", tok, 0, 4095, &k, &err)) return err;
          o->shuffle.push_back(static_cast<int>(k));
        }
        return std::string();
      },
      "A fixed class permutation; random: a fresh one per episode (the class-shuffle "
      "ablation: it relabels the one-hot id, r_z and the body radius r_h); derange: a fresh "
      "one in which no class keeps its own id",
      "2,1,0|random|derange");
  cli::AddFlag(&app, "--shuffle-keeps-radius", &o->shuffle_keeps_radius,
               "The shuffle relabels all but the body radius r_h");
  cli::AddString(&app, "--label", &o->label, "Row label (default: the variant)", "L");
  cli::AddString(&app, "--out-dir", &o->out_dir, "Write result.json, episodes.csv, table1.md here",
                 "DIR");
  cli::AddString(&app, "--records", &o->records,
                 "Record the episodes to this file (.mcap: MCAP for Foxglove)", "FILE");
  cli::AddParsed(
      &app, "--record-format",
      [o](const std::string& v) {
        const navsafe::Status st = navsafe::ParseRecordFormat(v, &o->records_format);
        return st.ok() ? std::string() : st.message();
      },
      "Record format: auto (by the file name), navrec or mcap", "FORMAT");
  bool stochastic = false;
  cli::AddFlag(&app, "--stochastic", &stochastic, "Sample the actions");
  cli::AddParsed(
      &app, "--action",
      [o](const std::string& v) {
        const navsafe::Status st = navsafe::agent::ParseDeterministicAction(v, &o->action);
        return st.ok() ? std::string() : st.message();
      },
      "expected: the deterministic action is E[clip(u)] under the policy's Gaussian instead of "
      "its clipped mean (docs/evaluation.md)",
      "mean|expected");
  cli::AddParsed(
      &app, "--human-range",
      [o](const std::string& v) {
        std::string err;
        if (!navsafe::ParseDoubleArg("--human-range", v, 0, 1e9, &o->human_range_m, &err))
          return err;
        if (!(o->human_range_m > 0))
          return std::string("--human-range must be a finite distance > 0");
        return std::string();
      },
      "The semantic stream sees only the people within M m (observation.human_range_m; the scan "
      "still shows them; the rewards and the statistics are unchanged)",
      "M");
  cli::AddString(&app, "--env-overlay", &o->env_overlay,
                 "Env config files laid over the checkpoint's (random obstacles, sensor noise, a "
                 "map...); a change to the observation's layout is refused by the policy",
                 "FILE[,FILE...]");
  cli::AddFlag(&app, "--shuffle-ablation", &o->shuffle_ablation,
               "The same seeds with the true classes and with the classes shuffled, and per "
               "class pair the true gap minus the shuffled one, paired by seed (OUT/true, "
               "OUT/shuffled, OUT/table1.md)");
  cli::AddFlag(&app, "--shuffle-ceiling", &o->shuffle_ceiling,
               "After the run, what the class-shuffle ablation could remove of the elder-adult "
               "gap at best on this set (OUT/shuffle_ceiling.md; docs/evaluation.md)");
  cli::AddInt(&app, "--humans", &o->humans, 0, 200,
              "The paper, hard or crossing set with N people instead of 7 or 15 (0: an empty "
              "arena); the robot's start, heading and goal stay each seed's")
      ->default_str("");
  cli::AddParsed(
      &app, "--planner",
      [o](const std::string& v) {
        if (v != "straight" && v != "policy") {
          return std::string("--planner must be policy (the checkpoint's) or straight, not '") + v +
                 "'";
        }
        o->straight = v == "straight";
        return std::string();
      },
      "straight: the straight-to-goal planner (no checkpoint) on the env of --env",
      "policy|straight");
  cli::AddString(&app, "--env", &o->env_profile,
                 "The env config of --planner straight (a profile and overlays)",
                 "PROFILE[,OVERLAY...]");
  cli::AddParsed(
      &app, "--floor",
      [o](const std::string& v) {
        if (v != "on" && v != "off" && v != "auto") {
          return std::string("--floor must be auto, on or off, not '") + v + "'";
        }
        o->floor = v;
        return std::string();
      },
      "The straight-to-goal planner's result on the same seeds beside the policy's (OUT/floor): "
      "auto = on the dense set and the crowd suite",
      "auto|on|off");
  cli::AddString(&app, "--baseline", &o->baseline,
                 "A class-blind policy (raw) played on the same seeds with the true classes "
                 "(OUT/baseline): per class pair the excess G - G_baseline of the planner's gap, "
                 "and with --shuffle-ablation the share of it the shuffle removes (SPEC §9's "
                 "semantics criterion; docs/evaluation.md)",
                 "CKPT");
  if (const int rc = cli::Parse(&app, argc, argv); rc >= 0) return rc;
  o->deterministic = !stochastic;
  std::string err;
  if (o->shuffle_ceiling && (o->shuffle_ablation || o->shuffle_random || !o->shuffle.empty())) {
    err =
        "--shuffle-ceiling reads a run with the true classes: not with --shuffle-ablation or "
        "--class-shuffle";
  } else if (o->shuffle_ablation && !o->records.empty()) {
    err = "--records holds one view: run it without --shuffle-ablation";
  } else if (o->humans >= 0 && ((o->set != "paper" && o->set != "hard" && o->set != "crossing" &&
                                 o->set != "dense" && o->set != "circle") ||
                                !o->scenarios.empty())) {
    err =
        "--humans changes the people of the paper, hard, crossing, dense or circle set: not "
        "with --set " +
        o->set + " or --scenario";
  } else if (o->checkpoint.empty() != o->straight) {
    err = o->straight ? "--planner straight runs without --checkpoint"
                      : "--checkpoint is required (or --planner straight with --env PROFILE)";
  } else if (o->straight && o->env_profile.empty()) {
    err =
        "--planner straight needs --env PROFILE[,OVERLAY...] (e.g. configs/profiles/table1.pbtxt)";
  } else if (!o->env_profile.empty() && !o->straight) {
    err = "--env goes with --planner straight (a checkpoint carries its own env)";
  } else if (o->straight && (o->shuffle_ablation || o->shuffle_ceiling || !o->shuffle.empty() ||
                             o->shuffle_random)) {
    err = "--planner straight is blind to classes: no class-shuffle options";
  } else if (!o->baseline.empty() && (o->straight || !o->records.empty())) {
    err = o->straight ? "--baseline compares a policy with another: not with --planner straight"
                      : "--records holds one view: run it without --baseline";
  }
  return err.empty() ? -1 : cli::UsageError(&app, err);
}

// A run that cannot go on: the error (no usage: the command line was
// fine), exit code 2 as before.
int Fail(const Status& st) {
  std::fprintf(stderr, "navsafe-bench-policy: %s\n", st.ToString().c_str());
  return 2;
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
  st = navsafe::BuildModel(env_cfg, (opt.straight ? opt.env_profile : opt.checkpoint) + " (env)",
                           model.get());
  if (!st.ok()) return st;
  std::unique_ptr<navsafe::agent::Policy> policy;
  if (!opt.straight) {
    st = navsafe::agent::MakePolicyFromCheckpoint(ckpt, navsafe::MakeObsLayout(*model), &policy);
    if (!st.ok()) return st;
    policy->set_deterministic_action(opt.action);
  }
  const navsafe::agent::ActionBox box = navsafe::agent::ActionBoxFrom(model->cfg.robot());
  const std::string variant =
      opt.straight ? "straight" : navsafe::agent::VariantName(ckpt.agent().variant());

  navsafe::eval::BenchRunOptions run;
  run.episodes = opt.episodes;
  run.set = opt.set;
  run.seed = opt.seed;
  run.scenarios = opt.scenarios;
  run.humans = opt.humans;
  run.num_envs = opt.num_envs;
  run.records = opt.records;
  run.records_format = opt.records_format;
  run.label = (opt.label.empty() ? variant : opt.label) + label_suffix;
  run.variant = opt.straight ? "raw" : variant;
  run.straight_to_goal = opt.straight;
  run.progress_prefix = "navsafe-bench-policy: " + run.label + ": ";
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

// The class-blind baseline of --baseline on the same seeds, true classes,
// written to OUT/baseline; its episodes in `out`.
Status PlayBaseline(const Options& opt, View* out) {
  navsafe::agent::pb::Checkpoint base;
  Status st = navsafe::agent::ReadCheckpointFile(opt.baseline, &base);
  if (!st.ok()) return st;
  navsafe::config::EnvConfig env_cfg = navsafe::BenchmarkEnvOf(base.env());
  if (!opt.env_overlay.empty()) {
    navsafe::config::EnvConfig overlay;
    st = navsafe::LoadEnvConfig(opt.env_overlay, &overlay);
    if (!st.ok()) return st;
    navsafe::OverlayEnvConfig(overlay, &env_cfg);
    navsafe::agent::pb::AgentConfig agent = base.agent();
    navsafe::agent::ApplyVariant(agent.variant(), &agent, &env_cfg);
  }
  Options bo = opt;
  bo.checkpoint = opt.baseline;
  bo.shuffle.clear();
  bo.shuffle_random = bo.shuffle_derange = bo.shuffle_ablation = false;
  bo.label = std::string("baseline ") + navsafe::agent::VariantName(base.agent().variant());
  st = PlayView(bo, base, env_cfg, false, "", out);
  if (!st.ok()) return st;
  if (!opt.out_dir.empty()) {
    const navsafe::eval::AggregateResult r = out->agg.Compute();
    st = WriteView(opt.out_dir + "/baseline", out->agg, r,
                   navsafe::eval::BenchTableMarkdown(*out, r));
  }
  return st;
}

// The --baseline section of table1.md.
std::string ExcessSection(const std::string& label, const View& truth, const View* shuffled,
                          const View& baseline) {
  static const std::vector<navsafe::eval::EpisodeResult> kNone;
  return "\n**Semantic excess over the baseline** (" + truth.agg.config().set_name + ", " +
         baseline.agg.config().label +
         ", same seeds): per seed the planner's gap G = d_a − d_b minus the baseline's; "
         "paired over the seeds holding both classes in every view, t interval. The last "
         "column is the share of the excess a class shuffle removes (SPEC §9: ≥ 0.75).\n\n" +
         navsafe::eval::SemanticExcessMarkdown(
             {{label, navsafe::eval::PairedSemanticExcess(
                          truth.agg.episodes(), shuffled ? shuffled->agg.episodes() : kNone,
                          baseline.agg.episodes())}});
}

}  // namespace

int main(int argc, char** argv) {
  Options opt;
  if (const int rc = Parse(argc, argv, &opt); rc >= 0) return rc;

  navsafe::agent::pb::Checkpoint ckpt;
  Status st = opt.straight ? navsafe::LoadEnvConfig(opt.env_profile, ckpt.mutable_env())
                           : navsafe::agent::ReadCheckpointFile(opt.checkpoint, &ckpt);
  if (!st.ok()) return Fail(st);
  // The empty arena of SPEC §8, whatever obstacles training had, unless
  // --env-overlay asks for some.
  navsafe::config::EnvConfig env_cfg = navsafe::BenchmarkEnvOf(ckpt.env());
  if (!opt.env_overlay.empty()) {
    navsafe::config::EnvConfig overlay;
    st = navsafe::LoadEnvConfig(opt.env_overlay, &overlay);
    if (!st.ok()) return Fail(st);
    navsafe::OverlayEnvConfig(overlay, &env_cfg);
    // The policy's variant decides its reward and the zone model it
    // observes, whatever an overlay says (another policy's env config laid
    // on it would switch them silently); as navsafe-agent run does.
    if (!opt.straight) {
      navsafe::agent::pb::AgentConfig agent = ckpt.agent();
      navsafe::agent::ApplyVariant(agent.variant(), &agent, &env_cfg);
    }
  }
  // The straight-to-goal floor of a crowd set (its difficulty, pinned
  // without a learned policy), on the same seeds.
  std::string floor_line;
  navsafe::BenchmarkSet named;
  const bool crowd_set = opt.scenarios.empty() && navsafe::BenchmarkSetByName(opt.set, &named) &&
                         named.family != navsafe::SetFamily::kRandom;
  if (!opt.straight && (opt.floor == "on" || (opt.floor == "auto" && crowd_set))) {
    Options fo = opt;
    fo.straight = true;
    fo.records.clear();
    fo.shuffle.clear();
    fo.shuffle_random = false;
    fo.shuffle_ablation = false;
    View fv;
    st = PlayView(fo, ckpt, env_cfg, false, "", &fv);
    if (!st.ok()) return Fail(st);
    const navsafe::eval::AggregateResult fr = fv.agg.Compute();
    floor_line = navsafe::eval::FloorLine(fr);
    std::printf("%s\n", floor_line.c_str());
    if (!opt.out_dir.empty()) {
      st = WriteView(opt.out_dir + "/floor", fv.agg, fr, navsafe::eval::BenchTableMarkdown(fv, fr));
      if (!st.ok()) return Fail(st);
    }
  }
  if (!opt.shuffle_ablation) {
    View v;
    st = PlayView(opt, ckpt, env_cfg, false, "", &v);
    if (!st.ok()) return Fail(st);
    const navsafe::eval::AggregateResult res = v.agg.Compute();
    std::string table = navsafe::eval::BenchTableMarkdown(v, res);
    if (!floor_line.empty()) table += "\n" + floor_line + "\n";
    if (!opt.baseline.empty()) {
      View b;
      st = PlayBaseline(opt, &b);
      if (!st.ok()) return Fail(st);
      table += ExcessSection(v.agg.config().label, v, nullptr, b);
    }
    std::printf("%s\n", table.c_str());
    if (!opt.out_dir.empty()) {
      st = WriteView(opt.out_dir, v.agg, res, table);
      if (!st.ok()) return Fail(st);
    }
    if (opt.shuffle_ceiling) {
      std::string ceiling;
      st = CeilingSection(v.agg, &ceiling);
      if (!st.ok()) return Fail(st);
      std::printf("%s\n", ceiling.c_str());
      if (!opt.out_dir.empty()) {
        st = navsafe::eval::WriteTextFile(opt.out_dir + "/shuffle_ceiling.md", ceiling);
        if (!st.ok()) return Fail(st);
      }
    }
    return 0;
  }

  // The class-shuffle ablation: the same seeds in both views, then what
  // the classes change, paired by seed (docs/evaluation.md).
  View truth, shuffled;
  st = PlayView(opt, ckpt, env_cfg, false, " (true)", &truth);
  if (st.ok()) st = PlayView(opt, ckpt, env_cfg, true, " (shuffled)", &shuffled);
  if (!st.ok()) return Fail(st);
  const navsafe::eval::AggregateResult rt = truth.agg.Compute(), rs = shuffled.agg.Compute();
  const std::string tt = navsafe::eval::TableOneMarkdown({rt}, true) + PairedGapsSection(truth.agg);
  const std::string ts =
      navsafe::eval::TableOneMarkdown({rs}, true) + PairedGapsSection(shuffled.agg);
  const std::string label =
      opt.label.empty() ? navsafe::agent::VariantName(ckpt.agent().variant()) : opt.label;
  std::string table =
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
            navsafe::eval::PairedShuffleEffects(truth.agg.episodes(), shuffled.agg.episodes())}}) +
      (floor_line.empty() ? "" : "\n" + floor_line + "\n");
  if (!opt.baseline.empty()) {
    View b;
    st = PlayBaseline(opt, &b);
    if (!st.ok()) return Fail(st);
    table += ExcessSection(label, truth, &shuffled, b);
  }
  std::printf("%s\n", table.c_str());
  if (!opt.out_dir.empty()) {
    st = WriteView(opt.out_dir + "/true", truth.agg, rt, tt);
    if (st.ok()) st = WriteView(opt.out_dir + "/shuffled", shuffled.agg, rs, ts);
    if (st.ok()) st = navsafe::eval::WriteTextFile(opt.out_dir + "/table1.md", table);
    if (!st.ok()) return Fail(st);
  }
  return 0;
}
