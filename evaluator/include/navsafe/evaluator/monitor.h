// Live monitoring: a loopback HTTP endpoint (cpp-httplib) with
//   /metrics  Prometheus text format (episodes by outcome, success /
//             collision / timeout rates, zone time per class, min distance
//             per class, samples and steps/s per server, rejected samples);
//   /         a live page: the scene of one env (robot, humans coloured by
//             class, their static and dynamic zones, the scan) and rolling
//             metrics, fed by
//   /events   server-sent events ("scene" at up to scene_hz, "metrics" 1 Hz).
// MonitorState holds the numbers and is usable without HTTP (tests, the
// evaluator's own summaries); Monitor serves it.
// Thread-safety: every public method of both classes is thread-safe; the
// On* feeds are cheap (a mutex, counters; the scene is copied at most
// scene_hz times per second).
#pragma once

#include <atomic>
#include <condition_variable>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "navsafe/common/status.h"
#include "navsafe/evaluator/episode.h"

namespace navsafe {
namespace eval {

struct MonitorConfig {
  std::string bind_address = "127.0.0.1";  // loopback by default
  int port = 0;                            // 0 = an ephemeral port
  int max_event_clients = 4;               // concurrent /events streams
  double scene_hz = 10.0;                  // scene updates per second
  int rolling_episodes = 100;              // window of the rolling rates
  double rate_window_s = 5.0;              // steps/s averaging window
  // Clock [s]; default a steady clock. Tests inject their own.
  std::function<double()> now;
};

class MonitorState {
 public:
  explicit MonitorState(MonitorConfig cfg = MonitorConfig());

  void OnEpisodeStart(const EpisodeKey& key, const EpisodeInfo& info);
  // One accepted (or gap) sample of an episode; `scan` in the sample is used
  // for the scene when present.
  void OnSample(const EpisodeKey& key, const WorldSample& s);
  void OnEpisodeEnd(const EpisodeResult& r);
  // A scan for the scene (from another topic than the world state): used
  // when (server, env) is the focused env. Cheap to call for others.
  void OnScan(const std::string& server, uint32_t env, const float* ranges, size_t n,
              double first_beam_rad);
  // Whether (server, env) is the env the scene follows (to skip decoding
  // scans of the others).
  bool IsFocus(const std::string& server, uint32_t env) const;
  // A sample dropped before or inside an episode, by reason
  // ("malformed", "duplicate", "unknown_episode", "foreign", ...).
  void OnRejected(const std::string& server, const std::string& reason, int64_t n = 1);
  // The number of episodes currently open (set by the evaluator).
  void SetOpenEpisodes(int64_t n);

  std::string PrometheusText() const;
  // JSON of the rolling metrics (the page's "metrics" event).
  std::string MetricsJson() const;
  // JSON of the focused env's latest scene, "" when none yet. `version`
  // increases with every new scene.
  std::string SceneJson(uint64_t* version) const;
  uint64_t scene_version() const;

  double Now() const { return cfg_.now(); }
  const MonitorConfig& config() const { return cfg_; }

 private:
  struct ServerStats {
    int64_t samples = 0;
    std::deque<std::pair<double, int64_t>> history;  // (time, samples) snapshots
  };
  struct ClassSums {
    int64_t episodes = 0;
    double min_dist_sum = 0.0;
    double hs = 0.0, hd = 0.0, as = 0.0, ad = 0.0;  // seconds, summed
  };
  double StepsPerSecond(const ServerStats& s, double now) const;

  MonitorConfig cfg_;
  mutable std::mutex mu_;
  std::map<std::string, ServerStats> servers_;
  std::map<std::pair<std::string, std::string>, int64_t> rejected_;  // (server, reason)
  std::map<std::string, int64_t> outcomes_;                          // complete episodes by outcome
  int64_t incomplete_ = 0;
  int64_t laser_only_ = 0, geometry_only_ = 0;
  // Collisions by what they hit ("static" or a class name) and driver
  // ("robot", "pedestrian"; "" for static geometry).
  std::map<std::pair<std::string, std::string>, int64_t> collisions_;
  int64_t open_ = 0;
  std::vector<std::string> class_order_;
  std::map<std::string, ClassSums> classes_;
  std::deque<Outcome> rolling_;  // last outcomes of complete episodes
  // Scene of the focused env.
  std::map<EpisodeKey, EpisodeInfo> infos_;
  bool has_focus_ = false;
  EpisodeKey focus_;
  double focus_last_t_ = -1e30;
  double scene_last_t_ = -1e30;
  WorldSample scene_;
  EpisodeInfo scene_info_;
  EpisodeKey scene_key_;
  uint64_t scene_version_ = 0;
};

class Monitor {
 public:
  explicit Monitor(MonitorConfig cfg = MonitorConfig());
  ~Monitor();
  Monitor(const Monitor&) = delete;
  Monitor& operator=(const Monitor&) = delete;

  // Binds and serves on a background thread. Errors name the address.
  Status Start();
  // Stops serving; closes event streams; idempotent.
  void Stop();
  int port() const { return port_; }
  std::string url() const;

  MonitorState& state() { return *state_; }

 private:
  struct Impl;
  MonitorConfig cfg_;
  std::unique_ptr<MonitorState> state_;
  std::unique_ptr<Impl> impl_;
  int port_ = 0;
};

// The live page (HTML + a small script reading /events, or polling
// /scene.json and /metrics.json when the event stream fails).
const char* LivePageHtml();

}  // namespace eval
}  // namespace navsafe
