// Loading a ROS map (YAML + PGM) into a static world: once per env build, a
// cold path. configs/maps/room_blocks.yaml.
#include <benchmark/benchmark.h>

#include <cstdlib>
#include <string>

#include "navsafe/common/static_world.h"

namespace {

void BM_LoadRosMap(benchmark::State& state) {
  const std::string path = std::string(NAVSAFE_SOURCE_DIR) + "/configs/maps/room_blocks.yaml";
  for (auto _ : state) {
    navsafe::StaticWorld w;
    if (!navsafe::LoadRosMap(path, &w).ok()) std::abort();
    benchmark::DoNotOptimize(w.segments().data());
  }
}
BENCHMARK(BM_LoadRosMap)->Unit(benchmark::kMicrosecond);

}  // namespace
