// navsafe-sim: runs scenario files or N random episodes headless with the
// built-in straight-to-goal planner, prints outcome counts, and can write
// episode records (.navrec, or MCAP for Foxglove: docs/recordings.md).
//
//   navsafe-sim --config configs/profiles/table1.pbtxt [--episodes 20]
//               [--seed 1] [--humans 7] [--benchmark] [--eval]
//               [--scenario FILE ...] [--record out.navrec|out.mcap]
//               [--record-format auto|navrec|mcap]
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "navsafe/common/cli_app.h"
#include "navsafe/common/env.h"
#include "navsafe/common/record.h"
#include "navsafe/common/scenario.h"
#ifdef NAVSAFE_SIM_WITH_MCAP
#include "navsafe/evaluator/recorder.h"
#endif

namespace {

struct Options {
  std::string config = "configs/profiles/table1.pbtxt";
  int episodes = 20;
  uint64_t seed = 1;
  int humans = -1;
  bool benchmark = false;
  bool eval = false;
  std::vector<std::string> scenarios;
  std::string record;
  std::string record_format = "auto";
};

// The command line into `o`; -1 to go on, else the exit code.
int Parse(int argc, char** argv, Options* o) {
  namespace cli = navsafe::cli;
  CLI::App app(
      "Runs scenario files, or N random episodes, headless with the built-in "
      "straight-to-goal planner; prints the outcome counts.",
      "navsafe-sim");
  cli::Configure(&app);
  cli::AddString(&app, {"--env", {"--config"}}, &o->config, "Env profile (EnvConfig .pbtxt)",
                 "PROFILE");
  cli::AddInt(&app, "--episodes", &o->episodes, 0, 100000000,
              "Random episodes to play (without --scenario)");
  cli::AddU64(&app, "--seed", &o->seed, "Base seed of the episode stream");
  cli::AddInt(&app, "--humans", &o->humans, 0, 200,
              "People per random episode (default: the profile's num_humans)")
      ->default_str("");
  cli::AddFlag(&app, "--benchmark", &o->benchmark, "Play the paper's benchmark set (SPEC §8)");
  cli::AddFlag(&app, "--eval", &o->eval, "Evaluation mode and seed stream");
  cli::AddRepeated(&app, "--scenario", &o->scenarios,
                   "A scenario file to play once (repeatable); replaces --episodes", "FILE");
  cli::AddString(&app, "--record", &o->record,
                 "Write the episodes to this record file (.mcap: MCAP for Foxglove)", "FILE");
  cli::AddString(&app, "--record-format", &o->record_format,
                 "Record format: auto (by the file name), navrec or mcap", "FORMAT");
  return cli::Parse(&app, argc, argv);
}

}  // namespace

int main(int argc, char** argv) {
  Options opt;
  if (const int rc = Parse(argc, argv, &opt); rc >= 0) return rc;
  auto model = std::make_shared<navsafe::Model>();
  navsafe::Status st = navsafe::LoadModel(opt.config, model.get());
  if (!st.ok()) {
    std::fprintf(stderr, "navsafe-sim: %s\n", st.ToString().c_str());
    return 1;
  }
  std::shared_ptr<const navsafe::StaticWorld> world;
  st = navsafe::BuildConfigWorld(*model, &world);
  if (!st.ok()) {
    std::fprintf(stderr, "navsafe-sim: %s\n", st.ToString().c_str());
    return 1;
  }
  std::vector<std::shared_ptr<const navsafe::Scenario>> fixed;
  for (const auto& f : opt.scenarios) {
    auto sc = std::make_shared<navsafe::Scenario>();
    st = navsafe::LoadScenarioFile(*model, f, sc.get());
    if (!st.ok()) {
      std::fprintf(stderr, "navsafe-sim: %s\n", st.ToString().c_str());
      return 1;
    }
    fixed.push_back(sc);
  }
  std::unique_ptr<navsafe::EpisodeRecorder> recorder;
  if (!opt.record.empty()) {
#ifdef NAVSAFE_SIM_WITH_MCAP
    navsafe::RecordFormat format = navsafe::RecordFormat::kAuto;
    st = navsafe::ParseRecordFormat(opt.record_format, &format);
    if (st.ok()) st = navsafe::OpenEpisodeRecorder(opt.record, format, &recorder);
#else
    // Without the DDS build there is no MCAP recorder (it needs the ROS 2 types).
    auto w = std::make_unique<navsafe::RecordWriter>();
    const bool mcap =
        opt.record_format == "mcap" || (opt.record_format == "auto" && opt.record.size() >= 5 &&
                                        opt.record.compare(opt.record.size() - 5, 5, ".mcap") == 0);
    st = mcap ? navsafe::Status::InvalidArgument("MCAP records need the DDS build (idl/ros2)")
              : w->Open(opt.record);
    recorder = std::move(w);
#endif
    if (!st.ok()) {
      std::fprintf(stderr, "navsafe-sim: %s\n", st.ToString().c_str());
      return 1;
    }
  }
  navsafe::EpisodeRecorder* writer = recorder.get();
  navsafe::Env env(model);
  env.SetEvaluationMode(opt.eval);
  const int n = fixed.empty() ? opt.episodes : static_cast<int>(fixed.size());
  const auto stream =
      opt.eval || opt.benchmark ? navsafe::SeedStream::kEvaluation : navsafe::SeedStream::kTraining;
  const int humans = opt.humans >= 0 ? opt.humans : model->cfg.scenario().num_humans();
  std::map<std::string, int> counts;
  double steps_total = 0;
  std::printf("%-8s %-14s %-10s %6s %8s %8s\n", "episode", "scenario", "outcome", "steps", "path_m",
              "return");
  for (int e = 0; e < n; ++e) {
    const uint64_t seed = navsafe::EpisodeSeed(stream, opt.seed, e);
    std::shared_ptr<const navsafe::Scenario> sc;
    if (!fixed.empty()) {
      sc = fixed[e];
    } else {
      auto gen = std::make_shared<navsafe::Scenario>();
      st = opt.benchmark ? navsafe::GenerateBenchmarkScenario(
                               *model, world, navsafe::PaperBenchmarkSet(), seed, gen.get())
                         : navsafe::GenerateRandomScenario(*model, world, humans, seed, gen.get());
      if (!st.ok()) {
        std::fprintf(stderr, "navsafe-sim: episode %d: %s\n", e, st.ToString().c_str());
        return 1;
      }
      sc = gen;
    }
    st = env.Reset(sc, seed, e);
    if (!st.ok()) {
      std::fprintf(stderr, "navsafe-sim: %s\n", st.ToString().c_str());
      return 1;
    }
    // A record write error (a full disk) ends the run with an error: the
    // episodes flushed before it stay in the file.
    if (!opt.record.empty()) st = writer->BeginEpisode(env);
    navsafe::StepInfo info;
    double ret = 0;
    do {
      info = env.Step(navsafe::StraightToGoalAction(env));
      ret += info.reward.total;
      if (!opt.record.empty() && st.ok()) st = writer->AddStep(env, info);
    } while (!info.done);
    if (!opt.record.empty() && st.ok()) {
      st = writer->EndEpisode(info.outcome, env.state().step, env.state().path_length_m);
    }
    if (!st.ok()) {
      std::fprintf(stderr, "navsafe-sim: episode %d: %s; the record keeps %d episode(s)\n", e,
                   st.ToString().c_str(), e);
      // Where the finished episodes are (an MCAP file stays <path>.partial).
      const navsafe::Status closed = writer->Close();
      if (!closed.ok() && closed.message() != st.message()) {
        std::fprintf(stderr, "navsafe-sim: %s\n", closed.ToString().c_str());
      }
      return 1;
    }
    counts[navsafe::OutcomeName(info.outcome)]++;
    steps_total += env.state().step;
    std::printf("%-8d %-14s %-10s %6d %8.2f %8.3f\n", e, sc->name.c_str(),
                navsafe::OutcomeName(info.outcome), env.state().step, env.state().path_length_m,
                ret);
  }
  std::printf("\n%d episodes (straight-to-goal planner, profile %s):", n,
              model->cfg.profile().c_str());
  for (const auto& [k, v] : counts) std::printf("  %s %d (%.1f%%)", k.c_str(), v, 100.0 * v / n);
  std::printf(
      "\nmean steps %.1f; env counters: clamped %llu, rejected %llu, laser/contact "
      "disagreements %llu\n",
      n ? steps_total / n : 0.0, (unsigned long long)env.counters().actions_clamped,
      (unsigned long long)env.counters().actions_nonfinite,
      (unsigned long long)env.counters().collision_disagreements);
  if (!opt.record.empty()) {
    st = writer->Close();
    if (!st.ok()) {
      std::fprintf(stderr, "navsafe-sim: %s\n", st.ToString().c_str());
      return 1;
    }
  }
  return 0;
}
