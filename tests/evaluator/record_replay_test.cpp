// Record replay and the in-process path against the simulation's own
// per-step ground truth (env.derived()): the evaluator's per-class minimum
// distances and zone human-steps equal what the env computed, whether fed
// in-process or from a recorded stream.
#include "navsafe/evaluator/record_replay.h"

#include <gtest/gtest.h>

#include <limits>
#include <map>

#include "eval_test_util.h"
#include "navsafe/evaluator/env_adapter.h"

namespace navsafe {
namespace eval {
namespace {

struct Truth {
  std::vector<double> min_d;
  std::vector<int64_t> hs, hd, as, ad;
  std::vector<bool> present;
  Outcome outcome = Outcome::kRunning;
  int steps = 0;
  double path = 0.0;
};

void Observe(const Env& env, Truth* t) {
  const size_t nc = env.model().classes.size();
  if (t->min_d.empty()) {
    t->min_d.assign(nc, 1e30);
    t->hs.assign(nc, 0);
    t->hd.assign(nc, 0);
    t->as.assign(nc, 0);
    t->ad.assign(nc, 0);
    t->present.assign(nc, false);
  }
  std::vector<bool> anys(nc, false), anyd(nc, false);
  const auto& d = env.derived();
  for (size_t i = 0; i < env.state().humans.size(); ++i) {
    const int c = env.state().humans[i].class_index;
    t->present[size_t(c)] = true;
    t->min_d[size_t(c)] = std::min(t->min_d[size_t(c)], d[i].d_ah_m);
    if (env.state().step >= 1) {
      t->hs[size_t(c)] += d[i].in_static;
      t->hd[size_t(c)] += d[i].in_dynamic;
      anys[size_t(c)] = anys[size_t(c)] || d[i].in_static;
      anyd[size_t(c)] = anyd[size_t(c)] || d[i].in_dynamic;
    }
  }
  for (size_t c = 0; c < nc; ++c) {
    t->as[c] += anys[c];
    t->ad[c] += anyd[c];
  }
}

TEST(RecordReplay, InProcessAndReplayMatchTheSimulationsGroundTruth) {
  auto model = testutil::LoadProfile("table1");
  const int kEpisodes = 12;
  std::vector<Truth> truth(kEpisodes);
  std::vector<EpisodeResult> inproc;
  EpisodeAccumulator acc;
  WorldSample sample;
  int ep = 0;
  std::string bytes;
  testutil::RunEpisodes(
      model, kEpisodes, 77,
      [&](const Env& env) {
        ASSERT_TRUE(acc.Start({"inproc", 0, env.state().episode_id}, InfoFromEnv(env)).ok());
        SampleFromEnv(env, nullptr, false, &sample);
        EXPECT_EQ(acc.Add(sample), SampleVerdict::kAccepted);
        Observe(env, &truth[size_t(ep)]);
      },
      [&](const Env& env, const StepInfo& info) {
        SampleFromEnv(env, &info, false, &sample);
        EXPECT_EQ(acc.Add(sample), SampleVerdict::kAccepted);
        Observe(env, &truth[size_t(ep)]);
      },
      [&](const Env& env, const StepInfo& info) {
        Truth& t = truth[size_t(ep)];
        t.outcome = info.outcome;
        t.steps = env.state().step;
        t.path = env.state().path_length_m;
        EpisodeEnd end;
        end.outcome = info.outcome;
        end.steps = env.state().step;
        inproc.push_back(acc.End(end));
        ++ep;
      },
      &bytes);
  ASSERT_EQ(inproc.size(), size_t(kEpisodes));

  ReplayOptions opt;
  opt.source = "rec";
  opt.class_static_zone_m = ClassStaticZones(*model);
  opt.zones = ZoneParamsFromModel(*model);
  std::vector<EpisodeResult> replay;
  ReplayStats st;
  ASSERT_TRUE(ReplayRecordBuffer(bytes, opt, &replay, &st).ok());
  ASSERT_EQ(replay.size(), size_t(kEpisodes));
  EXPECT_EQ(st.rejected, 0);
  EXPECT_FALSE(st.read.truncated);

  int outcomes_seen[6] = {0};
  for (int e = 0; e < kEpisodes; ++e) {
    const Truth& t = truth[size_t(e)];
    for (const EpisodeResult* r : {&inproc[size_t(e)], &replay[size_t(e)]}) {
      const bool from_record = r == &replay[size_t(e)];
      const double tol = from_record ? 2e-4 : 1e-9;  // records store floats
      ASSERT_TRUE(r->complete) << r->incomplete_reason;
      EXPECT_EQ(r->outcome, t.outcome);
      EXPECT_EQ(r->steps, t.steps);
      EXPECT_NEAR(r->path_length_m, t.path, from_record ? 1e-3 : 1e-9);
      for (size_t c = 0; c < t.min_d.size(); ++c) {
        ASSERT_EQ(r->classes[c].present, t.present[c]);
        if (!t.present[c]) continue;
        EXPECT_NEAR(r->classes[c].min_dist_m, t.min_d[c], tol);
        // In-process: our own zone geometry equals the env's flags exactly.
        if (!from_record) {
          EXPECT_EQ(r->classes[c].human_steps_static, t.hs[c]);
          EXPECT_EQ(r->classes[c].human_steps_dynamic, t.hd[c]);
          EXPECT_EQ(r->classes[c].any_steps_static, t.as[c]);
          EXPECT_EQ(r->classes[c].any_steps_dynamic, t.ad[c]);
        } else {
          EXPECT_NEAR(double(r->classes[c].human_steps_static), double(t.hs[c]), 1.0);
          EXPECT_NEAR(double(r->classes[c].human_steps_dynamic), double(t.hd[c]), 1.0);
        }
      }
      if (!from_record) {
        EXPECT_EQ(r->zone_flag_mismatches, 0);
      }
    }
    ++outcomes_seen[int(t.outcome)];
  }
  // The straight planner among 7 humans must meet more than one outcome.
  EXPECT_GT(outcomes_seen[int(Outcome::kSuccess)] + outcomes_seen[int(Outcome::kCollision)], 0);
}

TEST(RecordReplay, TruncatedTailAndOrphansAreNotFatal) {
  auto model = testutil::LoadProfile("table1");
  std::string bytes;
  testutil::RunEpisodes(model, 2, 5, nullptr, nullptr, nullptr, &bytes);
  // An orphan step before the first header.
  record::RecordEntry orphan;
  orphan.mutable_step()->set_step(3);
  std::string prefix;
  {
    std::ostringstream o;
    google::protobuf::util::SerializeDelimitedToOstream(orphan, &o);
    prefix = o.str();
  }
  const std::string cut = prefix + bytes.substr(0, bytes.size() - 7);  // lose the footer
  std::vector<EpisodeResult> out;
  ReplayStats st;
  ReplayOptions opt;
  ASSERT_TRUE(ReplayRecordBuffer(cut, opt, &out, &st).ok());
  ASSERT_EQ(out.size(), 2u);
  EXPECT_TRUE(out[0].complete) << out[0].incomplete_reason;
  EXPECT_FALSE(out[1].complete);
  EXPECT_EQ(out[1].outcome, Outcome::kAborted);
  EXPECT_TRUE(st.read.truncated);
  EXPECT_EQ(st.read.orphan_entries, 1);

  EXPECT_EQ(ReplayRecordFile("/nonexistent/x.navrec", opt, &out, &st).code(), Status::kNotFound);
}

TEST(RecordReplay, MalformedStepRecordsAreRejected) {
  record::EpisodeHeader h;
  h.set_dt(0.1f);
  h.set_robot_radius(0.3f);
  h.add_class_names("adult");
  record::StepRecord ok;
  ok.set_step(0);
  auto* hu = ok.add_humans();
  hu->set_class_id(0);
  hu->set_x(1);
  hu->set_y(1);
  hu->set_radius(0.3f);
  record::StepRecord bad = ok;
  bad.set_step(1);
  bad.mutable_humans(0)->set_class_id(5);  // no such class
  record::StepRecord nan = ok;
  nan.set_step(1);
  nan.set_robot_x(std::numeric_limits<float>::quiet_NaN());
  record::StepRecord nostep = ok;
  nostep.clear_step();
  record::StepRecord good1 = ok;
  good1.set_step(1);
  std::ostringstream o;
  auto w = [&o](const record::RecordEntry& e) {
    google::protobuf::util::SerializeDelimitedToOstream(e, &o);
  };
  record::RecordEntry e;
  *e.mutable_header() = h;
  w(e);
  for (const auto* s : {&ok, &bad, &nan, &nostep, &good1}) {
    record::RecordEntry x;
    *x.mutable_step() = *s;
    w(x);
  }
  record::RecordEntry f;
  f.mutable_footer()->set_outcome(3);
  f.mutable_footer()->set_steps(1);
  w(f);
  std::vector<EpisodeResult> out;
  ReplayStats st;
  ASSERT_TRUE(ReplayRecordBuffer(o.str(), ReplayOptions(), &out, &st).ok());
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(st.rejected, 3);
  EXPECT_EQ(out[0].malformed, 3);
  EXPECT_TRUE(out[0].complete) << out[0].incomplete_reason;
  EXPECT_EQ(out[0].outcome, Outcome::kTimeout);
}

}  // namespace
}  // namespace eval
}  // namespace navsafe
