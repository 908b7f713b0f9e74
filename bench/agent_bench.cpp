// Policy network speed: inference (B = 1, 64, 256), a forward pass alone and
// one PPO minibatch step (forward + backward + grad clip + Adam), with the
// default network (LiDAR 360-256-128-64, LSTM 64 over 10 humans, shared
// 128) on observations that each hold 12 humans (so the LSTM runs 10 steps).
// Targets: B=1 ≤ 20 µs; update of 256 ≤ 8 ms and ≤ 3.5× the B=256 forward.
#include <benchmark/benchmark.h>

#include <vector>

#include "navsafe/agent/agent_config.h"
#include "navsafe/agent/policy.h"
#include "navsafe/agent/ppo.h"
#include "navsafe/agent/trainer.h"

namespace navsafe {
namespace agent {
namespace {

ObsLayout BenchLayout() {
  ObsLayout L;
  L.num_beams = 360;
  L.max_humans = 21;
  L.class_capacity = 4;
  L.human_dim = ObsLayout::kHumanContinuous + L.class_capacity;
  L.scan_offset = 0;
  L.humans_offset = L.num_beams;
  L.mask_offset = L.humans_offset + L.max_humans * L.human_dim;
  L.robot_offset = L.mask_offset + L.max_humans;
  L.size = L.robot_offset + ObsLayout::kRobotDim;
  return L;
}

std::vector<float> RandomObs(const ObsLayout& L, int n, int humans, uint64_t seed) {
  Rng rng(seed);
  std::vector<float> o(size_t(n) * L.size, 0.0f);
  for (int b = 0; b < n; ++b) {
    float* x = o.data() + size_t(b) * L.size;
    for (int j = 0; j < L.num_beams; ++j) x[L.scan_offset + j] = float(rng.Uniform(0.3, 8.0));
    for (int s = 0; s < humans; ++s) {
      float* h = x + L.humans_offset + s * L.human_dim;
      for (int j = 0; j < ObsLayout::kHumanContinuous; ++j) h[j] = float(rng.Normal());
      h[ObsLayout::kHumanContinuous + s % 3] = 1.0f;
      x[L.mask_offset + s] = 1.0f;
    }
    for (int j = 0; j < ObsLayout::kRobotDim; ++j) x[L.robot_offset + j] = float(rng.Normal());
  }
  return o;
}

pb::AgentConfig BenchConfig() {
  pb::AgentConfig cfg = DefaultAgentConfig();
  cfg.set_variant(pb::VARIANT_DZ);
  return cfg;
}

// Full policy call: normalise + network + Gaussian sample + action mapping.
void BM_PolicyInference(benchmark::State& state) {
  const int B = static_cast<int>(state.range(0));
  const ObsLayout L = BenchLayout();
  Policy policy(BenchConfig(), L);
  policy.Init(1);
  const std::vector<float> obs = RandomObs(L, B, 12, 2);
  policy.normalizer().Update(obs.data(), B);
  ActionBox box;
  box.v_max_mps = 1.2;
  std::vector<Action> actions(B);
  PolicyOutput out;
  Rng rng(3);
  policy.Act(obs.data(), B, false, &rng, box, actions.data(), &out);
  for (auto _ : state) {
    policy.Act(obs.data(), B, /*deterministic=*/false, &rng, box, actions.data(), &out);
    benchmark::DoNotOptimize(actions.data());
  }
  state.SetItemsProcessed(state.iterations() * B);
}
BENCHMARK(BM_PolicyInference)->Arg(1)->Arg(64)->Arg(256)->Unit(benchmark::kMicrosecond);

void BM_Forward(benchmark::State& state) {
  const int B = static_cast<int>(state.range(0));
  const ObsLayout L = BenchLayout();
  PolicyNet<float> net(MakeNetSpec(BenchConfig(), L));
  net.Init(1);
  const std::vector<float> obs = RandomObs(L, B, 12, 2);
  const Eigen::Map<const MatX<float>> x(obs.data(), L.size, B);
  typename PolicyNet<float>::Workspace ws;
  net.Forward(x, &ws);
  for (auto _ : state) {
    net.Forward(x, &ws);
    benchmark::DoNotOptimize(ws.value.data());
  }
  state.SetItemsProcessed(state.iterations() * B);
}
BENCHMARK(BM_Forward)->Arg(1)->Arg(256)->Unit(benchmark::kMicrosecond);

// state.range(0) = minibatch size, state.range(1) = threads (1 or 2).
void BM_PpoUpdate(benchmark::State& state) {
  const int B = static_cast<int>(state.range(0));
  const bool two = state.range(1) == 2;
  const ObsLayout L = BenchLayout();
  pb::AgentConfig cfg = BenchConfig();
  PolicyNet<float> net(MakeNetSpec(cfg, L));
  net.Init(1);
  RolloutBuffer buf;
  buf.Resize(1, B, L.size);
  buf.obs = RandomObs(L, B, 12, 2);
  Rng rng(4);
  for (int k = 0; k < B; ++k) {
    buf.actions[2 * k] = float(rng.Normal());
    buf.actions[2 * k + 1] = float(rng.Normal());
    buf.logp[k] = -2.0f;
    buf.advantages[k] = float(rng.Normal());
    buf.returns[k] = float(rng.Normal());
  }
  Parallel2 par(two);
  PpoUpdater up(cfg.ppo(), &net, &par);
  std::vector<int> idx(B);
  for (int k = 0; k < B; ++k) idx[k] = k;
  double warm = 0;
  up.Minibatch(buf, idx.data(), B, 1e-5, &warm);  // buffers sized outside the timing
  for (auto _ : state) {
    double gn = 0;
    up.Minibatch(buf, idx.data(), B, 1e-5, &gn);
    benchmark::DoNotOptimize(gn);
  }
  state.SetItemsProcessed(state.iterations() * B);
}
// Wall time matters for the 2-thread variants (CPU time counts one thread).
BENCHMARK(BM_PpoUpdate)->Args({256, 1})->Unit(benchmark::kMillisecond);
BENCHMARK(BM_PpoUpdate)
    ->Args({256, 2})
    ->Args({2048, 1})
    ->Args({2048, 2})
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace agent
// One train_log.jsonl line (once per PPO update: a cold path).
void BM_TrainLogLine(benchmark::State& state) {
  agent::UpdateLog log;
  log.update = 1234;
  log.env_steps = 10112000;
  log.elapsed_s = 3601.25;
  log.steps_per_s = 7012.5;
  log.episodes = 96;
  log.success_rate = 0.9375;
  log.mean_return = 12.3456789;
  log.log_std[0] = -0.51234;
  log.log_std[1] = -0.7;
  for (auto _ : state) benchmark::DoNotOptimize(log.ToJson());
}
BENCHMARK(BM_TrainLogLine)->Unit(benchmark::kMicrosecond);

}  // namespace navsafe
