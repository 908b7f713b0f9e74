// BM_GuidePlan: the goal guide's distance field over the whole benchmark
// arena (33.3 × 26.05 m at 0.2 m) with a wall between robot and goal, plus
// the first subgoal; BM_GuideTarget: one subgoal from a built field (what a
// guided env step adds).
#include <benchmark/benchmark.h>

#include <memory>

#include "navsafe/common/guidance.h"

namespace {

std::shared_ptr<const navsafe::StaticWorld> WalledArena() {
  auto w = std::make_shared<navsafe::StaticWorld>();
  w->AddArena(33.3, 26.05);
  navsafe::BoxShape wall;
  wall.center = {16.0, 13.0};
  wall.half_x = 0.3;
  wall.half_y = 6.0;
  w->AddBox(wall);
  w->Build();
  return w;
}

void BM_GuidePlan(benchmark::State& state) {
  const auto world = WalledArena();
  double sink = 0;
  int i = 0;
  for (auto _ : state) {
    navsafe::GoalGuide guide;  // a fresh field each time
    guide.Reset(world, {30.0, 13.0 + 0.001 * (i++ % 100)}, navsafe::GuideOptions());
    sink += guide.Target({2.0, 13.0}).x;
  }
  benchmark::DoNotOptimize(sink);
}
BENCHMARK(BM_GuidePlan)->Unit(benchmark::kMicrosecond);

void BM_GuideTarget(benchmark::State& state) {
  const auto world = WalledArena();
  navsafe::GoalGuide guide;
  guide.Reset(world, {30.0, 13.0}, navsafe::GuideOptions());
  guide.Target({2.0, 13.0});
  double sink = 0;
  int i = 0;
  for (auto _ : state) sink += guide.Target({2.0 + 0.01 * (i++ % 500), 9.0}).x;
  benchmark::DoNotOptimize(sink);
}
BENCHMARK(BM_GuideTarget)->Unit(benchmark::kMicrosecond);

}  // namespace
