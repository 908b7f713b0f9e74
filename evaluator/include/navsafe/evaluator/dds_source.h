// DdsSource: the evaluator's DDS adapter. Subscribes, in one experiment
// partition, to the server status (which servers exist, their dt, robot
// radius, class names, scan layout; heartbeats), and in every server's data
// partition ("<experiment>/*", or the listed servers only) to the world
// states and the episode events, optionally to the observations (the scan of
// the env the live page follows). World states come from the batch topic
// (one sample per server round, RELIABLE: the default, and what keeps a live
// evaluator cheap beside training) or from the per-env topic. Samples are converted to the plain
// evaluator types and handed to an Evaluator; nothing else happens on the
// DDS threads.
//
// QoS: the profiles of configs/qos/navsafe_qos.xml (kQosWorldBatchReader or
// kQosWorldStateReader, kQosEpisodeEventReader, kQosStatusReader); a missing
// batch (batch_seq gap) is counted in world_batch_gaps. The per-env reader's
// history is deepened to world_history_depth per env (so a burst is not
// overwritten before it is taken) and, with world_reliable, its reliability
// set to RELIABLE — which only matches servers whose world-state writer is
// RELIABLE too. Whatever is lost shows up as a gap: the episode is then
// incomplete, never silently wrong.
//
// Episode keys: server = "<server_id>@<instance hex>", so a restarted server
// (new instance, episode ids from 0 again) never collides with its former
// self. A server whose heartbeat stops (heartbeat_timeout_s), whose
// participant leaves, or that restarts has its open episodes aborted.
// Thread-safety: Poll() from one thread; the rest is internal.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "navsafe/common/status.h"
#include "navsafe/evaluator/evaluator.h"
#include "navsafe/evaluator/monitor.h"
#include "navsafe/idl/dds_setup.h"

namespace navsafe {
namespace eval {

struct DdsSourceOptions {
  dds::DdsOptions dds;
  bool apply_environment = true;     // NAVSAFE_* variables override `dds`
  std::vector<std::string> servers;  // empty: every server of the partition
  enum class WorldTopic { kBatch, kPerEnv };
  WorldTopic world_topic = WorldTopic::kBatch;
  int world_history_depth = 512;     // per-env topic: world-state samples kept per env
  bool world_reliable = false;       // per-env topic: RELIABLE world-state reader
  bool scans = false;                // subscribe to observations for the scene's scan
  double heartbeat_timeout_s = 5.0;  // no status for this long: server lost
  double lost_grace_s = 1.0;         // let in-flight samples land before aborting
  // Own-zone check (by class name: applied when the server's class names
  // match) and static geometry for geometric contact.
  std::vector<std::pair<std::string, double>> class_static_zone_m;
  ZoneParams zones;
  std::vector<Segment> walls;
};

struct DdsServerView {
  std::string server_id;
  uint64_t instance = 0;
  bool alive = false;
  std::string key;  // EpisodeKey::server of its episodes
  double dt_s = 0.0;
  uint32_t num_envs = 0;
  std::vector<std::string> class_names;
  int32_t benchmark_set = 0;     // ServerStatus.benchmark_set: 0 paper, 1 hard, 2 crossing
  uint64_t env_fingerprint = 0;  // ServerStatus.env_fingerprint (0: not reported)
};

struct DdsSourceStats {
  int64_t world_samples = 0;     // world states (per-env samples or batch rows)
  int64_t world_batches = 0;     // batch samples
  int64_t world_batch_gaps = 0;  // batches never received (batch_seq gaps)
  int64_t episode_events = 0;
  int64_t status_samples = 0;
  int64_t observations = 0;
  int64_t filtered = 0;   // samples of servers not listed in `servers`
  int64_t malformed = 0;  // batch rows of another server than their batch; samples whose
                          // server id breaks dds::ValidateServerId (dropped)
  int64_t servers_lost = 0;
};

class DdsSource {
 public:
  // `ev` (and `monitor`, may be null) must outlive the source.
  static Status Create(const DdsSourceOptions& opt, Evaluator* ev, MonitorState* monitor,
                       std::unique_ptr<DdsSource>* out);
  ~DdsSource();
  DdsSource(const DdsSource&) = delete;
  DdsSource& operator=(const DdsSource&) = delete;

  // Housekeeping, every ~100 ms: lost servers, the evaluator's Poll().
  void Poll();
  // Servers seen so far.
  std::vector<DdsServerView> Servers() const;
  // Replaces the options' own-zone table, zone parameters and walls (an env
  // config that arrived after Create, e.g. the server's): episodes that
  // start from now on are judged with them. Thread-safe.
  void SetEnvProfile(std::vector<std::pair<std::string, double>> class_static_zone_m,
                     const ZoneParams& zones, std::vector<Segment> walls);
  DdsSourceStats stats() const;
  // Seconds on the monotonic clock the evaluator is fed with.
  static double Now();

  class Impl;

 private:
  explicit DdsSource(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace eval
}  // namespace navsafe
