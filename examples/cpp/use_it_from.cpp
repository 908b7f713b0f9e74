// navsafe from C++, in process: one episode of SPEC §8's benchmark set
// driven by a shipped policy, recorded as MCAP for Foxglove
// (docs/use-it-from.md; built as navsafe-example-cpp, run by ctest).
//
//   navsafe-example-cpp [CHECKPOINT] [OUT.mcap]   (from the repository root)
#include <cstdio>
#include <memory>
#include <string>

#include "navsafe/agent/checkpoint.h"
#include "navsafe/agent/policy.h"
#include "navsafe/common/env.h"
#include "navsafe/common/scenario.h"
#include "navsafe/evaluator/recorder.h"

int main(int argc, char** argv) {
  const std::string ckpt_path = argc > 1 ? argv[1] : "policies/table1/dz.ckpt";
  const std::string out = argc > 2 ? argv[2] : "dz_episode.mcap";
  auto fail = [](const navsafe::Status& st) {
    std::fprintf(stderr, "navsafe-example-cpp: %s\n", st.ToString().c_str());
    return 1;
  };

  // The policy and the env it was trained for (the empty arena of SPEC §8).
  navsafe::agent::pb::Checkpoint ckpt;
  navsafe::Status st = navsafe::agent::ReadCheckpointFile(ckpt_path, &ckpt);
  if (!st.ok()) return fail(st);
  auto model = std::make_shared<navsafe::Model>();
  st = navsafe::BuildModel(navsafe::BenchmarkEnvOf(ckpt.env()), ckpt_path, model.get());
  if (!st.ok()) return fail(st);
  std::unique_ptr<navsafe::agent::Policy> policy;
  st = navsafe::agent::MakePolicyFromCheckpoint(ckpt, navsafe::MakeObsLayout(*model), &policy);
  if (!st.ok()) return fail(st);
  const navsafe::agent::ActionBox box = navsafe::agent::ActionBoxFrom(model->cfg.robot());

  // Episode 0 of the benchmark set's evaluation seed stream (base seed 1).
  std::shared_ptr<const navsafe::StaticWorld> world;
  st = navsafe::BuildConfigWorld(*model, &world);
  if (!st.ok()) return fail(st);
  const uint64_t seed = navsafe::EpisodeSeed(navsafe::SeedStream::kEvaluation, 1, 0);
  auto scenario = std::make_shared<navsafe::Scenario>();
  st = navsafe::GenerateBenchmarkScenario(*model, world, navsafe::PaperBenchmarkSet(), seed,
                                          scenario.get());
  if (!st.ok()) return fail(st);
  navsafe::Env env(model);
  env.SetEvaluationMode(true);
  st = env.Reset(scenario, seed, 0);
  if (!st.ok()) return fail(st);

  // Record it: ".mcap" picks MCAP (a ".navrec" name, navsafe's own format).
  std::unique_ptr<navsafe::EpisodeRecorder> rec;
  st = navsafe::OpenEpisodeRecorder(out, navsafe::RecordFormat::kAuto, &rec);
  if (st.ok()) st = rec->BeginEpisode(env);
  navsafe::StepInfo info;
  while (st.ok() && !info.done) {
    navsafe::Action action;  // the deterministic policy on the observation
    policy->Act(env.observation(), 1, true, nullptr, box, &action, nullptr);
    info = env.Step(action);
    st = rec->AddStep(env, info);
  }
  if (st.ok()) st = rec->EndEpisode(info.outcome, env.state().step, env.state().path_length_m);
  if (st.ok()) st = rec->Close();
  if (!st.ok()) return fail(st);
  std::printf("%s after %d steps (%.1f m); recorded to %s\n", navsafe::OutcomeName(info.outcome),
              env.state().step, env.state().path_length_m, out.c_str());
  return 0;
}
