// Helpers shared by the evaluator tests: run real Env episodes with a
// straight-to-goal controller, recording them and/or feeding samples.
#pragma once

#include <stdlib.h>

#include <cmath>
#include <functional>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include <google/protobuf/util/delimited_message_util.h>

#include "navsafe/common/env.h"
#include "navsafe/common/model.h"
#include "navsafe/common/record.h"
#include "navsafe/common/scenario.h"

namespace navsafe {
namespace eval {
namespace testutil {

// A fresh directory /tmp/<prefix>_XXXXXX ("/tmp" if none can be made).
inline std::string MakeTempDir(const std::string& prefix) {
  std::string tmpl = "/tmp/" + prefix + "_XXXXXX";
  const char* d = mkdtemp(tmpl.data());
  return d ? d : "/tmp";
}

inline std::string SourcePath(const std::string& rel) {
  return std::string(NAVSAFE_SOURCE_DIR) + "/" + rel;
}

inline std::shared_ptr<Model> LoadProfile(const std::string& name) {
  auto m = std::make_shared<Model>();
  Status st = LoadModel(SourcePath("configs/profiles/" + name + ".pbtxt"), m.get());
  if (!st.ok()) throw std::runtime_error(st.ToString());
  return m;
}

// Turn towards the goal, drive when roughly facing it.
inline Action StraightToGoal(const Env& env) {
  const WorldState& s = env.state();
  const Vec2 g = s.goal - s.robot.pos;
  const double phi = std::remainder(std::atan2(g.y, g.x) - s.robot.theta_rad, 2 * M_PI);
  Action a;
  a.w_radps = 2.0 * phi;
  a.v_mps = env.model().cfg.robot().v_max_mps() * std::max(0.0, std::cos(phi));
  return a;
}

// Runs `episodes` benchmark episodes (SPEC §8 set), calling `on_reset` after
// each reset, `on_step` after each step and `on_end` at the end; and
// appends the record entries to `record_bytes` (when not null) exactly as
// RecordWriter writes them.
inline void RunEpisodes(const std::shared_ptr<Model>& model, int episodes, uint64_t base_seed,
                        const std::function<void(const Env&)>& on_reset,
                        const std::function<void(const Env&, const StepInfo&)>& on_step,
                        const std::function<void(const Env&, const StepInfo&)>& on_end,
                        std::string* record_bytes) {
  std::shared_ptr<const StaticWorld> world;
  if (!BuildConfigWorld(*model, &world).ok()) throw std::runtime_error("world");
  Env env(model);
  env.SetEvaluationMode(true);
  std::ostringstream rec;
  auto write = [&rec](const record::RecordEntry& e) {
    google::protobuf::util::SerializeDelimitedToOstream(e, &rec);
  };
  for (int e = 0; e < episodes; ++e) {
    const uint64_t seed = EpisodeSeed(SeedStream::kEvaluation, base_seed, uint64_t(e));
    auto sc = std::make_shared<Scenario>();
    if (!GenerateBenchmarkScenario(*model, world, PaperBenchmarkSet(), seed, sc.get()).ok())
      throw std::runtime_error("scenario");
    if (!env.Reset(sc, seed, uint64_t(e)).ok()) throw std::runtime_error("reset");
    if (on_reset) on_reset(env);
    if (record_bytes) {
      record::RecordEntry h;
      auto* hh = h.mutable_header();
      hh->set_seed(seed);
      hh->set_episode_id(uint64_t(e));
      hh->set_scenario(sc->name);
      hh->set_goal_x(float(env.state().goal.x));
      hh->set_goal_y(float(env.state().goal.y));
      hh->set_dt(float(model->cfg.world().dt_s()));
      hh->set_robot_radius(float(model->cfg.robot().radius_m()));
      for (const auto& c : model->classes) hh->add_class_names(c.name);
      write(h);
      record::RecordEntry s;
      *s.mutable_step() = MakeStepRecord(env, nullptr);
      write(s);
    }
    StepInfo info;
    do {
      info = env.Step(StraightToGoal(env));
      if (on_step) on_step(env, info);
      if (record_bytes) {
        record::RecordEntry s;
        *s.mutable_step() = MakeStepRecord(env, &info);
        write(s);
      }
    } while (!info.done);
    if (on_end) on_end(env, info);
    if (record_bytes) {
      record::RecordEntry f;
      f.mutable_footer()->set_outcome(int32_t(info.outcome));
      f.mutable_footer()->set_steps(env.state().step);
      f.mutable_footer()->set_path_length(float(env.state().path_length_m));
      write(f);
    }
  }
  if (record_bytes) *record_bytes += rec.str();
}

// Runs the given scenario files with the straight planner at `v_scale` ×
// v_max and writes them with the real RecordWriter to `record_path`.
inline void RecordScenarios(const std::shared_ptr<Model>& model,
                            const std::vector<std::string>& scenario_files, double v_scale,
                            const std::string& record_path) {
  RecordWriter w;
  if (!w.Open(record_path).ok()) throw std::runtime_error("open " + record_path);
  Env env(model);
  env.SetEvaluationMode(true);
  uint64_t id = 0;
  for (const std::string& f : scenario_files) {
    auto sc = std::make_shared<Scenario>();
    Status st = LoadScenarioFile(*model, f, sc.get());
    if (!st.ok()) throw std::runtime_error(st.ToString());
    if (!env.Reset(sc, 1000 + id, id).ok()) throw std::runtime_error("reset");
    ++id;
    if (!w.BeginEpisode(env).ok()) throw std::runtime_error("begin");
    StepInfo info;
    do {
      Action a = StraightToGoal(env);
      a.v_mps *= v_scale;
      info = env.Step(a);
      if (!w.AddStep(env, info).ok()) throw std::runtime_error("step");
    } while (!info.done);
    if (!w.EndEpisode(info.outcome, env.state().step, env.state().path_length_m).ok())
      throw std::runtime_error("end");
  }
  w.Close();
}

inline std::vector<std::string> QualitativeScenarioFiles() {
  std::vector<std::string> v;
  for (const char* n : {"side_3", "side_6", "side_9", "front_3", "front_6", "front_9"})
    v.push_back(SourcePath(std::string("configs/scenarios/") + n + ".json"));
  return v;
}

}  // namespace testutil
}  // namespace eval
}  // namespace navsafe
