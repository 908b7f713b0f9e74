// BM_EnvStep/<humans>: one full env step (kinematics, social force, LiDAR,
// zones, rewards, observation) on one thread, default arena, 360 beams.
// items_per_second = env steps/s.
#include <benchmark/benchmark.h>

#include <cmath>
#include <memory>

#include "navsafe/common/vec_env.h"

namespace {

std::shared_ptr<navsafe::Model> Table1() {
  auto m = std::make_shared<navsafe::Model>();
  navsafe::Status st = navsafe::LoadModel(
      std::string(NAVSAFE_SOURCE_DIR) + "/configs/profiles/table1.pbtxt", m.get());
  if (!st.ok()) std::abort();
  m->cfg.mutable_reward()->set_variant(navsafe::config::REWARD_DYNAMIC);
  m->cfg.mutable_observation()->set_zone_model(navsafe::config::ZONE_DYNAMIC);
  return m;
}

void BM_EnvStep(benchmark::State& state) {
  auto m = Table1();
  navsafe::VecEnvOptions opt;
  opt.num_envs = 8;
  opt.num_humans = static_cast<int>(state.range(0));
  navsafe::VecEnv venv(m, opt);
  if (!venv.ResetAll().ok()) std::abort();
  std::vector<navsafe::Action> acts(opt.num_envs);
  int t = 0;
  for (auto _ : state) {
    for (int i = 0; i < opt.num_envs; ++i) {
      acts[i] = navsafe::Action{0.9, 0.3 * std::sin(0.07 * t + i)};
    }
    venv.Step(acts.data());
    benchmark::DoNotOptimize(venv.obs());
    ++t;
  }
  state.SetItemsProcessed(state.iterations() * opt.num_envs);
}
BENCHMARK(BM_EnvStep)->Arg(0)->Arg(7)->Arg(15)->Arg(30)->Unit(benchmark::kMicrosecond);

}  // namespace
