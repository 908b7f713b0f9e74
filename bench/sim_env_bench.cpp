// BM_EnvStep/<humans>: one full env step (kinematics, social force, LiDAR,
// zones, rewards, observation) on one thread, default arena, 360 beams.
// items_per_second = env steps/s.
#include <benchmark/benchmark.h>

#include <cmath>
#include <memory>
#include <vector>

#include "navsafe/common/rng.h"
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

// BM_VecEnvRandom/<envs>: VecEnv::Step of the table1 dz env (the profile's 7
// people, automatic resets) with uniform random actions drawn in the action
// box, one thread; items_per_second = env steps/s. The C++ side of the
// Python bench (bench/python_vec_env_bench.py steps the same env from
// navsafe.make_vec).
void BM_VecEnvRandom(benchmark::State& state) {
  auto m = Table1();
  navsafe::VecEnvOptions opt;
  opt.num_envs = static_cast<int>(state.range(0));
  opt.base_seed = 1;
  navsafe::VecEnv venv(m, opt);
  if (!venv.ResetAll().ok()) std::abort();
  const auto& r = m->cfg.robot();
  navsafe::Rng rng(7);
  std::vector<navsafe::Action> acts(opt.num_envs);
  for (auto _ : state) {
    for (auto& a : acts) {
      a = navsafe::Action{rng.Uniform(r.v_min_mps(), r.v_max_mps()),
                          rng.Uniform(r.w_min_radps(), r.w_max_radps())};
    }
    venv.Step(acts.data());
    benchmark::DoNotOptimize(venv.obs());
  }
  state.SetItemsProcessed(state.iterations() * opt.num_envs);
}
BENCHMARK(BM_VecEnvRandom)->Arg(64)->Unit(benchmark::kMillisecond);

}  // namespace
