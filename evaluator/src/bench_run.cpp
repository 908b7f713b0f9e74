#include "navsafe/evaluator/bench_run.h"

#include <algorithm>
#include <filesystem>
#include <system_error>

#include "navsafe/common/env.h"
#include "navsafe/common/progress.h"
#include "navsafe/common/record.h"
#include "navsafe/common/scenario.h"
#include "navsafe/evaluator/env_adapter.h"
#include "navsafe/evaluator/episode.h"
#include "navsafe/evaluator/results_io.h"

namespace navsafe {
namespace eval {

Status PlayBenchmark(std::shared_ptr<const Model> model, const BenchRunOptions& opt,
                     const BatchPolicy& policy, BenchRun* out) {
  Status st;
  if (opt.num_envs < 1) return Status::InvalidArgument("num_envs must be >= 1");
  if (opt.episodes < 1 && opt.scenarios.empty()) {
    return Status::InvalidArgument("episodes must be >= 1");
  }
  // The episodes: scenario files once each, else the benchmark set.
  std::shared_ptr<const StaticWorld> world;
  st = BuildConfigWorld(*model, &world);
  if (!st.ok()) return st;
  std::vector<std::shared_ptr<const Scenario>> files;
  for (const auto& f : opt.scenarios) {
    auto sc = std::make_shared<Scenario>();
    st = LoadScenarioFile(*model, f, sc.get());
    if (!st.ok()) return st;
    files.push_back(sc);
  }
  const int total = files.empty() ? opt.episodes : static_cast<int>(files.size());
  // A named set (the paired sets do not use it).
  BenchmarkSet set = PaperBenchmarkSet();
  const bool encounter =
      files.empty() && (opt.set == "encounter" || opt.set == "gap" || opt.set == "trio");
  if (files.empty() && !encounter && !BenchmarkSetByName(opt.set, &set)) {
    return Status::InvalidArgument("unknown set '" + opt.set + "': one of " + BenchmarkSetNames() +
                                   "|encounter|gap|trio");
  }
  if (opt.humans >= 0) set.num_humans = opt.humans;

  AggregateConfig acfg;
  acfg.label = opt.label;
  acfg.variant = opt.variant;
  acfg.profile = model->cfg.profile();
  acfg.set_name = !files.empty()           ? "scenarios"
                  : opt.set == "encounter" ? "encounter"
                  : opt.set == "gap"       ? "encounter-gap"
                  : opt.set == "trio"      ? "trio"
                                           : BenchmarkSetLabel(set);
  const int num_classes = static_cast<int>(model->classes.size());
  // The gap set's groups: every ordered pair of distinct classes.
  std::vector<std::vector<int>> groups;
  if (opt.set == "gap") {
    for (int a = 0; a < num_classes; ++a) {
      for (int b = 0; b < num_classes; ++b) {
        if (a != b) groups.push_back({a, b});
      }
    }
  } else if (opt.set == "trio") {
    // The three rotations of the labels over the trio's spots.
    if (num_classes < 3) return Status::InvalidArgument("the trio set needs three classes");
    groups = {{0, 1, 2}, {1, 2, 0}, {2, 0, 1}};
  } else {
    for (int a = 0; a < num_classes; ++a) groups.push_back({a});
  }

  out->agg = Aggregator(acfg);
  Aggregator& agg = out->agg;
  std::unique_ptr<EpisodeRecorder> recorder;
  if (!opt.records.empty()) {
    st = OpenEpisodeRecorder(opt.records, opt.records_format, &recorder);
    if (!st.ok()) return st;
  }
  // A write error ends the run; Close() then says where the finished
  // episodes are (an MCAP file stays <path>.partial).
  auto rec_failed = [&](const Status& s) {
    const Status closed = recorder->Close();
    return closed.ok() || closed.message() == s.message()
               ? s
               : Status::IoError(s.message() + "; " + closed.message());
  };
  EpisodeRecorder* rec = recorder.get();

  // A record stream holds one episode after the other: record with one env.
  const int n = opt.records.empty() ? std::min(opt.num_envs, total) : 1;
  std::vector<std::unique_ptr<Env>> envs;
  std::vector<EpisodeAccumulator> accs(n);
  std::vector<int> episode_of(n, -1);
  int next = 0, done = 0;
  WorldSample sample;
  auto start_next = [&](int i) -> Status {
    if (next >= total) {
      episode_of[i] = -1;
      return Status::Ok();
    }
    const int k = next++;
    std::shared_ptr<const Scenario> sc;
    // Encounter episodes come in groups of one per class sharing a seed.
    const uint64_t index = encounter ? uint64_t(k) / groups.size() : uint64_t(k);
    const uint64_t seed = EpisodeSeed(SeedStream::kEvaluation, opt.seed, index);
    if (!files.empty()) {
      sc = files[k];
    } else if (encounter) {
      auto gen = std::make_shared<Scenario>();
      NAVSAFE_RETURN_IF_ERROR(GenerateEncounterScenario(
          *model, world, groups[size_t(k) % groups.size()], seed, gen.get()));
      sc = gen;
    } else {
      auto gen = std::make_shared<Scenario>();
      NAVSAFE_RETURN_IF_ERROR(GenerateBenchmarkScenario(*model, world, set, seed, gen.get()));
      sc = gen;
    }
    NAVSAFE_RETURN_IF_ERROR(envs[i]->Reset(sc, seed, k));
    episode_of[i] = k;
    NAVSAFE_RETURN_IF_ERROR(accs[i].Start(
        {"inprocess", static_cast<uint32_t>(i), static_cast<uint64_t>(k)}, InfoFromEnv(*envs[i])));
    SampleFromEnv(*envs[i], nullptr, false, &sample);
    accs[i].Add(sample);
    if (rec) {
      if (Status s = rec->BeginEpisode(*envs[i]); !s.ok()) return rec_failed(s);
    }
    return Status::Ok();
  };
  for (int i = 0; i < n; ++i) {
    envs.push_back(std::make_unique<Env>(model));
    envs.back()->SetEvaluationMode(true);
    st = start_next(i);
    if (!st.ok()) return st;
  }
  std::unique_ptr<ProgressReporter> progress;
  if (!opt.progress_prefix.empty()) {
    ProgressOptions po;
    po.prefix = opt.progress_prefix;
    po.total = total;
    po.tty = ProgressReporter::IsTerminal(stderr);
    progress = std::make_unique<ProgressReporter>(po, stderr, ProgressReporter::MonotonicSeconds);
  }
  const int dim = envs[0]->layout().size;
  std::vector<float> obs(size_t(n) * dim);
  std::vector<Action> actions(n);
  std::vector<int> active;
  while (done < total) {
    // One batch: the observations of every env still playing, in env order.
    active.clear();
    for (int i = 0; i < n; ++i) {
      if (episode_of[i] < 0) continue;
      std::copy(envs[i]->observation(), envs[i]->observation() + dim,
                obs.data() + size_t(active.size()) * dim);
      active.push_back(i);
    }
    if (opt.straight_to_goal) {
      for (size_t j = 0; j < active.size(); ++j)
        actions[j] = StraightToGoalAction(*envs[active[j]]);
    } else {
      st = policy(obs.data(), static_cast<int>(active.size()), dim, actions.data());
      if (!st.ok()) return st;
    }
    for (size_t j = 0; j < active.size(); ++j) {
      const int i = active[j];
      const StepInfo info = envs[i]->Step(actions[j]);
      SampleFromEnv(*envs[i], &info, false, &sample);
      accs[i].Add(sample);
      if (rec) {
        if (Status s = rec->AddStep(*envs[i], info); !s.ok()) return rec_failed(s);
      }
      if (!info.done) continue;
      EpisodeEnd end;
      end.outcome = info.outcome;
      end.steps = envs[i]->state().step;
      agg.Add(accs[i].End(end));
      if (rec) {
        const Status s =
            rec->EndEpisode(info.outcome, envs[i]->state().step, envs[i]->state().path_length_m);
        if (!s.ok()) return rec_failed(s);
      }
      ++done;
      if (progress) progress->Update(done);
      st = start_next(i);
      if (!st.ok()) return st;
    }
  }
  if (progress) progress->Finish(done);
  if (rec) NAVSAFE_RETURN_IF_ERROR(rec->Close());

  out->encounter = encounter;
  return Status::Ok();
}

std::string PairedGapsSection(const Aggregator& agg) {
  return "\n**Paired class gaps** (" + agg.config().set_name +
         "): per seed, the difference of the classes' minimum distances over "
         "the same geometry; mean over seeds with the t interval.\n\n" +
         PairedGapsMarkdown({{agg.config().label, PairedClassGaps(agg.episodes())}});
}

std::string BenchTableMarkdown(const BenchRun& run, const AggregateResult& res) {
  std::string table = TableOneMarkdown({res}, true);
  // The semantic-margin statistic: class gaps paired by geometry.
  if (run.encounter) table += PairedGapsSection(run.agg);
  return table;
}

Status WriteBenchFiles(const std::string& dir, const Aggregator& agg, const AggregateResult& res,
                       const std::string& table) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) return Status::IoError("cannot create " + dir + ": " + ec.message());
  Status w = WriteTextFile(dir + "/result.json", AggregateJson(res));
  if (w.ok()) w = WriteTextFile(dir + "/episodes.csv", EpisodesCsv(agg.episodes()));
  if (w.ok()) w = WriteTextFile(dir + "/table1.md", table);
  return w;
}

}  // namespace eval
}  // namespace navsafe
