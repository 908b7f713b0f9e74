#include "navsafe/evaluator/dds_source.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/qos/DataReaderQos.hpp>
#include <limits>
#include <map>
#include <mutex>
#include <set>

#include "navsafe/msg/protocolPubSubTypes.h"

namespace navsafe {
namespace eval {

namespace fdds = eprosima::fastdds::dds;
namespace msg = navsafe::msg;
using eprosima::fastrtps::types::ReturnCode_t;

double DdsSource::Now() {
  using namespace std::chrono;
  return duration<double>(steady_clock::now().time_since_epoch()).count();
}

namespace {

std::string InstanceKey(const std::string& id, uint64_t instance) {
  char buf[24];
  std::snprintf(buf, sizeof(buf), "%016llx", (unsigned long long)instance);
  return id + "@" + buf;
}

Outcome OutcomeOf(msg::Outcome o) {
  const int v = int(o);
  return v >= 0 && v <= 5 ? Outcome(v) : Outcome::kError;
}

}  // namespace

class DdsSource::Impl {
 public:
  Impl(const DdsSourceOptions& opt, Evaluator* ev, MonitorState* mon)
      : opt_(opt), ev_(ev), mon_(mon), filter_(opt.servers.begin(), opt.servers.end()) {}
  ~Impl() { Close(); }
  void SetEnvProfile(std::vector<std::pair<std::string, double>> class_static_zone_m,
                     const ZoneParams& zones, std::vector<Segment> walls) {
    std::lock_guard<std::mutex> l(mu_);
    opt_.class_static_zone_m = std::move(class_static_zone_m);
    opt_.zones = zones;
    opt_.walls = std::move(walls);
  }

  Status Init();
  void Close() {
    if (participant_) {
      dds::DeleteParticipant(participant_);
      participant_ = nullptr;
    }
  }
  void Poll();
  std::vector<DdsServerView> Servers() const {
    std::lock_guard<std::mutex> l(mu_);
    std::vector<DdsServerView> v;
    for (const auto& kv : servers_) v.push_back(kv.second.view);
    return v;
  }
  DdsSourceStats stats() const {
    std::lock_guard<std::mutex> l(mu_);
    return stats_;
  }

 private:
  struct Server {
    DdsServerView view;
    double last_heartbeat = 0.0;
    dds::GuidPrefix prefix{};
    bool stopping = false;
    bool running_seen = false;  // heartbeats time out only once it served
    double lost_at = -1.0;      // when to abort its episodes (after the grace)
    uint32_t scan_offset = 0, num_beams = 0;
    double first_beam_rad = -1.5707963267948966;
    double robot_radius_m = 0.3;
    std::vector<double> class_zone;  // by class index, when names matched
  };

  // Listener dispatching by reader.
  class Listener : public fdds::DataReaderListener {
   public:
    Listener(Impl* s, void (Impl::*fn)(fdds::DataReader*)) : s_(s), fn_(fn) {}
    void on_data_available(fdds::DataReader* r) override { (s_->*fn_)(r); }

   private:
    Impl* s_;
    void (Impl::*fn_)(fdds::DataReader*);
  };
  using ParticipantCb = dds::ParticipantLossForwarder<Impl>;
  friend ParticipantCb;

  bool Wanted(const std::string& id) const { return filter_.empty() || filter_.count(id); }
  // A server id outside the protocol's rule ([A-Za-z0-9._-], 1..47
  // characters, dds::ValidateServerId; what every navsafe-server enforces
  // for itself) is no server's: the sample is malformed and dropped, so that
  // no markup or control character reaches the live page or the results.
  static bool ValidId(const std::string& id) { return dds::ValidateServerId(id).ok(); }
  void OnStatus(fdds::DataReader* r);
  void OnWorld(fdds::DataReader* r);
  void OnWorldBatch(fdds::DataReader* r);
  Status CreatePerEnvWorldReader(fdds::Subscriber* data_sub, fdds::Topic* t_world);
  // One world state of the server instance `key` (InstanceKey).
  void HandleWorld(const msg::WorldState& w, const std::string& key);
  void OnEvent(fdds::DataReader* r);
  void OnObservation(fdds::DataReader* r);
  void OnParticipantLost(const dds::GuidPrefix& p);
  // mu_ held: the server entry of `id` at `instance` (created on first sight).
  Server& ServerOf(const std::string& id, uint64_t instance);

  DdsSourceOptions opt_;
  Evaluator* ev_;
  MonitorState* mon_;
  std::set<std::string> filter_;
  ParticipantCb participant_cb_{this};
  Listener status_l_{this, &Impl::OnStatus};
  Listener world_l_{this, &Impl::OnWorld};
  Listener world_batch_l_{this, &Impl::OnWorldBatch};
  Listener event_l_{this, &Impl::OnEvent};
  Listener obs_l_{this, &Impl::OnObservation};
  fdds::DomainParticipant* participant_ = nullptr;
  fdds::DataReader* status_r_ = nullptr;
  fdds::DataReader* world_r_ = nullptr;
  fdds::DataReader* event_r_ = nullptr;
  fdds::DataReader* obs_r_ = nullptr;

  mutable std::mutex mu_;
  // Current instance per server id; older instances are gone.
  std::map<std::string, Server> servers_;
  std::vector<std::pair<std::string, std::string>> to_abort_;  // (key, why), under mu_
  DdsSourceStats stats_;

  // Reused samples. Fast DDS may call one reader's listener from two receive
  // threads (SHM and UDP): the world samples are taken and handled under
  // world_take_mu_.
  std::mutex world_take_mu_;
  msg::ServerStatus status_s_;
  msg::WorldState world_s_;
  msg::WorldStateBatch world_batch_s_;
  std::map<std::string, uint64_t> last_batch_seq_;  // by instance key
  msg::EpisodeEvent event_s_;
  msg::Observation obs_s_;
  WorldSample sample_;
};

Status DdsSource::Impl::Init() {
  if (opt_.apply_environment) NAVSAFE_RETURN_IF_ERROR(dds::ApplyEnvironment(&opt_.dds));
  if (opt_.world_history_depth < 1 || opt_.world_history_depth > 100000)
    return Status::InvalidArgument("dds: world_history_depth must be in [1, 100000], got " +
                                   std::to_string(opt_.world_history_depth));
  for (const std::string& id : opt_.servers) NAVSAFE_RETURN_IF_ERROR(dds::ValidateServerId(id));
  dds::DdsOptions o = opt_.dds;
  o.participant_name = "navsafe-eval";
  if (o.security_role == dds::Role::kNone) o.security_role = dds::Role::kEvaluator;
  NAVSAFE_RETURN_IF_ERROR(
      dds::CreateParticipant(o, &participant_cb_, fdds::StatusMask::none(), &participant_));
  fdds::Topic *t_status, *t_world, *t_world_batch, *t_event, *t_obs;
  NAVSAFE_RETURN_IF_ERROR(dds::GetTopicOf<msg::ServerStatusPubSubType>(
      participant_, dds::kTopicServerStatus, &t_status));
  NAVSAFE_RETURN_IF_ERROR(
      dds::GetTopicOf<msg::WorldStatePubSubType>(participant_, dds::kTopicWorldState, &t_world));
  NAVSAFE_RETURN_IF_ERROR(dds::GetTopicOf<msg::WorldStateBatchPubSubType>(
      participant_, dds::kTopicWorldStateBatch, &t_world_batch));
  NAVSAFE_RETURN_IF_ERROR(dds::GetTopicOf<msg::EpisodeEventPubSubType>(
      participant_, dds::kTopicEpisodeEvent, &t_event));
  NAVSAFE_RETURN_IF_ERROR(
      dds::GetTopicOf<msg::ObservationPubSubType>(participant_, dds::kTopicObservation, &t_obs));

  fdds::Subscriber* status_sub = nullptr;
  NAVSAFE_RETURN_IF_ERROR(dds::CreateSubscriber(participant_, o.partition, &status_sub));
  // Data partitions: every server's ("<experiment>/*") or the listed ones.
  fdds::SubscriberQos sq = participant_->get_default_subscriber_qos();
  sq.partition().clear();
  if (opt_.servers.empty()) {
    sq.partition().push_back(dds::DataPartition(o.partition, "*").c_str());
  } else {
    for (const std::string& id : opt_.servers)
      sq.partition().push_back(dds::DataPartition(o.partition, id).c_str());
  }
  fdds::Subscriber* data_sub =
      participant_->create_subscriber(sq, nullptr, fdds::StatusMask::none());
  if (!data_sub) return Status::Internal("dds: cannot create the data subscriber");

  const auto data = fdds::StatusMask::data_available();
  NAVSAFE_RETURN_IF_ERROR(
      dds::CreateReader(status_sub, t_status, dds::kQosStatusReader, &status_l_, data, &status_r_));
  NAVSAFE_RETURN_IF_ERROR(dds::CreateReader(data_sub, t_event, dds::kQosEpisodeEventReader,
                                            &event_l_, data, &event_r_));
  const bool batch = opt_.world_topic == DdsSourceOptions::WorldTopic::kBatch;
  if (batch) {
    NAVSAFE_RETURN_IF_ERROR(dds::CreateReader(data_sub, t_world_batch, dds::kQosWorldBatchReader,
                                              &world_batch_l_, data, &world_r_));
  } else {
    NAVSAFE_RETURN_IF_ERROR(CreatePerEnvWorldReader(data_sub, t_world));
  }
  if (opt_.scans)
    NAVSAFE_RETURN_IF_ERROR(
        dds::CreateReader(data_sub, t_obs, dds::kQosObservationReader, &obs_l_, data, &obs_r_));
  spdlog::info("navsafe-eval: DDS domain {}, partition '{}', servers {}, world states from {}",
               o.domain_id, o.partition,
               opt_.servers.empty() ? std::string("all") : std::to_string(opt_.servers.size()),
               batch ? std::string(dds::kTopicWorldStateBatch)
                     : std::string(dds::kTopicWorldState) +
                           (opt_.world_reliable ? " (RELIABLE" : " (as profiled") + ", depth " +
                           std::to_string(opt_.world_history_depth) + ")");
  return Status::Ok();
}

// The per-env world-state reader: the profile, deeper history, optionally
// RELIABLE.
Status DdsSource::Impl::CreatePerEnvWorldReader(fdds::Subscriber* data_sub, fdds::Topic* t_world) {
  fdds::DataReaderQos wq;
  if (data_sub->get_datareader_qos_from_profile(dds::kQosWorldStateReader, wq) !=
      ReturnCode_t::RETCODE_OK)
    return Status::NotFound(std::string("dds: QoS profile '") + dds::kQosWorldStateReader +
                            "' is missing from the QoS file");
  const int32_t depth = opt_.world_history_depth;
  wq.history().kind = fdds::KEEP_LAST_HISTORY_QOS;
  wq.history().depth = depth;
  wq.resource_limits().max_samples_per_instance = depth;
  // Limits, not allocations: room for 1024 envs (servers × envs) at full depth.
  wq.resource_limits().max_instances = 1024;
  wq.resource_limits().max_samples =
      int32_t(std::min<int64_t>(int64_t(depth) * 1024, int64_t(INT32_MAX)));
  wq.resource_limits().allocated_samples = std::min<int32_t>(depth, 256);
  if (opt_.world_reliable) wq.reliability().kind = fdds::RELIABLE_RELIABILITY_QOS;
  world_r_ =
      data_sub->create_datareader(t_world, wq, &world_l_, fdds::StatusMask::data_available());
  if (!world_r_) return Status::Internal("dds: cannot create the world-state reader");
  return Status::Ok();
}

DdsSource::Impl::Server& DdsSource::Impl::ServerOf(const std::string& id, uint64_t instance) {
  Server& s = servers_[id];
  if (s.view.instance != instance) {
    if (s.view.instance != 0) {
      // A restart: the old instance's episodes can never finish.
      to_abort_.emplace_back(s.view.key, "server '" + id + "' restarted (new instance)");
      ++stats_.servers_lost;
    }
    s = Server();
    s.view.server_id = id;
    s.view.instance = instance;
    s.view.key = InstanceKey(id, instance);
    s.view.alive = true;
  }
  return s;
}

void DdsSource::Impl::OnStatus(fdds::DataReader* r) {
  fdds::SampleInfo info;
  while (r->take_next_sample(&status_s_, &info) == ReturnCode_t::RETCODE_OK) {
    if (!info.valid_data) continue;
    const msg::ServerStatus& st = status_s_;
    const std::string id = st.server_id().c_str();
    std::lock_guard<std::mutex> l(mu_);
    ++stats_.status_samples;
    if (!ValidId(id)) {
      ++stats_.malformed;
      continue;
    }
    if (!Wanted(id)) {
      ++stats_.filtered;
      continue;
    }
    // A refused duplicate's STARTING heartbeat must not displace a live one.
    auto it = servers_.find(id);
    if (it != servers_.end() && it->second.view.alive &&
        it->second.view.instance != st.instance() && st.state() == msg::SERVER_STARTING)
      continue;
    Server& s = ServerOf(id, st.instance());
    s.last_heartbeat = DdsSource::Now();
    if (st.state() == msg::SERVER_RUNNING) s.running_seen = true;
    if (!s.view.alive && !s.stopping && st.state() != msg::SERVER_STOPPING) {
      // A heartbeat after a timeout (a stall, not a death): alive again. Its
      // episodes open at the timeout were already aborted.
      s.view.alive = true;
      s.lost_at = -1.0;
    }
    for (size_t i = 0; i < s.prefix.size(); ++i) s.prefix[i] = st.participant_guid_prefix()[i];
    s.view.dt_s = st.dt_s();
    s.view.num_envs = st.num_envs();
    s.view.benchmark_set = st.benchmark_set();
    s.view.env_fingerprint = st.env_fingerprint();
    s.view.class_names.clear();
    for (const auto& n : st.class_names()) s.view.class_names.push_back(n.c_str());
    s.robot_radius_m = st.robot_radius_m();
    s.first_beam_rad = st.lidar_first_beam_rad();
    s.scan_offset = st.layout().scan_offset();
    s.num_beams = st.layout().num_beams();
    s.class_zone.clear();
    for (const std::string& n : s.view.class_names) {
      double z = -1.0;
      for (const auto& kv : opt_.class_static_zone_m)
        if (kv.first == n) z = kv.second;
      s.class_zone.push_back(z);
    }
    if (std::find(s.class_zone.begin(), s.class_zone.end(), -1.0) != s.class_zone.end())
      s.class_zone.clear();  // partial tables: no own-zone check
    if (st.state() == msg::SERVER_STOPPING && !s.stopping) {
      s.stopping = true;
      s.lost_at = DdsSource::Now() + opt_.lost_grace_s;
    }
  }
}

void DdsSource::Impl::OnParticipantLost(const dds::GuidPrefix& p) {
  std::lock_guard<std::mutex> l(mu_);
  for (auto& kv : servers_) {
    Server& s = kv.second;
    if (s.view.alive && s.prefix == p && s.lost_at < 0)
      s.lost_at = DdsSource::Now() + opt_.lost_grace_s;
  }
}

void DdsSource::Impl::OnWorld(fdds::DataReader* r) {
  std::lock_guard<std::mutex> take(world_take_mu_);
  fdds::SampleInfo info;
  while (r->take_next_sample(&world_s_, &info) == ReturnCode_t::RETCODE_OK) {
    if (!info.valid_data) continue;
    const std::string id = world_s_.server_id().c_str();
    {
      std::lock_guard<std::mutex> l(mu_);
      ++stats_.world_samples;
      if (!ValidId(id)) {
        ++stats_.malformed;
        continue;
      }
      if (!Wanted(id)) {
        ++stats_.filtered;
        continue;
      }
    }
    HandleWorld(world_s_, InstanceKey(id, world_s_.server_instance()));
  }
}

void DdsSource::Impl::OnWorldBatch(fdds::DataReader* r) {
  std::lock_guard<std::mutex> take(world_take_mu_);
  fdds::SampleInfo info;
  while (r->take_next_sample(&world_batch_s_, &info) == ReturnCode_t::RETCODE_OK) {
    if (!info.valid_data) continue;
    const msg::WorldStateBatch& b = world_batch_s_;
    const std::string id = b.server_id().c_str();
    const std::string key = InstanceKey(id, b.server_instance());
    uint64_t lost = 0;
    {
      std::lock_guard<std::mutex> l(mu_);
      ++stats_.world_batches;
      stats_.world_samples += int64_t(b.states().size());
      if (!ValidId(id)) {
        stats_.malformed += int64_t(b.states().size());
        continue;
      }
      if (!Wanted(id)) {
        stats_.filtered += int64_t(b.states().size());
        continue;
      }
      uint64_t& last = last_batch_seq_[key];
      if (last != 0 && b.batch_seq() > last + 1)
        lost = std::min<uint64_t>(b.batch_seq() - last - 1, uint64_t(INT64_MAX));
      stats_.world_batch_gaps += int64_t(lost);
      last = std::max(last, b.batch_seq());
    }
    // The episodes of a lost batch show the gap themselves (incomplete).
    if (lost > 0) ev_->OnRejected(key, "world_state_batch_lost", int64_t(lost));
    for (const msg::WorldState& w : b.states()) {
      // A row must be its batch's: a foreign one is malformed.
      if (w.server_id() != b.server_id() || w.server_instance() != b.server_instance()) {
        {
          std::lock_guard<std::mutex> l(mu_);
          ++stats_.malformed;
        }
        ev_->OnRejected(key, "world_state_batch_foreign_row");
        continue;
      }
      HandleWorld(w, key);
    }
  }
}

void DdsSource::Impl::HandleWorld(const msg::WorldState& w, const std::string& key) {
  WorldSample& s = sample_;
  s.step = int32_t(std::min<uint32_t>(w.step(), uint32_t(INT32_MAX)));
  s.robot_pos = Vec2(w.robot().x_m(), w.robot().y_m());
  s.robot_theta_rad = w.robot().theta_rad();
  s.robot_v_mps = w.robot().v_mps();
  s.robot_w_radps = w.robot().w_radps();
  s.humans.resize(w.humans().size());
  for (size_t i = 0; i < w.humans().size(); ++i) {
    const msg::HumanState& h = w.humans()[i];
    HumanSample& o = s.humans[i];
    o.class_index = h.class_index();
    o.pos = Vec2(h.x_m(), h.y_m());
    o.vel = Vec2(h.vx_mps(), h.vy_mps());
    o.radius_m = h.radius_m();
    o.in_static = h.in_static_zone();
    o.in_dynamic = h.in_dynamic_zone();
  }
  s.min_scan_m = std::numeric_limits<double>::quiet_NaN();
  s.server_contact = -1;
  s.scan.clear();
  ev_->OnSample(EpisodeKey{key, w.env_id(), w.episode_id()}, s, DdsSource::Now());
}

void DdsSource::Impl::OnEvent(fdds::DataReader* r) {
  fdds::SampleInfo info;
  while (r->take_next_sample(&event_s_, &info) == ReturnCode_t::RETCODE_OK) {
    if (!info.valid_data) continue;
    const msg::EpisodeEvent& e = event_s_;
    const std::string id = e.server_id().c_str();
    EpisodeInfo ei;
    std::string key;
    {
      std::lock_guard<std::mutex> l(mu_);
      ++stats_.episode_events;
      if (!ValidId(id)) {
        ++stats_.malformed;
        continue;
      }
      if (!Wanted(id)) {
        ++stats_.filtered;
        continue;
      }
      key = InstanceKey(id, e.server_instance());
      auto it = servers_.find(id);
      if (it != servers_.end() && it->second.view.instance == e.server_instance()) {
        const Server& s = it->second;
        if (s.view.dt_s > 0) ei.dt_s = s.view.dt_s;
        if (s.robot_radius_m > 0) ei.robot_radius_m = s.robot_radius_m;
        ei.class_names = s.view.class_names;
        if (!s.class_zone.empty()) {
          ei.class_static_zone_m = s.class_zone;
          ei.zones = opt_.zones;
        }
      }
    }
    const EpisodeKey k{key, e.env_id(), e.episode_id()};
    if (e.kind() == msg::EPISODE_START) {
      ei.seed = e.seed();
      ei.scenario = e.scenario().c_str();
      ei.goal = Vec2(e.goal_x_m(), e.goal_y_m());
      ei.first_step = 0;
      {
        std::lock_guard<std::mutex> l(mu_);
        ei.walls = opt_.walls;
      }
      ev_->OnEpisodeStart(k, ei, DdsSource::Now());
    } else {
      EpisodeEnd end;
      end.outcome = OutcomeOf(e.outcome());
      end.steps = int32_t(std::min<uint32_t>(e.steps(), uint32_t(INT32_MAX)));
      end.path_length_m = e.path_length_m();
      ev_->OnEpisodeEnd(k, end, DdsSource::Now());
    }
  }
}

void DdsSource::Impl::OnObservation(fdds::DataReader* r) {
  fdds::SampleInfo info;
  while (r->take_next_sample(&obs_s_, &info) == ReturnCode_t::RETCODE_OK) {
    if (!info.valid_data || !mon_) continue;
    const std::string id = obs_s_.server_id().c_str();
    uint32_t off = 0, n = 0;
    double first = 0.0;
    std::string key;
    {
      std::lock_guard<std::mutex> l(mu_);
      ++stats_.observations;
      auto it = servers_.find(id);
      if (it == servers_.end() || it->second.view.instance != obs_s_.server_instance()) continue;
      off = it->second.scan_offset;
      n = it->second.num_beams;
      first = it->second.first_beam_rad;
      key = it->second.view.key;
    }
    if (n == 0 || size_t(off) + n > obs_s_.obs().size()) continue;
    if (!mon_->IsFocus(key, obs_s_.env_id())) continue;
    mon_->OnScan(key, obs_s_.env_id(), obs_s_.obs().data() + off, n, first);
  }
}

void DdsSource::Impl::Poll() {
  const double now = DdsSource::Now();
  std::vector<std::pair<std::string, std::string>> abort;
  {
    std::lock_guard<std::mutex> l(mu_);
    for (auto& kv : servers_) {
      Server& s = kv.second;
      if (!s.view.alive) continue;
      if (s.lost_at < 0 && s.running_seen && s.last_heartbeat > 0 &&
          now - s.last_heartbeat > opt_.heartbeat_timeout_s)
        s.lost_at = now;  // the heartbeat stopped: the grace already passed
      if (s.lost_at >= 0 && now >= s.lost_at) {
        s.view.alive = false;
        ++stats_.servers_lost;
        abort.emplace_back(s.view.key, s.stopping ? "server '" + kv.first + "' stopped"
                                                  : "server '" + kv.first + "' lost");
      }
    }
    abort.insert(abort.end(), to_abort_.begin(), to_abort_.end());
    to_abort_.clear();
  }
  for (const auto& a : abort) {
    spdlog::warn("navsafe-eval: {}: aborting its open episodes", a.second);
    ev_->OnServerLost(a.first, a.second, now);
  }
  ev_->Poll(now);
}

DdsSource::DdsSource(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
DdsSource::~DdsSource() = default;

Status DdsSource::Create(const DdsSourceOptions& opt, Evaluator* ev, MonitorState* monitor,
                         std::unique_ptr<DdsSource>* out) {
  std::unique_ptr<Impl> impl(new Impl(opt, ev, monitor));
  NAVSAFE_RETURN_IF_ERROR(impl->Init());
  out->reset(new DdsSource(std::move(impl)));
  return Status::Ok();
}

void DdsSource::Poll() { impl_->Poll(); }

void DdsSource::SetEnvProfile(std::vector<std::pair<std::string, double>> class_static_zone_m,
                              const ZoneParams& zones, std::vector<Segment> walls) {
  impl_->SetEnvProfile(std::move(class_static_zone_m), zones, std::move(walls));
}
std::vector<DdsServerView> DdsSource::Servers() const { return impl_->Servers(); }
DdsSourceStats DdsSource::stats() const { return impl_->stats(); }

}  // namespace eval
}  // namespace navsafe
