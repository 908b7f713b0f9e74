// navsafe-sim: runs scenario files or N random episodes headless with the
// built-in straight-to-goal planner, prints outcome counts, and can write
// episode records.
//
//   navsafe-sim --config configs/profiles/table1.pbtxt [--episodes 20]
//               [--seed 1] [--humans 7] [--benchmark] [--eval]
//               [--scenario FILE ...] [--record out.navrec]
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "navsafe/common/cli.h"
#include "navsafe/common/env.h"
#include "navsafe/common/record.h"
#include "navsafe/common/scenario.h"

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
};

void Usage(FILE* out = stderr) {
  std::fprintf(out,
               "usage: navsafe-sim [--config FILE] [--episodes N] [--seed S] [--humans N]\n"
               "                   [--benchmark] [--eval] [--scenario FILE]... [--record FILE]\n");
}

bool Parse(int argc, char** argv, Options* o) {
  std::string err;
  auto Bad = [](const std::string& e) {
    std::fprintf(stderr, "navsafe-sim: %s\n", e.c_str());
    return false;
  };
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&](const char* name) -> const char* {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "navsafe-sim: %s needs a value\n", name);
        return nullptr;
      }
      return argv[++i];
    };
    const char* v = nullptr;
    if (a == "--config") {
      if (!(v = next("--config"))) return false;
      o->config = v;
    } else if (a == "--episodes") {
      if (!(v = next("--episodes"))) return false;
      long long n = 0;
      if (!navsafe::ParseIntArg("--episodes", v, 0, 100000000, &n, &err)) return Bad(err);
      o->episodes = static_cast<int>(n);
    } else if (a == "--seed") {
      if (!(v = next("--seed"))) return false;
      if (!navsafe::ParseU64Arg("--seed", v, &o->seed, &err)) return Bad(err);
    } else if (a == "--humans") {
      if (!(v = next("--humans"))) return false;
      long long n = 0;
      if (!navsafe::ParseIntArg("--humans", v, 0, 200, &n, &err)) return Bad(err);
      o->humans = static_cast<int>(n);
    } else if (a == "--scenario") {
      if (!(v = next("--scenario"))) return false;
      o->scenarios.push_back(v);
    } else if (a == "--record") {
      if (!(v = next("--record"))) return false;
      o->record = v;
    } else if (a == "--benchmark") {
      o->benchmark = true;
    } else if (a == "--eval") {
      o->eval = true;
    } else {
      std::fprintf(stderr, "navsafe-sim: unknown argument '%s'\n", a.c_str());
      return false;
    }
  }
  if (o->episodes < 0) {
    std::fprintf(stderr, "navsafe-sim: --episodes must be >= 0\n");
    return false;
  }
  return true;
}

// Straight to the goal: turn toward it, slow down while misaligned.
navsafe::Action StraightToGoal(const navsafe::Env& env) {
  const auto& s = env.state();
  const auto& r = env.model().cfg.robot();
  const navsafe::Vec2 g = s.goal - s.robot.pos;
  const double phi = std::remainder(std::atan2(g.y, g.x) - s.robot.theta_rad, 2 * M_PI);
  navsafe::Action a;
  a.w_radps = 2.0 * phi;
  a.v_mps = r.v_max_mps() * std::max(0.0, std::cos(phi));
  return a;
}

}  // namespace

int main(int argc, char** argv) {
  Options opt;
  if (navsafe::WantsHelp(argc, argv)) {
    Usage(stdout);
    return 0;
  }
  if (!Parse(argc, argv, &opt)) {
    Usage();
    return 2;
  }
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
  navsafe::RecordWriter writer;
  if (!opt.record.empty()) {
    st = writer.Open(opt.record);
    if (!st.ok()) {
      std::fprintf(stderr, "navsafe-sim: %s\n", st.ToString().c_str());
      return 1;
    }
  }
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
    if (!opt.record.empty()) st = writer.BeginEpisode(env);
    navsafe::StepInfo info;
    double ret = 0;
    do {
      info = env.Step(StraightToGoal(env));
      ret += info.reward.total;
      if (!opt.record.empty() && st.ok()) st = writer.AddStep(env, info);
    } while (!info.done);
    if (!opt.record.empty() && st.ok()) {
      st = writer.EndEpisode(info.outcome, env.state().step, env.state().path_length_m);
    }
    if (!st.ok()) {
      std::fprintf(stderr, "navsafe-sim: episode %d: %s; the record keeps %d episode(s)\n", e,
                   st.ToString().c_str(), e);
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
    st = writer.Close();
    if (!st.ok()) {
      std::fprintf(stderr, "navsafe-sim: %s\n", st.ToString().c_str());
      return 1;
    }
  }
  return 0;
}
