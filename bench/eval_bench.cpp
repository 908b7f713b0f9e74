// Evaluator pipeline throughput (issue 5: >= 50,000 world-state samples/s on
// one core). A recorded stream of benchmark episodes (SPEC §8 set, 7 or 15
// humans, straight-to-goal planner, table1 profile) is produced once in
// memory exactly as RecordWriter writes it; each iteration decodes the whole
// stream and updates the per-episode metrics (own-zone check on), then
// aggregates. items_per_second = StepRecords (world-state samples) per s.
//   navsafe-bench-eval --benchmark_filter=Replay
#include <benchmark/benchmark.h>

#include <google/protobuf/util/delimited_message_util.h>

#include <cmath>
#include <memory>
#include <sstream>

#include "navsafe/common/env.h"
#include "navsafe/common/record.h"
#include "navsafe/common/scenario.h"
#include "navsafe/evaluator/aggregate.h"
#include "navsafe/evaluator/env_adapter.h"
#include "navsafe/evaluator/json.h"
#include "navsafe/evaluator/monitor.h"
#include "navsafe/evaluator/record_replay.h"
#include "navsafe/evaluator/results_io.h"

namespace {

using namespace navsafe;

Action Straight(const Env& env) {
  const WorldState& s = env.state();
  const Vec2 g = s.goal - s.robot.pos;
  const double phi = std::remainder(std::atan2(g.y, g.x) - s.robot.theta_rad, 2 * M_PI);
  return Action{env.model().cfg.robot().v_max_mps() * std::max(0.0, std::cos(phi)), 2.0 * phi};
}

struct Stream {
  std::string bytes;
  int64_t samples = 0;
  std::shared_ptr<Model> model;
};

const Stream& MakeStream(int humans) {
  static std::map<int, Stream> cache;
  auto it = cache.find(humans);
  if (it != cache.end()) return it->second;
  Stream& s = cache[humans];
  s.model = std::make_shared<Model>();
  if (!LoadModel(std::string(NAVSAFE_SOURCE_DIR) + "/configs/profiles/table1.pbtxt", s.model.get())
           .ok())
    std::abort();
  std::shared_ptr<const StaticWorld> world;
  if (!BuildConfigWorld(*s.model, &world).ok()) std::abort();
  BenchmarkSet set = humans == 7 ? PaperBenchmarkSet() : HardBenchmarkSet();
  Env env(s.model);
  env.SetEvaluationMode(true);
  std::ostringstream out;
  auto write = [&out](const record::RecordEntry& e) {
    google::protobuf::util::SerializeDelimitedToOstream(e, &out);
  };
  for (int e = 0; e < 100; ++e) {
    const uint64_t seed = EpisodeSeed(SeedStream::kEvaluation, 1, uint64_t(e));
    auto sc = std::make_shared<Scenario>();
    if (!GenerateBenchmarkScenario(*s.model, world, set, seed, sc.get()).ok()) std::abort();
    if (!env.Reset(sc, seed, uint64_t(e)).ok()) std::abort();
    record::RecordEntry h;
    h.mutable_header()->set_seed(seed);
    h.mutable_header()->set_episode_id(uint64_t(e));
    h.mutable_header()->set_dt(0.1f);
    h.mutable_header()->set_robot_radius(0.3f);
    h.mutable_header()->set_goal_x(float(env.state().goal.x));
    h.mutable_header()->set_goal_y(float(env.state().goal.y));
    for (const auto& c : s.model->classes) h.mutable_header()->add_class_names(c.name);
    write(h);
    record::RecordEntry st;
    *st.mutable_step() = MakeStepRecord(env, nullptr);
    write(st);
    ++s.samples;
    StepInfo info;
    do {
      info = env.Step(Straight(env));
      record::RecordEntry x;
      *x.mutable_step() = MakeStepRecord(env, &info);
      write(x);
      ++s.samples;
    } while (!info.done);
    record::RecordEntry f;
    f.mutable_footer()->set_outcome(int32_t(info.outcome));
    f.mutable_footer()->set_steps(env.state().step);
    write(f);
  }
  s.bytes = out.str();
  return s;
}

void BM_ReplayPipeline(benchmark::State& state) {
  const Stream& s = MakeStream(int(state.range(0)));
  eval::ReplayOptions opt;
  opt.source = "bench";
  opt.class_static_zone_m = eval::ClassStaticZones(*s.model);
  opt.zones = eval::ZoneParamsFromModel(*s.model);
  std::vector<eval::EpisodeResult> out;
  for (auto _ : state) {
    out.clear();
    eval::ReplayStats st;
    if (!eval::ReplayRecordBuffer(s.bytes, opt, &out, &st).ok()) std::abort();
    benchmark::DoNotOptimize(out.data());
  }
  state.SetItemsProcessed(state.iterations() * s.samples);
  state.counters["samples_per_iter"] = double(s.samples);
  state.counters["bytes_per_sample"] = double(s.bytes.size()) / double(s.samples);
}
BENCHMARK(BM_ReplayPipeline)->Arg(7)->Arg(15)->Unit(benchmark::kMillisecond);

// Metric update alone (no decode): the in-process path's cost per sample.
void BM_AccumulatorOnly(benchmark::State& state) {
  const Stream& s = MakeStream(int(state.range(0)));
  std::vector<eval::WorldSample> samples;
  std::vector<eval::EpisodeInfo> infos;
  std::vector<size_t> starts;
  eval::RecordCallbacks cb;
  cb.on_header = [&](const record::EpisodeHeader& h) {
    infos.push_back(eval::InfoFromHeader(h));
    infos.back().class_static_zone_m = eval::ClassStaticZones(*s.model);
    starts.push_back(samples.size());
  };
  cb.on_step = [&](const record::StepRecord& r) {
    samples.emplace_back();
    eval::SampleFromStepRecord(r, &samples.back());
  };
  if (!eval::ReadRecordBuffer(s.bytes, cb, nullptr).ok()) std::abort();
  starts.push_back(samples.size());
  eval::EpisodeAccumulator acc;
  for (auto _ : state) {
    for (size_t e = 0; e + 1 < starts.size(); ++e) {
      if (!acc.Start({"b", 0, e}, infos[e]).ok()) std::abort();
      for (size_t i = starts[e]; i < starts[e + 1]; ++i) acc.Add(samples[i]);
      benchmark::DoNotOptimize(acc.End({Outcome::kTimeout, -1}));
    }
  }
  state.SetItemsProcessed(state.iterations() * int64_t(samples.size()));
}
BENCHMARK(BM_AccumulatorOnly)->Arg(7)->Arg(15)->Unit(benchmark::kMillisecond);

// Aggregation of 500 episodes (bootstrap 2000 resamples for d_avg, t_avg).
void BM_Aggregate500(benchmark::State& state) {
  const Stream& s = MakeStream(7);
  std::vector<eval::EpisodeResult> out;
  if (!eval::ReplayRecordBuffer(s.bytes, eval::ReplayOptions(), &out, nullptr).ok()) std::abort();
  eval::Aggregator agg;
  for (int k = 0; k < 5; ++k)
    for (const auto& r : out) agg.Add(r);
  for (auto _ : state) benchmark::DoNotOptimize(agg.Compute());
}
BENCHMARK(BM_Aggregate500)->Unit(benchmark::kMillisecond);

// The live page's JSON (cold paths: a scene at most ~10 times a second, the
// metrics once a second): a 7-person scene with a 360-beam scan and the
// arena's walls, and the rolling metrics after 100 episodes.
void BM_MonitorSceneJson(benchmark::State& state) {
  const Stream& s = MakeStream(7);
  eval::MonitorState m;
  std::vector<eval::EpisodeResult> eps;
  eval::ReplayOptions opt;
  opt.class_static_zone_m = eval::ClassStaticZones(*s.model);
  opt.zones = eval::ZoneParamsFromModel(*s.model);
  std::shared_ptr<const StaticWorld> world;
  if (!BuildConfigWorld(*s.model, &world).ok()) std::abort();
  eval::EpisodeInfo info;
  eval::WorldSample sample;
  bool have = false;
  eval::RecordCallbacks cb;
  cb.on_header = [&](const record::EpisodeHeader& h) {
    if (have) return;
    info = eval::InfoFromHeader(h);
    info.class_static_zone_m = opt.class_static_zone_m;
    info.zones = opt.zones;
    info.walls = world->segments();
  };
  cb.on_step = [&](const record::StepRecord& r) {
    if (have) return;
    eval::SampleFromStepRecord(r, &sample);
    have = sample.humans.size() == 7;
  };
  if (!eval::ReadRecordBuffer(s.bytes, cb, nullptr).ok()) std::abort();
  sample.scan.assign(360, 3.25f);
  const eval::EpisodeKey key{"bench", 0, 1};
  m.OnEpisodeStart(key, info);
  m.OnSample(key, sample);
  size_t bytes = 0;
  for (auto _ : state) {
    const std::string j = m.SceneJson(nullptr);
    bytes = j.size();
    benchmark::DoNotOptimize(j.data());
  }
  state.counters["bytes"] = double(bytes);
}
BENCHMARK(BM_MonitorSceneJson)->Unit(benchmark::kMicrosecond);

void BM_MonitorMetricsJson(benchmark::State& state) {
  const Stream& s = MakeStream(7);
  std::vector<eval::EpisodeResult> out;
  if (!eval::ReplayRecordBuffer(s.bytes, eval::ReplayOptions(), &out, nullptr).ok()) std::abort();
  eval::MonitorState m;
  for (const auto& r : out) m.OnEpisodeEnd(r);
  for (auto _ : state) benchmark::DoNotOptimize(m.MetricsJson());
}
BENCHMARK(BM_MonitorMetricsJson)->Unit(benchmark::kMicrosecond);

// Reading a result.json back (navsafe-eval compare / report), and the
// persisted episode lines (a restarted evaluator reloads them): 100 episodes.
void BM_ResultJsonRead(benchmark::State& state) {
  const Stream& s = MakeStream(7);
  std::vector<eval::EpisodeResult> out;
  if (!eval::ReplayRecordBuffer(s.bytes, eval::ReplayOptions(), &out, nullptr).ok()) std::abort();
  eval::Aggregator agg;
  for (const auto& r : out) agg.Add(r);
  const std::string text = eval::AggregateJson(agg.Compute());
  for (auto _ : state) {
    eval::JsonValue j;
    eval::AggregateResult back;
    if (!eval::ParseJson(text, &j).ok() || !eval::AggregateFromJson(j, "bench", &back).ok())
      std::abort();
    benchmark::DoNotOptimize(back.episodes);
  }
  state.SetBytesProcessed(state.iterations() * int64_t(text.size()));
}
BENCHMARK(BM_ResultJsonRead)->Unit(benchmark::kMicrosecond);

void BM_EpisodeLinesRead(benchmark::State& state) {
  const Stream& s = MakeStream(7);
  std::vector<eval::EpisodeResult> out;
  if (!eval::ReplayRecordBuffer(s.bytes, eval::ReplayOptions(), &out, nullptr).ok()) std::abort();
  std::vector<std::string> lines;
  int64_t bytes = 0;
  for (const auto& r : out) {
    lines.push_back(eval::EpisodeJsonLine(r));
    bytes += int64_t(lines.back().size());
  }
  for (auto _ : state) {
    for (const std::string& l : lines) {
      eval::JsonValue j;
      eval::EpisodeResult r;
      if (!eval::ParseJson(l, &j).ok() || !eval::EpisodeFromJson(j, &r).ok()) std::abort();
      benchmark::DoNotOptimize(r.seed);
    }
  }
  state.SetItemsProcessed(state.iterations() * int64_t(lines.size()));
  state.SetBytesProcessed(state.iterations() * bytes);
}
BENCHMARK(BM_EpisodeLinesRead)->Unit(benchmark::kMicrosecond);

}  // namespace
