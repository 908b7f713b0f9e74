#include "navsafe/evaluator/evaluator.h"

#include <algorithm>

#include "navsafe/evaluator/results_io.h"

namespace navsafe {
namespace eval {

Evaluator::Evaluator(EvaluatorConfig cfg) : cfg_(std::move(cfg)) {}

Status Evaluator::Open() {
  NAVSAFE_RETURN_IF_ERROR(ValidateMetricsConfig(cfg_.metrics));
  if (!(cfg_.end_grace_s >= 0.0) || !(cfg_.orphan_ttl_s >= 0.0))
    return Status::InvalidArgument("evaluator: end_grace_s and orphan_ttl_s must be >= 0");
  if (cfg_.max_buffered_per_episode < 0)
    return Status::InvalidArgument("evaluator: max_buffered_per_episode must be >= 0");
  if (cfg_.persist_path.empty()) return Status::Ok();
  std::vector<EpisodeResult> loaded;
  int64_t bad = 0;
  NAVSAFE_RETURN_IF_ERROR(LoadEpisodeLines(cfg_.persist_path, &loaded, &bad));
  std::lock_guard<std::mutex> l(mu_);
  counters_.persisted_bad_lines = bad;
  for (EpisodeResult& r : loaded) {
    if (finalised_.count(r.key)) continue;  // a duplicate line: count once
    finalised_.insert(r.key);
    results_.push_back(std::move(r));
    ++counters_.resumed_episodes;
  }
  return Status::Ok();
}

int64_t Evaluator::LatestEpisode(const std::string& server_key, uint32_t env) const {
  std::lock_guard<std::mutex> l(mu_);
  int64_t best = -1;
  for (const auto& kv : open_) {
    if (kv.first.server == server_key && kv.first.env == env)
      best = std::max(best, int64_t(kv.first.episode));
  }
  for (const EpisodeKey& k : finalised_) {
    if (k.server == server_key && k.env == env) best = std::max(best, int64_t(k.episode));
  }
  return best;
}

Status Evaluator::persist_status() const {
  std::lock_guard<std::mutex> l(mu_);
  return persist_status_;
}

void Evaluator::SetResultCallback(std::function<void(const EpisodeResult&)> cb) {
  std::lock_guard<std::mutex> l(mu_);
  on_result_ = std::move(cb);
}

void Evaluator::SetMonitor(MonitorState* m) {
  std::lock_guard<std::mutex> l(mu_);
  monitor_ = m;
  if (m)
    for (const EpisodeResult& r : results_) m->OnEpisodeEnd(r);
}

void Evaluator::Reject(const std::string& server, const std::string& reason, int64_t n) {
  counters_.rejected[reason] += n;
  if (monitor_) monitor_->OnRejected(server, reason, n);
}

void Evaluator::OnRejected(const std::string& server, const std::string& reason, int64_t n) {
  std::lock_guard<std::mutex> l(mu_);
  Reject(server, reason, n);
}

void Evaluator::Feed(const EpisodeKey& key, Open_* o, const WorldSample& s) {
  const SampleVerdict v = o->acc->Add(s);
  switch (v) {
    case SampleVerdict::kAccepted:
    case SampleVerdict::kGap:
      ++counters_.samples_accepted;
      if (monitor_) monitor_->OnSample(key, s);
      break;
    case SampleVerdict::kDuplicate:
      Reject(key.server, "duplicate");
      break;
    case SampleVerdict::kMalformed:
      Reject(key.server, "malformed");
      break;
    case SampleVerdict::kNotStarted:
      Reject(key.server, "late");
      break;
  }
}

void Evaluator::OnEpisodeStart(const EpisodeKey& key, const EpisodeInfo& info, double now) {
  std::vector<EpisodeResult> done;
  {
    std::lock_guard<std::mutex> l(mu_);
    if (finalised_.count(key)) {
      Reject(key.server, "event_start_of_finalised_episode");
      return;
    }
    Open_& o = open_[key];
    if (o.has_start) {
      Reject(key.server, "event_duplicate_start");
      return;
    }
    o.acc.reset(new EpisodeAccumulator(cfg_.metrics));
    const Status st = o.acc->Start(key, info);
    if (!st.ok()) {
      Reject(key.server, "event_bad_episode_info");
      open_.erase(key);
      return;
    }
    o.has_start = true;
    if (o.first_seen == 0.0) o.first_seen = now;
    ++counters_.episodes_started;
    if (monitor_) monitor_->OnEpisodeStart(key, info);
    // Samples that came before the start, in step order.
    std::stable_sort(o.buffered.begin(), o.buffered.end(),
                     [](const WorldSample& a, const WorldSample& b) { return a.step < b.step; });
    for (const WorldSample& s : o.buffered) Feed(key, &o, s);
    o.buffered.clear();
    o.buffered.shrink_to_fit();
    if (o.end_pending && o.acc->last_step() >= o.end.steps && o.end.steps >= 0)
      Finalise(key, o.acc->End(o.end), &done);
    if (monitor_) monitor_->SetOpenEpisodes(int64_t(open_.size()));
  }
  Notify(done);
}

void Evaluator::OnSample(const EpisodeKey& key, const WorldSample& s, double now) {
  std::vector<EpisodeResult> done;
  {
    std::lock_guard<std::mutex> l(mu_);
    if (finalised_.count(key)) {
      Reject(key.server, "late");
      return;
    }
    auto it = open_.find(key);
    if (it == open_.end()) {
      it = open_.emplace(key, Open_()).first;
      it->second.first_seen = now;
    }
    Open_& o = it->second;
    if (!o.has_start) {
      if (int(o.buffered.size()) >= cfg_.max_buffered_per_episode) {
        Reject(key.server, "buffer_full");
      } else {
        o.buffered.push_back(s);
      }
      return;
    }
    Feed(key, &o, s);
    // The end already came: finalise once its last step is in.
    if (o.end_pending && o.end.steps >= 0 && o.acc->last_step() >= o.end.steps)
      Finalise(key, o.acc->End(o.end), &done);
  }
  Notify(done);
}

void Evaluator::OnEpisodeEnd(const EpisodeKey& key, const EpisodeEnd& end, double now) {
  std::vector<EpisodeResult> done;
  {
    std::lock_guard<std::mutex> l(mu_);
    if (finalised_.count(key)) {
      Reject(key.server, "event_end_of_finalised_episode");
      return;
    }
    auto it = open_.find(key);
    if (it == open_.end()) {
      // An end we never saw begin (e.g. a TRANSIENT_LOCAL replay to a late
      // evaluator): nothing to judge.
      Reject(key.server, "event_end_of_unknown_episode");
      return;
    }
    Open_& o = it->second;
    if (o.end_pending) {
      Reject(key.server, "event_duplicate_end");
      return;
    }
    o.end_pending = true;
    o.end = end;
    o.end_deadline = now + cfg_.end_grace_s;
    if (o.has_start && (end.steps < 0 || o.acc->last_step() >= end.steps))
      Finalise(key, o.acc->End(end), &done);
  }
  Notify(done);
}

void Evaluator::OnServerLost(const std::string& server, const std::string& why, double now) {
  (void)now;
  std::vector<EpisodeResult> done;
  {
    std::lock_guard<std::mutex> l(mu_);
    const bool prefix = !server.empty() && server.back() == '@';
    std::vector<EpisodeKey> keys;
    for (const auto& kv : open_) {
      const std::string& s = kv.first.server;
      if (prefix ? s.compare(0, server.size(), server) == 0 : s == server) keys.push_back(kv.first);
    }
    for (const EpisodeKey& k : keys) {
      Open_& o = open_.at(k);
      if (!o.has_start) {
        Reject(k.server, "orphan_of_lost_server");
        open_.erase(k);
        continue;
      }
      ++counters_.episodes_aborted;
      Finalise(k, o.end_pending ? o.acc->End(o.end) : o.acc->Abort(why), &done);
    }
  }
  Notify(done);
}

void Evaluator::Poll(double now) {
  std::vector<EpisodeResult> done;
  {
    std::lock_guard<std::mutex> l(mu_);
    std::vector<EpisodeKey> keys;
    for (const auto& kv : open_) keys.push_back(kv.first);
    for (const EpisodeKey& k : keys) {
      Open_& o = open_.at(k);
      if (!o.has_start) {
        if (now - o.first_seen > cfg_.orphan_ttl_s) {
          for (size_t i = 0; i < o.buffered.size(); ++i) Reject(k.server, "unknown_episode");
          open_.erase(k);
        }
        continue;
      }
      if (o.end_pending && now >= o.end_deadline) Finalise(k, o.acc->End(o.end), &done);
    }
    if (monitor_) monitor_->SetOpenEpisodes(int64_t(open_.size()));
  }
  Notify(done);
}

void Evaluator::Flush(const std::string& why, double now) {
  (void)now;
  std::vector<EpisodeResult> done;
  {
    std::lock_guard<std::mutex> l(mu_);
    std::vector<EpisodeKey> keys;
    for (const auto& kv : open_) keys.push_back(kv.first);
    for (const EpisodeKey& k : keys) {
      Open_& o = open_.at(k);
      if (!o.has_start) {
        for (size_t i = 0; i < o.buffered.size(); ++i) Reject(k.server, "unknown_episode");
        open_.erase(k);
        continue;
      }
      if (!o.end_pending) ++counters_.episodes_aborted;
      Finalise(k, o.end_pending ? o.acc->End(o.end) : o.acc->Abort(why), &done);
    }
  }
  Notify(done);
}

void Evaluator::Finalise(const EpisodeKey& key, const EpisodeResult& r,
                         std::vector<EpisodeResult>* notify) {
  finalised_.insert(key);
  if (r.samples == 0) {
    // Nothing was observed (e.g. a start and end replayed from a server's
    // TRANSIENT_LOCAL history to a late evaluator): not a result.
    Reject(key.server, "event_episode_without_samples");
    open_.erase(key);
    if (monitor_) monitor_->SetOpenEpisodes(int64_t(open_.size()));
    return;
  }
  results_.push_back(r);
  ++counters_.episodes_finished;
  if (!cfg_.persist_path.empty()) {
    const Status st = AppendTextFile(cfg_.persist_path, EpisodeJsonLine(r));
    if (!st.ok()) {
      ++counters_.rejected["persist_failed"];
      if (persist_status_.ok()) persist_status_ = st;
    }
  }
  if (monitor_) monitor_->OnEpisodeEnd(r);
  notify->push_back(r);
  open_.erase(key);
  if (monitor_) monitor_->SetOpenEpisodes(int64_t(open_.size()));
}

void Evaluator::Notify(const std::vector<EpisodeResult>& done) {
  std::function<void(const EpisodeResult&)> cb;
  {
    std::lock_guard<std::mutex> l(mu_);
    cb = on_result_;
  }
  if (!cb) return;
  for (const EpisodeResult& r : done) cb(r);
}

bool Evaluator::IsFinalised(const EpisodeKey& key) const {
  std::lock_guard<std::mutex> l(mu_);
  return finalised_.count(key) != 0;
}

int64_t Evaluator::open_episodes() const {
  std::lock_guard<std::mutex> l(mu_);
  return int64_t(open_.size());
}

std::vector<EpisodeResult> Evaluator::Episodes() const {
  std::lock_guard<std::mutex> l(mu_);
  return results_;
}

AggregateResult Evaluator::Aggregate() const {
  std::vector<EpisodeResult> eps;
  EvaluatorCounters c;
  {
    std::lock_guard<std::mutex> l(mu_);
    eps = results_;
    c = counters_;
  }
  Aggregator agg(cfg_.aggregate);
  for (const EpisodeResult& r : eps) agg.Add(r);
  AggregateResult a = agg.Compute();
  int64_t rej = 0;
  for (const auto& kv : c.rejected)
    if (kv.first.rfind("event_", 0) != 0 && kv.first != "persist_failed") rej += kv.second;
  a.rejected_samples = rej;
  return a;
}

EvaluatorCounters Evaluator::counters() const {
  std::lock_guard<std::mutex> l(mu_);
  return counters_;
}

}  // namespace eval
}  // namespace navsafe
