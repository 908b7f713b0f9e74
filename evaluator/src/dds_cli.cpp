#include "navsafe/evaluator/dds_cli.h"

#include <sched.h>
#include <sys/resource.h>

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <limits>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <tuple>
#include <unordered_map>
#include <vector>

#include "navsafe/client/client.h"
#include "navsafe/common/child_process.h"
#include "navsafe/common/cli_app.h"
#include "navsafe/common/env_fingerprint.h"
#include "navsafe/common/file_io.h"
#include "navsafe/common/model.h"
#include "navsafe/common/progress.h"
#include "navsafe/common/scenario.h"
#include "navsafe/evaluator/dds_source.h"
#include "navsafe/evaluator/env_adapter.h"
#include "navsafe/evaluator/evaluator.h"
#include "navsafe/evaluator/monitor.h"
#include "navsafe/evaluator/results_io.h"
#include "navsafe/msg/protocol.h"

namespace navsafe {
namespace eval {

namespace {

// Options shared by live and benchmark.
struct Common {
  DdsSourceOptions src;
  AggregateConfig agg;
  std::string config;  // EnvConfig profile: own zones, walls
  // The env config the evaluator judges with (--config or a server's) and
  // its fingerprint (0: none).
  config::EnvConfig own_env;
  uint64_t own_fingerprint = 0;
  std::string out_dir = ".";
  std::string persist;  // episodes JSONL
  bool monitor = true;
  MonitorConfig mon;
  double duration_s = 0.0;  // 0 = until stopped
  // CPU priority of the evaluator's threads (set before any starts): live
  // mode yields the CPU to the training it watches. "idle" = SCHED_IDLE
  // (runs only on CPU time nothing else wants), "low" = nice 10.
  std::string priority = "normal";
};

std::vector<std::string> SplitList(const std::string& s, char sep) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  std::string p;
  while (std::getline(ss, p, sep))
    if (!p.empty()) out.push_back(p);
  return out;
}

// Whitespace-separated command line (no shell): argv for ChildProcess.
std::vector<std::string> Words(const std::string& s) {
  std::vector<std::string> v;
  std::stringstream ss(s);
  std::string w;
  while (ss >> w) v.push_back(w);
  return v;
}

// The options shared by live and benchmark.
void AddCommon(CLI::App* app, Common* c) {
  namespace cli = navsafe::cli;
  cli::AddParsed(
      app, {"--server-ids", {"--servers"}},
      [c](const std::string& v) {
        c->src.servers = SplitList(v, ',');
        return std::string();
      },
      "Only these servers (default: every server of the partition)", "ID,...");
  cli::AddInt(app, "--domain", &c->src.dds.domain_id, 0, 232, "DDS domain id")->default_str("");
  cli::AddString(app, "--partition", &c->src.dds.partition, "DDS partition", "P");
  cli::AddParsed(
      app, "--transport",
      [c](const std::string& v) {
        return dds::ParseTransport(v, &c->src.dds.transport).ok()
                   ? std::string()
                   : "--transport must be shm_udp, udp, loopback or discovery, not '" + v + "'";
      },
      "DDS transports", "shm_udp|udp|loopback|discovery");
  cli::AddParsed(
      app, "--world-topic",
      [c](const std::string& v) {
        if (v == "batch") {
          c->src.world_topic = DdsSourceOptions::WorldTopic::kBatch;
        } else if (v == "per-env") {
          c->src.world_topic = DdsSourceOptions::WorldTopic::kPerEnv;
        } else {
          return "--world-topic must be batch or per-env, not '" + v + "'";
        }
        return std::string();
      },
      "World states from navsafe/world_state_batch (default: one sample per server round) or "
      "navsafe/world_state",
      "batch|per-env");
  cli::AddFlag(app, "--reliable", &c->src.world_reliable,
               "Per-env topic: RELIABLE reader (needs RELIABLE writers)");
  cli::AddInt(app, "--history", &c->src.world_history_depth, 1, 100000,
              "Per-env topic: samples kept per env");
  app->add_flag_callback(
      "--no-scans", [c] { c->src.scans = false; },
      "Do not subscribe to observations (the live page's scan)");
  cli::AddChoice(app, "--priority", &c->priority, {"idle", "low", "normal"},
                 "CPU priority: idle = SCHED_IDLE, low = nice 10");
  cli::AddString(app, "--label", &c->agg.label, "Row label", "L");
  cli::AddChoice(app, "--variant", &c->agg.variant, {"raw", "sz", "dz"}, "The policy's variant");
  cli::AddString(app, {"--env", {"--config"}}, &c->config,
                 "Env profile (EnvConfig .pbtxt): own zones, walls", "PROFILE");
  cli::AddString(app, "--out-dir", &c->out_dir, "episodes.csv, result.json, table.md", "DIR");
  cli::AddString(app, "--persist", &c->persist,
                 "JSON lines of finished episodes; reloaded on restart", "FILE");
  cli::AddInt(app, "--port", &c->mon.port, 0, 65535,
              "Live page and /metrics port (0: any free port)");
  cli::AddString(app, "--bind", &c->mon.bind_address, "Live page address", "ADDR");
  app->add_flag_callback(
      "--no-monitor", [c] { c->monitor = false; }, "No live page");
  cli::AddDouble(app, "--heartbeat-timeout", &c->src.heartbeat_timeout_s, 0.01, 86400,
                 "A server silent this long is lost (seconds)");
  cli::AddDouble(app, "--duration", &c->duration_s, 0, 1e9, "Seconds to run (0: until stopped)");
}

Status ApplyModel(const Model& m, Common* c) {
  for (const PedClass& pc : m.classes)
    c->src.class_static_zone_m.emplace_back(pc.name, pc.static_zone_m);
  c->src.zones = ZoneParamsFromModel(m);
  std::shared_ptr<const StaticWorld> world;
  NAVSAFE_RETURN_IF_ERROR(BuildConfigWorld(m, &world));
  c->src.walls = world->segments();
  if (c->agg.profile.empty()) c->agg.profile = m.cfg.profile();
  return Status::Ok();
}

// A control-only client (it attaches to nothing) in the evaluator's domain.
Status ControlClient(const Common& c, std::unique_ptr<client::Client>* out) {
  client::ClientOptions co;
  co.dds = c.src.dds;
  co.apply_environment = c.src.apply_environment;
  co.client_id = "navsafe-eval-" + std::to_string(dds::RandomU64() % 1000000);
  return client::Client::Create(co, out);
}

// The env profile of --config (none given: TakeEnvFromServer later).
Status ApplyProfile(Common* c) {
  if (c->config.empty()) return Status::Ok();
  Model m;
  NAVSAFE_RETURN_IF_ERROR(LoadModel(c->config, &m));
  c->own_fingerprint = EnvFingerprint(m.cfg);
  c->own_env = m.cfg;
  return ApplyModel(m, c);
}

// `live` without --config: the env config of the first live server (the
// first --server when listed), fetched once the session runs (so that no
// episode start is missed while it comes), gives the own zones and walls of
// the episodes that start from then on (the live page's too). Returns true once done or given up;
// false while no server is there yet.
bool TakeEnvFromServer(Common* c, DdsSource* src, std::unique_ptr<client::Client>* ctl) {
  if (!c->config.empty()) return true;
  std::string id;
  for (const DdsServerView& v : src->Servers()) {
    if (!v.alive) continue;
    if (!c->src.servers.empty() && v.server_id != c->src.servers[0]) continue;
    id = v.server_id;
    break;
  }
  if (id.empty()) return false;
  Status st = *ctl ? Status::Ok() : ControlClient(*c, ctl);
  config::EnvConfig cfg;
  if (st.ok()) st = (*ctl)->WaitForServer(id, 5.0);
  if (st.ok()) st = (*ctl)->GetEnvConfig(id, 5.0, &cfg);
  Model m;
  if (st.ok()) st = BuildModel(cfg, "the env config of server '" + id + "'", &m);
  Common taken = *c;
  taken.src.class_static_zone_m.clear();
  if (st.ok()) st = ApplyModel(m, &taken);
  if (!st.ok()) {
    spdlog::warn(
        "no --config, and the env config of server '{}' is not usable ({}): no own "
        "zones or walls",
        id, st.ToString());
    return true;
  }
  src->SetEnvProfile(taken.src.class_static_zone_m, taken.src.zones, taken.src.walls);
  c->src.class_static_zone_m = taken.src.class_static_zone_m;
  c->src.zones = taken.src.zones;
  c->src.walls = taken.src.walls;
  if (c->agg.profile.empty()) c->agg.profile = m.cfg.profile();
  c->own_fingerprint = EnvFingerprint(m.cfg);
  c->own_env = m.cfg;
  spdlog::info(
      "env config taken from server '{}' (profile '{}', fingerprint {}): own zones and "
      "walls for the episodes that start from now on",
      id, m.cfg.profile(), FingerprintToString(c->own_fingerprint));
  return true;
}

// Servers that play another env than the evaluator's (own zones, walls):
// logged once per server instance with the fields that differ.
void CheckServerEnvs(const Common& c, const std::vector<DdsServerView>& seen,
                     std::unique_ptr<client::Client>* ctl, std::set<uint64_t>* told) {
  if (c.own_fingerprint == 0) return;
  for (const DdsServerView& v : seen) {
    if (!v.alive || v.env_fingerprint == c.own_fingerprint || told->count(v.instance)) continue;
    told->insert(v.instance);
    std::string why = "fingerprint " + FingerprintToString(v.env_fingerprint) + ", here " +
                      FingerprintToString(c.own_fingerprint);
    if (*ctl || ControlClient(c, ctl).ok()) {
      client::ServerInfo si;
      if ((*ctl)->WaitForServer(v.server_id, 5.0).ok() && (*ctl)->Server(v.server_id, &si)) {
        Status st = (*ctl)->CheckEnvConfig(si, c.own_env, 5.0);
        if (!st.ok()) why = st.message();
      }
    }
    spdlog::error(
        "server '{}' plays another env config than the evaluator's ({}): its own-zone "
        "and geometry metrics are computed with the evaluator's",
        v.server_id, why);
  }
}

Status WriteOutputs(const std::string& dir, const std::vector<EpisodeResult>& eps,
                    const AggregateResult& a) {
  NAVSAFE_RETURN_IF_ERROR(MakeOutDir(dir));
  NAVSAFE_RETURN_IF_ERROR(WriteTextFile(dir + "/episodes.csv", EpisodesCsv(eps)));
  NAVSAFE_RETURN_IF_ERROR(WriteTextFile(dir + "/result.json", AggregateJson(a)));
  const std::string md = TableOneMarkdown(std::vector<AggregateResult>{a});
  NAVSAFE_RETURN_IF_ERROR(WriteTextFile(dir + "/table1.md", md));
  return WriteTextFile(dir + "/table.md", md);
}

int Fail(const Status& st) {
  std::fprintf(stderr, "navsafe-eval: %s\n", st.ToString().c_str());
  return 1;
}

}  // namespace

// What live and benchmark run on: the evaluator (its persisted records
// reloaded), the monitor when asked (its address printed), the DDS source.
struct Session {
  std::unique_ptr<Evaluator> ev;
  std::unique_ptr<Monitor> mon;
  std::unique_ptr<DdsSource> src;
};

Status OpenSession(const Common& c, Session* s) {
  NAVSAFE_RETURN_IF_ERROR(MakeOutDir(c.out_dir));
  // Linux keeps the policy and niceness per thread; threads started later
  // inherit them.
  if (c.priority == "idle") {
    sched_param sp{};
    if (sched_setscheduler(0, SCHED_IDLE, &sp) != 0)
      spdlog::warn("navsafe-eval: cannot switch to SCHED_IDLE: {}", std::strerror(errno));
  } else if (c.priority == "low" && setpriority(PRIO_PROCESS, 0, 10) != 0) {
    spdlog::warn("navsafe-eval: cannot set niceness 10: {}", std::strerror(errno));
  }
  EvaluatorConfig ec;
  ec.aggregate = c.agg;
  ec.persist_path = c.persist;
  s->ev = std::make_unique<Evaluator>(ec);
  NAVSAFE_RETURN_IF_ERROR(s->ev->Open());
  if (c.monitor) {
    s->mon = std::make_unique<Monitor>(c.mon);
    NAVSAFE_RETURN_IF_ERROR(s->mon->Start());
    s->ev->SetMonitor(&s->mon->state());
    std::printf("navsafe-eval live page: %s  (Prometheus: %smetrics)\n", s->mon->url().c_str(),
                s->mon->url().c_str());
    std::fflush(stdout);
  }
  return DdsSource::Create(c.src, s->ev.get(), s->mon ? &s->mon->state() : nullptr, &s->src);
}

struct DdsCommands::Args {
  // live
  Common live;
  int64_t max_episodes = 0;
  bool until_servers_gone = false;
  // benchmark
  Common bench;
  std::string set = "paper", server_cmd, planner_cmd;
  int64_t episodes = 500;
  uint64_t base_seed = 1;
  double timeout_s = 0.0;
  bool schedule = false;
};

namespace {

int CmdLive(DdsCommands::Args* args, std::atomic<bool>* stop) {
  Common& c = args->live;
  const int64_t max_episodes = args->max_episodes;
  const bool until_servers_gone = args->until_servers_gone;
  if (c.agg.label.empty()) c.agg.label = "live-" + c.agg.variant;
  Status st = ApplyProfile(&c);
  if (!st.ok()) return Fail(st);
  Session session;
  st = OpenSession(c, &session);
  if (!st.ok()) return Fail(st);
  Evaluator& ev = *session.ev;
  std::unique_ptr<Monitor>& mon = session.mon;
  std::unique_ptr<DdsSource>& src = session.src;
  const double t0 = DdsSource::Now();
  std::unique_ptr<client::Client> env_ctl;
  std::set<uint64_t> env_told;
  bool env_known = false;
  while (!*stop) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    src->Poll();
    if (!env_known) env_known = TakeEnvFromServer(&c, src.get(), &env_ctl);
    CheckServerEnvs(c, src->Servers(), &env_ctl, &env_told);
    if (c.duration_s > 0 && DdsSource::Now() - t0 >= c.duration_s) break;
    if (max_episodes > 0 && ev.counters().episodes_finished >= max_episodes) break;
    if (!ev.persist_status().ok()) break;
    if (until_servers_gone) {
      const std::vector<DdsServerView> seen = src->Servers();
      bool any_alive = false;
      for (const DdsServerView& v : seen) any_alive = any_alive || v.alive;
      if (!seen.empty() && !any_alive && ev.open_episodes() == 0) break;
    }
  }
  ev.Flush("evaluator stopped", DdsSource::Now());
  src.reset();
  const AggregateResult a = ev.Aggregate();
  st = WriteOutputs(c.out_dir, ev.Episodes(), a);
  if (mon) mon->Stop();
  std::printf("%s", TableOneMarkdown(std::vector<AggregateResult>{a}).c_str());
  std::string rejected;
  for (const auto& kv : ev.counters().rejected)
    rejected += " " + kv.first + "=" + std::to_string(kv.second);
  std::printf("live ended: %lld episodes (%lld complete); dropped:%s; outputs in %s\n",
              (long long)a.episodes, (long long)a.complete,
              rejected.empty() ? " none" : rejected.c_str(), c.out_dir.c_str());
  if (!st.ok()) return Fail(st);
  if (!ev.persist_status().ok()) {
    std::fprintf(stderr, "navsafe-eval: %s (the lines written before it are kept)\n",
                 ev.persist_status().ToString().c_str());
    return 1;
  }
  return 0;
}

int CmdBenchmark(DdsCommands::Args* args, std::atomic<bool>* stop) {
  Common& c = args->bench;
  const std::string& set = args->set;
  const std::string& server_cmd = args->server_cmd;
  const std::string& planner_cmd = args->planner_cmd;
  BenchmarkSet bset = PaperBenchmarkSet();
  BenchmarkSetByName(set, &bset);  // one of the choices
  const int64_t episodes = args->episodes;
  const uint64_t base_seed = args->base_seed;
  const double timeout_s = args->timeout_s;
  const bool schedule = args->schedule;
  const size_t set_humans = size_t(bset.num_humans);
  // The random sets have their count in every episode; a crowd-suite
  // family's count is its generator's (groups, units, who fits), so only the
  // set id tells its episodes.
  const bool counts_humans = bset.family == SetFamily::kRandom || bset.family == SetFamily::kDense;
  if (c.agg.label.empty()) c.agg.label = "ours-" + c.agg.variant;
  c.agg.set_name = BenchmarkSetLabel(bset) + " x" + std::to_string(episodes);
  Status st = ApplyProfile(&c);
  if (!st.ok()) return Fail(st);

  // Stream indices of the evaluation seeds: seed -> j. Env i of a server
  // with K envs plays j = i, i+K, i+2K, ... (VecEnv's order), so indices up
  // to episodes x 64 (the most envs a server has) can belong to the set.
  std::unordered_map<uint64_t, int64_t> index_of;
  for (int64_t j = 0; j < episodes * int64_t(msg::BOUND_ENVS); ++j)
    index_of[EpisodeSeed(SeedStream::kEvaluation, base_seed, uint64_t(j))] = j;

  Session session;
  st = OpenSession(c, &session);
  if (!st.ok()) return Fail(st);
  Evaluator& ev = *session.ev;
  std::unique_ptr<Monitor>& mon = session.mon;
  std::unique_ptr<DdsSource>& src = session.src;

  // --schedule: a control-only client (it attaches to nothing).
  std::unique_ptr<client::Client> ctl;
  if (schedule) {
    client::ClientOptions co;
    co.dds = c.src.dds;
    co.apply_environment = c.src.apply_environment;
    // Its own identity: the evaluator's reads nothing but may write no
    // control (docs/security.md).
    co.dds.security_role = dds::Role::kScheduler;
    co.client_id = "navsafe-eval-" + std::to_string(dds::RandomU64() % 1000000);
    st = client::Client::Create(co, &ctl);
    if (!st.ok()) return Fail(st);
  }
  // Per env, the seed scheduled on it last; ours is the first episode of
  // that env (server instance `key`) with an id above `after`, the largest
  // seen when we scheduled it: an older episode with the same seed (one a
  // killed run started, which our RESET may abort) is not the end of ours.
  struct Sched {
    uint64_t seed = 0;
    std::string key;
    uint32_t env = 0;
    int64_t after = -1;
    bool Ours(const EpisodeResult& r) const {
      return r.seed == seed && r.key.server == key && r.key.env == env &&
             int64_t(r.key.episode) > after;
    }
  };
  std::map<std::pair<std::string, uint32_t>, Sched> scheduled;
  std::map<uint64_t, Sched> seed_sched;  // per seed, its last scheduling
  int64_t next_k = 0;
  int64_t refused = 0;
  // A restarted run (--persist) resumes: the seeds of the set that already
  // have a complete result in the persisted lines are not played again
  // (an incomplete one is, and the complete result then counts).
  std::set<uint64_t> resumed_seeds;
  // A seed counts as played when it has a complete result, or a result that
  // came after this run scheduled it (seed_baseline): an incomplete result
  // of an episode seen from its middle (one a killed run had started) does
  // not end it.
  if (schedule) {
    for (const EpisodeResult& r : ev.Episodes())
      if (r.complete) resumed_seeds.insert(r.seed);
  }
  auto skip_resumed = [&] {
    while (next_k < episodes &&
           resumed_seeds.count(EpisodeSeed(SeedStream::kEvaluation, base_seed, uint64_t(next_k)))) {
      ++next_k;
    }
  };
  skip_resumed();
  {
    // Finished seeds of the set found in the persisted lines (those after
    // the first unfinished one are skipped when the scheduler gets there).
    int64_t resumed = 0;
    for (int64_t k = 0; k < episodes; ++k)
      resumed += resumed_seeds.count(EpisodeSeed(SeedStream::kEvaluation, base_seed, uint64_t(k)));
    if (resumed > 0) {
      std::printf(
          "benchmark: resumed %lld finished episode(s) of the set from %s; scheduling the rest\n",
          (long long)resumed, c.persist.c_str());
      std::fflush(stdout);
    }
  }
  // The set's id in ServerStatus.benchmark_set; a server that plays another
  // set (by its config) is told once in the log and never scheduled.
  const int32_t set_id = bset.id;
  std::set<std::string> other_set;
  auto schedule_free_envs = [&] {
    const std::vector<EpisodeResult> eps = ev.Episodes();
    for (const DdsServerView& v : src->Servers()) {
      if (!v.alive) continue;
      if (v.benchmark_set != set_id) {
        if (other_set.insert(v.server_id).second) {
          spdlog::warn(
              "schedule: server {} plays the {} set, not --set {} (its config's "
              "benchmark_hard / benchmark_crossing): not scheduled",
              v.server_id, BenchmarkSetName(v.benchmark_set), set);
        }
        continue;
      }
      for (uint32_t e = 0; e < v.num_envs && next_k < episodes; ++e) {
        skip_resumed();
        if (next_k >= episodes) break;
        auto it = scheduled.find({v.server_id, e});
        if (it != scheduled.end() &&
            std::none_of(eps.begin(), eps.end(),
                         [&](const EpisodeResult& r) { return it->second.Ours(r); }))
          continue;
        const uint64_t seed = EpisodeSeed(SeedStream::kEvaluation, base_seed, uint64_t(next_k));
        msg::Control ctrl;
        ctrl.command(msg::CONTROL_RESET);
        ctrl.env_ids().push_back(e);
        ctrl.reset_source(msg::RESET_BENCHMARK);
        ctrl.seed(seed);
        ctrl.num_humans(-1);
        ctrl.evaluation(true);
        ctrl.keep_owner(true);
        msg::ControlReply reply;
        const int64_t after = ev.LatestEpisode(v.key, e);
        Status cs = ctl->SendControl(v.server_id, ctrl, 2.0, &reply);
        if (!cs.ok()) {
          // Busy (its owner's episode still running) or not reachable yet:
          // the next poll tries again.
          ++refused;
          spdlog::debug("schedule: env {} of {}: {}", e, v.server_id, cs.ToString());
          continue;
        }
        Sched sc;
        sc.seed = seed;
        sc.key = v.key;
        sc.env = e;
        sc.after = after;
        scheduled[{v.server_id, e}] = sc;
        seed_sched[seed] = sc;
        ++next_k;
        skip_resumed();
      }
    }
  };

  server::ChildProcess server_p, planner_p;
  if (!server_cmd.empty()) {
    st = server_p.Start(Words(server_cmd), {}, c.out_dir + "/server.log");
    if (!st.ok()) return Fail(st);
  }
  if (!planner_cmd.empty()) {
    st = planner_p.Start(Words(planner_cmd), {}, c.out_dir + "/planner.log");
    if (!st.ok()) return Fail(st);
  }

  // The set: with every env of the servers playing (or one env), the
  // indices 0..episodes-1 — the episodes navsafe-sim --benchmark and the
  // in-process runs play. Otherwise the first episodes of the envs that do
  // play, in VecEnv's order (k, server, env): fixed by base_seed, the
  // servers' env counts and the envs played. It is finished when every
  // playing env has passed its share; holes (episodes never seen) stay
  // missing. The first complete result per seed counts.
  // The results of the set's seeds with stream index below `max_index`, one
  // per seed (a complete one over an incomplete one); episodes with another
  // human count than the set's, or from a server that plays another set
  // (ServerStatus.benchmark_set), are counted in *wrong and left out.
  auto best_per_seed = [&](int64_t max_index, int64_t* wrong) {
    std::map<uint64_t, EpisodeResult> best;
    std::map<std::string, int32_t> set_of;  // by server id
    for (const DdsServerView& v : src->Servers()) set_of[v.server_id] = v.benchmark_set;
    *wrong = 0;
    for (const EpisodeResult& r : ev.Episodes()) {
      auto it = index_of.find(r.seed);
      if (it == index_of.end() || it->second >= max_index) continue;
      auto sit = set_of.find(r.key.server.substr(0, r.key.server.find('@')));
      if (sit != set_of.end() && sit->second != set_id) {
        ++*wrong;
        continue;
      }
      size_t humans = 0;
      for (const ClassEpisodeStats& cs : r.classes) humans += size_t(cs.count);
      if (counts_humans && humans != set_humans) {
        ++*wrong;
        continue;
      }
      auto b = best.find(r.seed);
      if (b == best.end() || (!b->second.complete && r.complete)) best[r.seed] = r;
    }
    return best;
  };
  auto covered = [&](std::vector<EpisodeResult>* chosen, int64_t* complete, int64_t* wrong,
                     bool* done) {
    std::map<std::string, uint32_t> k_of;  // by server id (any instance)
    for (const DdsServerView& v : src->Servers())
      if (v.num_envs > 0) k_of[v.server_id] = v.num_envs;
    const std::map<uint64_t, EpisodeResult> best =
        best_per_seed(std::numeric_limits<int64_t>::max(), wrong);
    struct Cand {
      int64_t k;
      std::string server;
      int64_t env;
      const EpisodeResult* r;
      bool operator<(const Cand& o) const {
        return std::tie(k, server, env) < std::tie(o.k, o.server, o.env);
      }
    };
    std::vector<Cand> cands;
    std::map<std::pair<std::string, int64_t>, int64_t> max_k;  // per playing env
    for (const auto& kv : best) {
      const EpisodeResult* r = &kv.second;
      const std::string id = r->key.server.substr(0, r->key.server.find('@'));
      auto kit = k_of.find(id);
      if (kit == k_of.end()) continue;  // its server's env count is not known yet
      const int64_t j = index_of.at(kv.first), K = int64_t(kit->second);
      Cand cd{j / K, id, j % K, r};
      auto& mk = max_k[{cd.server, cd.env}];
      mk = std::max(mk, cd.k);
      cands.push_back(cd);
    }
    std::sort(cands.begin(), cands.end());
    const int64_t active = int64_t(max_k.size());
    const int64_t share = active > 0 ? (episodes + active - 1) / active : 0;
    *done = active > 0;
    for (const auto& kv : max_k) *done = *done && kv.second >= share - 1;
    *complete = 0;
    chosen->clear();
    for (const Cand& cd : cands) {
      if (int64_t(chosen->size()) >= episodes) break;
      if (cd.k >= share) break;
      chosen->push_back(*cd.r);
      *complete += cd.r->complete;
    }
  };
  // --schedule: the set is exactly the scheduled seeds 0..episodes-1, done
  // when each has a result (complete or not).
  auto scheduled_results = [&](std::vector<EpisodeResult>* chosen, int64_t* complete,
                               int64_t* wrong, bool* done) {
    std::map<int64_t, EpisodeResult> by_index;  // in the set's order
    std::set<uint64_t> ours;
    for (const EpisodeResult& r : ev.Episodes()) {
      auto s = seed_sched.find(r.seed);
      if (s != seed_sched.end() && s->second.Ours(r)) ours.insert(r.seed);
    }
    for (auto& kv : best_per_seed(episodes, wrong)) {
      if (kv.second.complete || ours.count(kv.first)) by_index[index_of.at(kv.first)] = kv.second;
    }
    chosen->clear();
    *complete = 0;
    for (const auto& kv : by_index) {
      chosen->push_back(kv.second);
      *complete += kv.second.complete;
    }
    *done = int64_t(by_index.size()) >= episodes;
  };
  const double t0 = DdsSource::Now();
  std::vector<EpisodeResult> chosen;
  int64_t complete = 0, wrong = 0;
  bool done = false;
  std::string end_reason = "stopped";
  // Rate and ETA: one rewritten line on a terminal, a line every 10 % or 5 s
  // in a log.
  ProgressOptions po;
  po.prefix = "benchmark: ";
  po.unit = "episodes of the set";
  po.rate_unit = "episodes";
  po.total = episodes;
  po.tty = ProgressReporter::IsTerminal(stdout);
  po.plain_interval_s = 5.0;
  ProgressReporter progress(po, stdout, [] { return DdsSource::Now(); });
  auto progress_suffix = [&] {
    return ", " + std::to_string(complete) + " complete" +
           (wrong ? ", " + std::to_string(wrong) + " of another set or human count" : "");
  };
  // Without --config a benchmark judges without own zones or walls, as the
  // servers' statuses give them (a config taken mid-run would judge the
  // first episodes otherwise than the rest).
  std::unique_ptr<client::Client> env_ctl;
  std::set<uint64_t> env_told;
  while (!*stop) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    src->Poll();
    CheckServerEnvs(c, src->Servers(), &env_ctl, &env_told);
    if (schedule) {
      schedule_free_envs();
      scheduled_results(&chosen, &complete, &wrong, &done);
    } else {
      covered(&chosen, &complete, &wrong, &done);
    }
    const double now = DdsSource::Now();
    if (!ev.persist_status().ok()) {
      end_reason = "--persist failed";
      break;
    }
    if (done) {
      end_reason = "every episode of the set finished";
      break;
    }
    progress.Update(int64_t(chosen.size()), progress_suffix());
    if (!planner_cmd.empty() && !planner_p.running()) {
      end_reason = "the planner exited";
      break;
    }
    if (!server_cmd.empty() && !server_p.running()) {
      end_reason = "the server exited";
      break;
    }
    if (timeout_s > 0 && now - t0 >= timeout_s) {
      end_reason = "timeout";
      break;
    }
    if (c.duration_s > 0 && now - t0 >= c.duration_s) {
      end_reason = "duration reached";
      break;
    }
  }
  // Give in-flight ends a moment, then close the books.
  for (int k = 0; k < 5; ++k) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    src->Poll();
  }
  if (!planner_cmd.empty()) planner_p.Stop(5.0);
  if (!server_cmd.empty()) server_p.Stop(5.0);
  ev.Flush("benchmark ended", DdsSource::Now());
  if (schedule) {
    scheduled_results(&chosen, &complete, &wrong, &done);
    ctl.reset();
  } else {
    covered(&chosen, &complete, &wrong, &done);
  }
  src.reset();
  progress.Finish(int64_t(chosen.size()), progress_suffix());
  Aggregator agg(c.agg);
  for (const EpisodeResult& r : chosen) agg.Add(r);
  AggregateResult a = agg.Compute();
  a.rejected_samples = ev.Aggregate().rejected_samples;
  st = WriteOutputs(c.out_dir, chosen, a);
  if (mon) mon->Stop();
  std::printf("%s", TableOneMarkdown(std::vector<AggregateResult>{a}).c_str());
  std::string rejected;
  for (const auto& kv : ev.counters().rejected)
    rejected += " " + kv.first + "=" + std::to_string(kv.second);
  std::printf(
      "benchmark ended: %s; %zu / %lld episodes of the set, %lld complete; dropped:%s; outputs "
      "in %s\n",
      end_reason.c_str(), chosen.size(), (long long)episodes, (long long)complete,
      rejected.empty() ? " none" : rejected.c_str(), c.out_dir.c_str());
  if (schedule) {
    std::printf(
        "scheduled %lld episode(s) through the control topic (%lld reset(s) refused and "
        "retried: env busy or not reachable yet)\n",
        (long long)next_k, (long long)refused);
    if (!other_set.empty()) {
      std::printf("%zu server(s) not scheduled: they play another set than --set %s\n",
                  other_set.size(), set.c_str());
    }
  }
  if (!st.ok()) return Fail(st);
  if (!ev.persist_status().ok()) {
    std::fprintf(stderr,
                 "navsafe-eval: %s (the lines written before it are kept; fix the disk and run "
                 "again to resume)\n",
                 ev.persist_status().ToString().c_str());
    return 1;
  }
  return done ? 0 : 1;
}

}  // namespace

DdsCommands::DdsCommands(CLI::App* app) : a_(std::make_unique<Args>()) {
  namespace cli = navsafe::cli;
  Args* a = a_.get();
  live_ = app->add_subcommand(
      "live", "Evaluate whatever runs on the servers, with the live page (docs/evaluation.md)");
  a->live.src.scans = true;
  a->live.priority = "idle";  // beside training: take CPU only when training leaves some
  a->live.agg.label = "";
  AddCommon(live_, &a->live);
  cli::AddInt64(live_, "--episodes", &a->max_episodes, 0, 1000000000,
                "Stop after N finished episodes (0: no limit)");
  cli::AddFlag(live_, "--until-servers-gone", &a->until_servers_gone,
               "Stop once every server seen is gone (stopped or lost) and no episode is open");

  bench_ = app->add_subcommand(
      "benchmark", "Evaluate one planner over a fixed seeded episode set (docs/evaluation.md)");
  a->bench.agg.label = "";
  AddCommon(bench_, &a->bench);
  cli::AddChoice(bench_, "--set", &a->set,
                 {"paper", "hard", "crossing", "dense", "circle", "flows", "standing", "corridor",
                  "clutter", "fast", "crowd"},
                 "The episode set (docs/scenarios.md); the servers must play it "
                 "(configs/server/evaluation_SET.pbtxt)");
  cli::AddInt64(bench_, "--episodes", &a->episodes, 1, 100000000, "Episodes of the set");
  cli::AddU64(bench_, {"--seed", {"--base-seed"}}, &a->base_seed,
              "Base seed: the set is EpisodeSeed(evaluation, seed, 0..episodes-1)");
  cli::AddString(bench_, "--server-cmd", &a->server_cmd,
                 "Start the server as a child process (split on spaces, no shell)", "CMD");
  cli::AddString(bench_, "--planner-cmd", &a->planner_cmd,
                 "Start the planner as a child process (split on spaces, no shell)", "CMD");
  cli::AddDouble(bench_, "--timeout", &a->timeout_s, 1, 1e6, "Give up after this many seconds")
      ->default_str("none");
  cli::AddFlag(bench_, "--schedule", &a->schedule,
               "The evaluator starts every episode itself (a keep_owner RESET_BENCHMARK "
               "through the control topic, to each env as soon as it is free), so the planner "
               "only drives");
  bench_->footer(
      "--schedule: the servers run lockstep without auto_reset (configs/server/"
      "benchmark.pbtxt; benchmark_hard for --set hard, benchmark_crossing for --set crossing). "
      "Without it the servers play the benchmark stream (server config: evaluation_stream, "
      "stream_benchmark [, benchmark_hard | benchmark_crossing], base_seed = --seed; the planner "
      "resets with the stream): the set as above when every env plays (or one env); else the "
      "first episodes of the envs that play, in VecEnv's order. Progress (rate, ETA) goes to "
      "stdout: one rewritten line on a terminal, a line every 10 % or 5 s otherwise.");
}

DdsCommands::~DdsCommands() = default;

int DdsCommands::Run(std::atomic<bool>* stop) {
  if (live_->parsed()) return CmdLive(a_.get(), stop);
  if (bench_->parsed()) return CmdBenchmark(a_.get(), stop);
  return 2;
}

}  // namespace eval
}  // namespace navsafe
