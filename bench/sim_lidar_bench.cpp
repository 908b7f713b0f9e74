// BM_LidarScan/navsafe vs BM_LidarScan/box2d: one 360-beam, 8 m scan on the
// same scene (default 33.3 × 26.05 m arena, 30 seeded random static boxes,
// 15 pedestrian discs of 0.3 m), cycling through 64 seeded free poses.
// Run: build/bench/navsafe-bench-sim --benchmark_filter=Lidar
#include <benchmark/benchmark.h>

#include <memory>
#include <vector>

#include "navsafe/common/lidar.h"
#include "navsafe/common/rng.h"
#include "navsafe/common/static_world.h"

namespace navsafe {
namespace {

constexpr double kPi = 3.14159265358979323846;

struct Pose {
  Vec2 p;
  double heading_rad;
};

struct LidarScene {
  StaticWorld world;
  std::vector<Circle> peds;
  std::vector<Pose> poses;
  LidarParams params;  // defaults: 360 beams, 8 m

  LidarScene() {
    const double w = 33.3, h = 26.05;
    world.AddArena(w, h);
    Rng rng(20240601);
    for (int i = 0; i < 30; ++i)
      world.AddBox({{rng.Uniform(1.5, w - 1.5), rng.Uniform(1.5, h - 1.5)},
                    rng.Uniform(0.2, 1.0),
                    rng.Uniform(0.2, 1.0),
                    rng.Uniform(-kPi, kPi)});
    world.Build();
    while (peds.size() < 15) {
      const Vec2 c(rng.Uniform(1.0, w - 1.0), rng.Uniform(1.0, h - 1.0));
      if (world.NearestObstacle(c, nullptr) > 0.4) peds.push_back({c, 0.3});
    }
    while (poses.size() < 64) {
      const Vec2 p(rng.Uniform(0.5, w - 0.5), rng.Uniform(0.5, h - 0.5));
      bool free = world.NearestObstacle(p, nullptr) > 0.35;
      for (const Circle& c : peds) free = free && (p - c.c).Norm() > c.r + 0.35;
      if (free) poses.push_back({p, rng.Uniform(-kPi, kPi)});
    }
  }
};

LidarScene& Scene() {
  static LidarScene* scene = new LidarScene();  // never destroyed: bench lifetime
  return *scene;
}

void BM_LidarScanNavsafe(benchmark::State& state) {
  LidarScene& s = Scene();
  const Lidar lidar(s.params);
  std::vector<float> out(s.params.num_beams);
  size_t i = 0;
  for (auto _ : state) {
    const Pose& q = s.poses[i++ & 63];
    lidar.Scan(q.p, q.heading_rad, s.world, s.peds, out.data());
    benchmark::DoNotOptimize(out.data());
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations() * s.params.num_beams);
}

void BM_LidarScanBox2D(benchmark::State& state) {
  LidarScene& s = Scene();
  std::vector<float> out(s.params.num_beams);
  size_t i = 0;
  for (auto _ : state) {
    const Pose& q = s.poses[i++ & 63];
    LidarScanBox2D(s.params, q.p, q.heading_rad, &s.world, s.peds, out.data());
    benchmark::DoNotOptimize(out.data());
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations() * s.params.num_beams);
}

const bool kRegistered = [] {
  benchmark::RegisterBenchmark("BM_LidarScan/navsafe", BM_LidarScanNavsafe)
      ->Unit(benchmark::kMicrosecond);
  benchmark::RegisterBenchmark("BM_LidarScan/box2d", BM_LidarScanBox2D)
      ->Unit(benchmark::kMicrosecond);
  return true;
}();

}  // namespace
}  // namespace navsafe
