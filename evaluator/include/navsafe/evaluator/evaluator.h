// Evaluator: the session around the metrics. It routes episode starts,
// world-state samples and episode ends of any number of servers, envs and
// concurrent episodes to EpisodeAccumulators, tolerating what a pub/sub
// transport does (docs/evaluation.md):
//  * topics are not ordered against each other: samples that arrive before
//    their episode's start are buffered (bounded, for orphan_ttl_s); an end
//    that arrives before the episode's last samples waits end_grace_s for
//    them, then the episode is finalised (incomplete if they never came);
//  * late samples (after the episode was finalised), duplicates, malformed
//    samples and ends of unknown episodes are counted by reason and dropped;
//  * a lost server aborts its open episodes (incomplete: neither success
//    nor collision);
//  * finished episodes are appended to a JSON-lines file (persist_path); a
//    restarted evaluator reloads it and ignores events of episodes it has
//    already finalised, so nothing is counted twice.
// Thread-safe: every method takes an internal mutex (DDS listener threads
// call the On* methods directly; they only hand data over and do cheap
// bookkeeping). Times are caller-supplied seconds of a monotonic clock.
#pragma once

#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <string>
#include <unordered_set>
#include <vector>

#include "navsafe/common/status.h"
#include "navsafe/evaluator/aggregate.h"
#include "navsafe/evaluator/episode.h"
#include "navsafe/evaluator/monitor.h"

namespace navsafe {
namespace eval {

struct EvaluatorConfig {
  MetricsConfig metrics;
  AggregateConfig aggregate;
  double end_grace_s = 2.0;             // wait for samples after an end event
  double orphan_ttl_s = 5.0;            // keep samples without a start this long
  int max_buffered_per_episode = 4096;  // samples held before the start arrives
  std::string persist_path;             // JSON lines of finished episodes; "" = none
};

struct EvaluatorCounters {
  int64_t episodes_started = 0;
  int64_t episodes_finished = 0;
  int64_t episodes_aborted = 0;
  int64_t samples_accepted = 0;
  // Dropped input by reason. Sample reasons: late, duplicate, malformed,
  // buffer_full, unknown_episode, orphan_of_lost_server and the adapter's;
  // event reasons start with "event_".
  std::map<std::string, int64_t> rejected;
  int64_t resumed_episodes = 0;  // loaded from persist_path
  int64_t persisted_bad_lines = 0;
};

class Evaluator {
 public:
  explicit Evaluator(EvaluatorConfig cfg);

  // Validates the config and reloads persisted episodes. Call once, first.
  Status Open();

  void OnEpisodeStart(const EpisodeKey& key, const EpisodeInfo& info, double now);
  void OnSample(const EpisodeKey& key, const WorldSample& s, double now);
  void OnEpisodeEnd(const EpisodeKey& key, const EpisodeEnd& end, double now);
  // A sample that could not even be attributed to an episode (undecodable,
  // foreign server, bad identity).
  void OnRejected(const std::string& server, const std::string& reason, int64_t n = 1);
  // Every open episode of `server` (all its instances when `server` is a
  // prefix ending in '@') is aborted.
  void OnServerLost(const std::string& server, const std::string& why, double now);
  // Finalises ends whose grace expired and drops stale orphan samples.
  void Poll(double now);
  // Finalises everything (shutdown): pending ends as they are, open episodes
  // aborted with `why`.
  void Flush(const std::string& why, double now);

  // Called (under no lock) for every finalised episode.
  void SetResultCallback(std::function<void(const EpisodeResult&)> cb);
  // Optional live monitor fed with starts, samples, ends and rejections.
  void SetMonitor(MonitorState* m);

  bool IsFinalised(const EpisodeKey& key) const;
  // The largest episode id seen (open or finalised) of env `env` of the
  // server instance `server_key` (EpisodeKey::server); -1: none. A RESET
  // sent now starts an episode with a larger id.
  int64_t LatestEpisode(const std::string& server_key, uint32_t env) const;
  int64_t open_episodes() const;
  std::vector<EpisodeResult> Episodes() const;
  AggregateResult Aggregate() const;
  EvaluatorCounters counters() const;
  // The first failed append to persist_path (a full disk, a removed
  // directory): the episode stays in memory, but a run that was asked to
  // persist should stop with this error (navsafe-eval does). Ok: none.
  Status persist_status() const;

 private:
  struct Open_ {
    std::unique_ptr<EpisodeAccumulator> acc;
    bool has_start = false;
    std::vector<WorldSample> buffered;  // before the start
    double first_seen = 0.0;
    bool end_pending = false;
    EpisodeEnd end;
    double end_deadline = 0.0;
  };
  void Reject(const std::string& server, const std::string& reason, int64_t n = 1);
  void Feed(const EpisodeKey& key, Open_* o, const WorldSample& s);
  // Moves a finished result out (persist, aggregate, callback list).
  void Finalise(const EpisodeKey& key, const EpisodeResult& r, std::vector<EpisodeResult>* notify);
  void Notify(const std::vector<EpisodeResult>& done);

  EvaluatorConfig cfg_;
  mutable std::mutex mu_;
  std::map<EpisodeKey, Open_> open_;
  std::unordered_set<EpisodeKey, EpisodeKeyHash> finalised_;  // checked per sample
  std::vector<EpisodeResult> results_;
  EvaluatorCounters counters_;
  Status persist_status_;
  std::function<void(const EpisodeResult&)> on_result_;
  MonitorState* monitor_ = nullptr;
};

}  // namespace eval
}  // namespace navsafe
