#include "navsafe/server/sim_server.h"

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <cstring>
#include <map>
#include <mutex>
#include <thread>
#include <vector>

#include <spdlog/spdlog.h>
#include <fastdds/dds/publisher/DataWriterListener.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>

#include "navsafe/common/env_fingerprint.h"
#include "navsafe/common/model.h"
#include "navsafe/idl/shm_lockstep.h"
#include "navsafe/msg/protocolPubSubTypes.h"
#include "navsafe/server/round_engine.h"

namespace navsafe {
namespace server {

namespace fdds = eprosima::fastdds::dds;
using dds::GuidPrefix;
using eprosima::fastrtps::types::ReturnCode_t;

namespace {

constexpr int64_t kNsPerS = 1000000000;
// Envs per shared-memory message of a round of all of a client's channel
// envs.
constexpr int kShmRowsPerFlush = 4;
// ControlReply.env_config's bound (protocol.idl).
constexpr size_t kMaxEnvConfigText = 32767;

TimeoutPolicy ToEngine(server_config::TimeoutPolicy p) {
  switch (p) {
    case server_config::TIMEOUT_STOP:
      return TimeoutPolicy::kStop;
    case server_config::TIMEOUT_ABORT:
      return TimeoutPolicy::kAbort;
    default:
      return TimeoutPolicy::kHold;
  }
}

int64_t SecondsToNs(double s) { return static_cast<int64_t>(std::llround(s * 1e9)); }

GuidPrefix SenderOf(const fdds::SampleInfo& info) {
  return dds::PrefixOf(info.sample_identity.writer_guid());
}

// Log budget of one kind of repeated warning: the first 20, then one in
// 1000 (a control flood wrote 38 MB of log in 20 s).
bool LogBudget(uint64_t* n) {
  const uint64_t k = (*n)++;
  return k < 20 || k % 1000 == 0;
}

}  // namespace

// ---------------------------------------------------------------- Impl ----

// The DDS adapter around the RoundEngine: DDS entities, listeners, the
// inbox, the reply table, the status topic and the shared-memory channel.
// Each transport (per-env topics, batch topics, channel) decodes an action
// once into an ActionIn; controls become ControlRequests; what the engine
// publishes goes out through RoundTransport.
class SimServer::Impl : private RoundTransport {
 public:
  explicit Impl(const ResolvedServerConfig& cfg) : cfg_(cfg) {}
  ~Impl();

  Status Init();
  Status Run();
  void Stop();

  const std::string& id() const { return cfg_.server_id; }
  uint64_t instance() const { return instance_; }

 private:
  // Samples handed over by listeners (actions for another server are
  // counted by the listener and never reach the inbox).
  struct ControlIn {
    msg::Control c;
    GuidPrefix sender{};
  };
  struct Inbox {
    std::vector<ActionIn> actions;
    std::vector<ControlIn> controls;
    std::vector<GuidPrefix> lost;
    std::vector<GuidPrefix> found;  // participants discovered (again)
    bool match_changed = false;
    bool Empty() const {
      return actions.empty() && controls.empty() && lost.empty() && found.empty() && !match_changed;
    }
    void Clear() {
      actions.clear();
      controls.clear();
      lost.clear();
      found.clear();
      match_changed = false;
    }
  };
  // The last request of one (participant, client id) and its reply: a retry
  // (same request id) is answered again, an older one dropped. Keyed by the
  // participant as well, so that a restarted client (a new participant) is
  // served from request 1 and another peer's request ids mute nobody.
  struct ReplyKey {
    GuidPrefix prefix{};
    std::string client;
    bool operator<(const ReplyKey& o) const {
      return prefix != o.prefix ? prefix < o.prefix : client < o.client;
    }
  };
  struct ReplyEntry {
    uint64_t request_id = 0;
    msg::ControlReply reply;
    int64_t last_ns = 0;  // last control from this key
  };
  // A registered reply instance (key: server id, client id) and how many
  // ReplyEntry of that client id use it.
  struct ReplyInstance {
    eprosima::fastrtps::rtps::InstanceHandle_t handle;
    int refs = 0;
  };

  // Listeners decode samples and hand them over. A listener may then run a
  // lockstep round itself (Deliver: inline rounds, under round_mu_, when no
  // other round runs) — that is where most lockstep steps happen; controls,
  // participant news and real-time ticks go to the control thread.
  class ActionListener : public fdds::DataReaderListener {
   public:
    explicit ActionListener(Impl* s) : s_(s) {}
    void on_data_available(fdds::DataReader* r) override { s_->OnActions(r); }
    void on_sample_lost(fdds::DataReader*, const fdds::SampleLostStatus&) override {
      ++s_->samples_lost_;
    }

   private:
    Impl* s_;
  };
  class BatchListener : public fdds::DataReaderListener {
   public:
    explicit BatchListener(Impl* s) : s_(s) {}
    void on_data_available(fdds::DataReader* r) override { s_->OnActionBatches(r); }
    void on_sample_lost(fdds::DataReader*, const fdds::SampleLostStatus&) override {
      ++s_->samples_lost_;
    }

   private:
    Impl* s_;
  };
  class ControlListener : public fdds::DataReaderListener {
   public:
    explicit ControlListener(Impl* s) : s_(s) {}
    void on_data_available(fdds::DataReader* r) override { s_->OnControls(r); }

   private:
    Impl* s_;
  };
  // Tracks which participants' readers a writer is matched with (Fast DDS
  // 2.9 does not implement get_matched_subscriptions()).
  using MatchListener = dds::PublicationMatchForwarder<Impl>;
  // Forwards remote participants found (discovered again) and lost.
  class ParticipantWatcher : public fdds::DomainParticipantListener {
   public:
    explicit ParticipantWatcher(Impl* s) : s_(s) {}
    void on_participant_discovery(
        fdds::DomainParticipant*,
        eprosima::fastrtps::rtps::ParticipantDiscoveryInfo&& info) override {
      using I = eprosima::fastrtps::rtps::ParticipantDiscoveryInfo;
      if (info.status == I::REMOVED_PARTICIPANT || info.status == I::DROPPED_PARTICIPANT) {
        s_->OnParticipantLost(dds::PrefixOf(info.info.m_guid));
      } else if (info.status == I::DISCOVERED_PARTICIPANT) {
        s_->OnParticipantFound(dds::PrefixOf(info.info.m_guid));
      }
    }

   private:
    Impl* s_;
  };
  friend MatchListener;

  // Listener side (DDS threads).
  void OnActions(fdds::DataReader* r);
  void OnActionBatches(fdds::DataReader* r);
  void OnControls(fdds::DataReader* r);
  void OnMatched(std::map<GuidPrefix, int>* m, const GuidPrefix& p, int change);
  void OnParticipantLost(const GuidPrefix& p);
  void OnParticipantFound(const GuidPrefix& p);

  // One round over an inbox: participant news, controls and actions into
  // the engine, then its FinishRound (timeouts or tick, stepping,
  // publishing), replies aged, the status. Runs under round_mu_, on the
  // control thread or inline on the DDS thread that delivered lockstep
  // actions.
  void RunRound(Inbox& in);
  // Listener side of a lockstep action: runs the round inline when no other
  // round is running, else wakes the control thread.
  void Deliver();
  // Decodes one action sample's fields (all three transports).
  static ActionIn Decode(uint32_t env, uint64_t episode, uint32_t step, double v_mps,
                         double w_radps, const GuidPrefix& sender);
  Status CheckIdFree();
  void HandleControl(const ControlIn& in);
  // shm_epoch: the channel grant made for this control (0: none), reported
  // even when part of a RESET failed (the envs that did reset use it).
  // with_config: the reply carries the env config (CONTROL_GET_ENV_CONFIG).
  void Reply(const ControlIn& in, bool ok, const std::string& error,
             const std::vector<uint32_t>& envs, uint64_t shm_epoch = 0, bool with_config = false);
  // Reply table: the entry of `key` (made, evicting the least recently used
  // one when the table is full), its instance, aging, a participant's
  // entries, and the one place replies are written.
  ReplyEntry* ReplyEntryOf(const ReplyKey& key, int64_t now);
  void DropReplyEntry(std::map<ReplyKey, ReplyEntry>::iterator it);
  void AgeReplies(int64_t now);
  void ForgetParticipant(const GuidPrefix& p);
  void WriteReply(const msg::ControlReply& r);
  // Counts (and logs, within a budget) a DDS write that failed.
  void WriteFailed(const char* what);
  void PublishRow(int i, EnvOutput& o, int r);
  void FlushBatch();  // the observation and world-state batches of the round
  // Sends the world-state batch when it is full or old enough, or now.
  void FlushWorldBatch(bool force);
  void PublishStatus(msg::ServerState state);
  int64_t NextDeadline(int64_t now) const;
  bool Matched(bool batched, const GuidPrefix& p);
  void Shutdown();
  // Shared-memory channel: the thread that takes action batches from it.
  void ShmLoop();

  // RoundTransport (round state).
  void PrepareOutput(int env, EnvOutput* o) override;
  void Publish(int env, EnvOutput& o) override;
  bool CanReach(int, bool batched, const PeerId& peer) override { return Matched(batched, peer); }
  void Flush() override { FlushBatch(); }
  void BeginSteppedPublish(const std::vector<int>& envs) override;
  void SteppedEnvPublished(int env) override;
  uint64_t GrantChannel(const PeerId& peer) override;
  void RevokeChannel(const char* why) override;
  bool KnowsPeer(const PeerId& p) override;
  void ForgetPeer(const PeerId& p) override { ForgetParticipant(p); }

  ResolvedServerConfig cfg_;
  std::shared_ptr<Model> model_;
  std::unique_ptr<RoundEngine> engine_;
  const EnvHost* host_ = nullptr;  // engine_'s
  bool realtime_ = false;
  uint64_t instance_ = 0;
  uint64_t start_time_ns_ = 0;
  std::string data_partition_;
  std::string host_name_;
  // The env config played: its fingerprint (ServerStatus) and canonical
  // text (CONTROL_GET_ENV_CONFIG).
  uint64_t env_fingerprint_ = 0;
  std::string env_config_text_;

  // DDS entities (deleted with the participant).
  ParticipantWatcher participant_listener_{this};
  fdds::DomainParticipant* participant_ = nullptr;
  fdds::Publisher* status_pub_ = nullptr;
  fdds::Subscriber* status_sub_ = nullptr;
  fdds::Publisher* data_pub_ = nullptr;
  fdds::Subscriber* data_sub_ = nullptr;
  fdds::DataWriter* status_w_ = nullptr;
  fdds::DataReader* status_r_ = nullptr;
  fdds::DataWriter* obs_w_ = nullptr;
  fdds::DataWriter* batch_w_ = nullptr;
  fdds::DataWriter* world_w_ = nullptr;
  fdds::DataWriter* world_batch_w_ = nullptr;
  fdds::DataWriter* event_w_ = nullptr;
  fdds::DataWriter* reply_w_ = nullptr;
  fdds::DataReader* action_r_ = nullptr;
  fdds::DataReader* action_batch_r_ = nullptr;
  fdds::DataReader* control_r_ = nullptr;
  ActionListener action_listener_{this};
  BatchListener batch_listener_{this};
  ControlListener control_listener_{this};
  std::map<GuidPrefix, int> obs_matched_, batch_matched_, world_matched_, world_batch_matched_;
  MatchListener obs_match_{this, &obs_matched_};
  MatchListener batch_match_{this, &batch_matched_};
  MatchListener world_match_{this, &world_matched_};
  MatchListener world_batch_match_{this, &world_batch_matched_};
  std::vector<eprosima::fastrtps::rtps::InstanceHandle_t> obs_handles_, world_handles_,
      event_handles_;
  eprosima::fastrtps::rtps::InstanceHandle_t batch_handle_, world_batch_handle_, status_handle_;

  // Listener samples. Fast DDS may call one reader's listener from two
  // receive threads (SHM and UDP), hence a mutex per sample.
  std::mutex take_action_mu_, take_batch_mu_, take_control_mu_;
  msg::Action action_sample_;
  msg::ActionBatch action_batch_sample_;
  msg::Control control_sample_;

  // Inbox, guarded by mu_.
  std::mutex mu_;
  std::condition_variable cv_;
  Inbox inbox_;
  bool stop_ = false;
  mutable std::mutex match_mu_;  // guards the *_matched_ maps
  // Serialises rounds (all control-thread state below). Inline rounds save
  // the hand-over to the control thread: a thread wake, 20-30 us on the
  // paravirtualised 2-vCPU machines this runs on (docs/performance.md).
  std::mutex round_mu_;
  std::atomic<bool> inline_rounds_{false};
  Inbox listener_in_;

  // Round state (the adapter's part).
  std::vector<uint64_t> world_count_;
  int shm_per_flush_ = 0;    // channel rows per message this round; 0: one message
  int shm_since_flush_ = 0;  // channel envs published since the last message
  int64_t next_status_ns_ = 0;
  uint64_t heartbeat_seq_ = 0;
  uint64_t batch_seq_ = 0;
  msg::Observation obs_sample_;
  msg::ObservationBatch batch_sample_;
  // World states of this round for the batch topic: rows [0, world_rows_)
  // are this round's (the vector keeps its elements' capacity across rounds).
  msg::WorldStateBatch world_batch_;
  size_t world_rows_ = 0;
  int64_t world_first_ns_ = 0;  // when its first row came
  uint64_t world_batch_seq_ = 0;
  // Per env, decided in PrepareOutput: where its world states go.
  std::vector<uint8_t> world_to_env_, world_to_batch_;
  msg::ControlReply reply_sample_;
  msg::ServerStatus status_sample_;
  std::map<ReplyKey, ReplyEntry> replies_;
  std::map<std::string, ReplyInstance> reply_instances_;  // per client id
  int64_t next_age_ns_ = 0;
  // Server-level counters (control thread, except samples_lost_).
  uint64_t controls_received_ = 0;
  uint64_t controls_rejected_ = 0;
  std::atomic<uint64_t> other_server_actions_{0};  // counted by the listeners
  uint64_t writes_failed_ = 0;
  uint64_t log_rejected_ = 0, log_write_ = 0;
  std::atomic<uint64_t> samples_lost_{0};

  // Shared-memory lockstep channel (docs/protocol.md): the offer segment
  // (advertised, no data) and the current grant's data segment (its epoch
  // is the grant's). shm_ and shm_owner_ change in rounds, under shm_mu_
  // (the channel thread reads them); shm_writer_ is round state. Which
  // envs use the grant is the engine's (on_channel).
  std::unique_ptr<shm::Segment> shm_offer_;
  shm::Spec shm_spec_;
  std::shared_ptr<shm::Segment> shm_;
  std::string boot_id_;
  std::thread shm_thread_;
  std::atomic<bool> shm_stop_{false};
  std::mutex shm_mu_;
  std::condition_variable shm_cv_;
  uint64_t shm_last_epoch_ = 0;  // the latest grant's (epochs count from 1)
  GuidPrefix shm_owner_{};
  std::unique_ptr<shm::ObsWriter> shm_writer_;  // rows into shm_'s ring
  uint64_t shm_grants_ = 0;
  uint64_t shm_fallbacks_ = 0;
  std::atomic<uint64_t> shm_rejected_{0};
};

SimServer::Impl::~Impl() {
  shm_stop_ = true;
  shm_cv_.notify_all();
  if (shm_thread_.joinable()) shm_thread_.join();
  dds::DeleteParticipant(participant_);
}

// ------------------------------------------------------------- listeners --

ActionIn SimServer::Impl::Decode(uint32_t env, uint64_t episode, uint32_t step, double v_mps,
                                 double w_radps, const GuidPrefix& sender) {
  ActionIn a;
  a.env = env;
  a.episode = episode;
  a.step = step;
  a.a.v_mps = v_mps;
  a.a.w_radps = w_radps;
  a.sender = sender;
  return a;
}

void SimServer::Impl::OnActions(fdds::DataReader* r) {
  fdds::SampleInfo info;
  std::vector<ActionIn> got;
  std::unique_lock<std::mutex> take(take_action_mu_);
  while (r->take_next_sample(&action_sample_, &info) == ReturnCode_t::RETCODE_OK) {
    if (!info.valid_data) continue;
    if (action_sample_.server_id() != cfg_.server_id.c_str()) {
      ++other_server_actions_;
      continue;
    }
    const msg::Action& s = action_sample_;
    got.push_back(
        Decode(s.env_id(), s.episode_id(), s.step(), s.v_mps(), s.w_radps(), SenderOf(info)));
  }
  take.unlock();
  if (got.empty()) return;
  {
    std::lock_guard<std::mutex> lock(mu_);
    inbox_.actions.insert(inbox_.actions.end(), got.begin(), got.end());
  }
  Deliver();
}

void SimServer::Impl::Deliver() {
  if (inline_rounds_ && round_mu_.try_lock()) {
    {
      std::lock_guard<std::mutex> lock(mu_);
      if (stop_) {
        round_mu_.unlock();
        return;
      }
      std::swap(listener_in_, inbox_);
    }
    RunRound(listener_in_);
    listener_in_.Clear();
    round_mu_.unlock();
    return;
  }
  cv_.notify_one();
}

void SimServer::Impl::OnActionBatches(fdds::DataReader* r) {
  fdds::SampleInfo info;
  bool any = false;
  std::unique_lock<std::mutex> take(take_batch_mu_);
  while (r->take_next_sample(&action_batch_sample_, &info) == ReturnCode_t::RETCODE_OK) {
    if (!info.valid_data) continue;
    const GuidPrefix sender = SenderOf(info);
    if (action_batch_sample_.server_id() != cfg_.server_id.c_str()) {
      other_server_actions_ += action_batch_sample_.actions().size();
      continue;
    }
    std::lock_guard<std::mutex> lock(mu_);
    for (const msg::ActionEntry& e : action_batch_sample_.actions()) {
      inbox_.actions.push_back(
          Decode(e.env_id(), e.episode_id(), e.step(), e.v_mps(), e.w_radps(), sender));
    }
    any = true;
  }
  take.unlock();
  if (any) Deliver();
}

void SimServer::Impl::OnControls(fdds::DataReader* r) {
  fdds::SampleInfo info;
  bool any = false;
  std::lock_guard<std::mutex> take(take_control_mu_);
  while (r->take_next_sample(&control_sample_, &info) == ReturnCode_t::RETCODE_OK) {
    if (!info.valid_data) continue;
    std::lock_guard<std::mutex> lock(mu_);
    inbox_.controls.push_back(ControlIn{control_sample_, SenderOf(info)});
    any = true;
  }
  if (any) cv_.notify_one();
}

void SimServer::Impl::OnMatched(std::map<GuidPrefix, int>* m, const GuidPrefix& p, int change) {
  {
    std::lock_guard<std::mutex> lock(match_mu_);
    int& n = (*m)[p];
    n += change;
    if (n <= 0) m->erase(p);
  }
  {
    std::lock_guard<std::mutex> lock(mu_);
    inbox_.match_changed = true;
  }
  cv_.notify_one();
}

void SimServer::Impl::OnParticipantLost(const GuidPrefix& p) {
  {
    std::lock_guard<std::mutex> lock(mu_);
    inbox_.lost.push_back(p);
  }
  cv_.notify_one();
}

void SimServer::Impl::OnParticipantFound(const GuidPrefix& p) {
  {
    std::lock_guard<std::mutex> lock(mu_);
    inbox_.found.push_back(p);
  }
  cv_.notify_one();
}

void SimServer::Impl::Stop() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    stop_ = true;
  }
  cv_.notify_one();
}

// ----------------------------------------------------------------- setup --

Status SimServer::Impl::Init() {
  const auto& c = cfg_.cfg;
  realtime_ = c.mode() == server_config::MODE_REALTIME;
  instance_ = dds::RandomU64();
  if (instance_ == 0) instance_ = 1;
  start_time_ns_ = dds::WallTimeNs();
  char host[64] = {0};
  if (gethostname(host, sizeof(host) - 1) != 0) host[0] = '\0';
  host_name_ = host;

  // Model and envs.
  model_ = std::make_shared<Model>();
  NAVSAFE_RETURN_IF_ERROR(LoadModel(cfg_.env_config_path, model_.get()));
  const ObsLayout layout = MakeObsLayout(*model_);
  if (layout.size > int(msg::BOUND_OBS_DIM)) {
    return Status::InvalidArgument(cfg_.env_config_path + ": observation of " +
                                   std::to_string(layout.size) + " floats exceeds the protocol's " +
                                   std::to_string(msg::BOUND_OBS_DIM));
  }
  env_fingerprint_ = EnvFingerprint(model_->cfg);
  env_config_text_ = EnvConfigToText(model_->cfg);
  if (env_config_text_.size() > kMaxEnvConfigText) {
    spdlog::warn(
        "env config text of {} bytes exceeds the reply's {}: CONTROL_GET_ENV_CONFIG "
        "is refused (the fingerprint is still reported)",
        env_config_text_.size(), kMaxEnvConfigText);
  }
  HostOptions ho;
  ho.num_envs = c.num_envs();
  ho.base_seed = c.base_seed();
  ho.stream = c.evaluation_stream() ? SeedStream::kEvaluation : SeedStream::kTraining;
  ho.num_humans = c.num_humans();
  ho.stream_benchmark = c.stream_benchmark();
  ho.benchmark_set = c.benchmark_hard()       ? HardBenchmarkSet()
                     : c.benchmark_crossing() ? CrossingBenchmarkSet()
                                              : PaperBenchmarkSet();
  // Validated at load (server_config.cpp): a known name.
  if (!c.benchmark_set().empty()) BenchmarkSetByName(c.benchmark_set(), &ho.benchmark_set);
  ho.auto_reset = c.auto_reset();
  ho.realtime = realtime_;
  ho.scenario_dir = cfg_.scenario_dir;
  ho.state_hash = c.state_hash();
  EngineOptions eo;
  eo.realtime = realtime_;
  eo.realtime_rate_hz = c.realtime_rate_hz();
  eo.realtime_autostart = c.realtime_autostart();
  eo.action_timeout_s = c.action_timeout_s();
  eo.timeout_policy = ToEngine(c.timeout_policy());
  eo.command_timeout_s = c.command_timeout_s();
  eo.lost_policy = c.client_lost_policy() == server_config::CLIENT_LOST_RESET ? LostPolicy::kReset
                                                                              : LostPolicy::kPause;
  eo.client_lost_grace_s = c.client_lost_grace_s();
  eo.match_wait_s = c.match_wait_s();
  eo.allow_takeover = c.allow_takeover();
  eo.threads = c.threads();
  RoundTransport* transport = this;
  engine_ =
      std::make_unique<RoundEngine>(model_, ho, eo, transport, [] { return dds::MonotonicNs(); });
  NAVSAFE_RETURN_IF_ERROR(engine_->Init());
  host_ = &engine_->host();
  const int k = c.num_envs();
  world_count_.assign(k, 0);

  // DDS: participant, discovery topic in the experiment partition.
  dds::DdsOptions o = cfg_.dds;
  o.participant_name = "navsafe-server " + cfg_.server_id;
  NAVSAFE_RETURN_IF_ERROR(
      dds::CreateParticipant(o, &participant_listener_, fdds::StatusMask::none(), &participant_));
  fdds::Topic* t_status;
  dds::DataTopics topics;
  NAVSAFE_RETURN_IF_ERROR(dds::GetTopicOf<msg::ServerStatusPubSubType>(
      participant_, dds::kTopicServerStatus, &t_status));
  NAVSAFE_RETURN_IF_ERROR(dds::CreatePublisher(participant_, o.partition, &status_pub_));
  NAVSAFE_RETURN_IF_ERROR(dds::CreateSubscriber(participant_, o.partition, &status_sub_));
  NAVSAFE_RETURN_IF_ERROR(dds::CreateWriter(status_pub_, t_status, dds::kQosStatusWriter, nullptr,
                                            fdds::StatusMask::none(), &status_w_));
  NAVSAFE_RETURN_IF_ERROR(dds::CreateReader(status_sub_, t_status, dds::kQosStatusReader, nullptr,
                                            fdds::StatusMask::none(), &status_r_));
  status_sample_.server_id(cfg_.server_id);
  status_handle_ = status_w_->register_instance(&status_sample_);
  PublishStatus(msg::SERVER_STARTING);
  if (cfg_.explicit_id) NAVSAFE_RETURN_IF_ERROR(CheckIdFree());
  // The status reader is only needed for the id check.
  status_sub_->delete_datareader(status_r_);
  status_r_ = nullptr;

  // Data topics in the server's own partition.
  data_partition_ = dds::DataPartition(o.partition, cfg_.server_id);
  NAVSAFE_RETURN_IF_ERROR(dds::GetDataTopics(participant_, &topics));
  NAVSAFE_RETURN_IF_ERROR(dds::CreatePublisher(participant_, data_partition_, &data_pub_));
  NAVSAFE_RETURN_IF_ERROR(dds::CreateSubscriber(participant_, data_partition_, &data_sub_));
  const auto matched = fdds::StatusMask::publication_matched();
  NAVSAFE_RETURN_IF_ERROR(dds::CreateWriter(
      data_pub_, topics.observation, dds::kQosObservationWriter, &obs_match_, matched, &obs_w_));
  NAVSAFE_RETURN_IF_ERROR(dds::CreateWriter(data_pub_, topics.observation_batch,
                                            dds::kQosBatchWriter, &batch_match_, matched,
                                            &batch_w_));
  NAVSAFE_RETURN_IF_ERROR(dds::CreateWriter(
      data_pub_, topics.world_state, dds::kQosWorldStateWriter, &world_match_, matched, &world_w_));
  NAVSAFE_RETURN_IF_ERROR(dds::CreateWriter(data_pub_, topics.world_state_batch,
                                            dds::kQosWorldBatchWriter, &world_batch_match_, matched,
                                            &world_batch_w_));
  NAVSAFE_RETURN_IF_ERROR(dds::CreateWriter(data_pub_, topics.episode_event,
                                            dds::kQosEpisodeEventWriter, nullptr,
                                            fdds::StatusMask::none(), &event_w_));
  NAVSAFE_RETURN_IF_ERROR(dds::CreateWriter(data_pub_, topics.control_reply,
                                            dds::kQosControlReplyWriter, nullptr,
                                            fdds::StatusMask::none(), &reply_w_));
  const auto data = fdds::StatusMask::data_available() << fdds::StatusMask::sample_lost();
  NAVSAFE_RETURN_IF_ERROR(dds::CreateReader(data_sub_, topics.action, dds::kQosActionReader,
                                            &action_listener_, data, &action_r_));
  NAVSAFE_RETURN_IF_ERROR(dds::CreateReader(data_sub_, topics.action_batch,
                                            dds::kQosActionBatchReader, &batch_listener_, data,
                                            &action_batch_r_));
  NAVSAFE_RETURN_IF_ERROR(dds::CreateReader(data_sub_, topics.control, dds::kQosControlReader,
                                            &control_listener_, fdds::StatusMask::data_available(),
                                            &control_r_));

  // Instance handles, kept from register_instance (lookup_instance returned
  // empty handles in 2.9).
  msg::Observation ko;
  msg::WorldState kw;
  msg::EpisodeEvent ke;
  ko.server_id(cfg_.server_id);
  kw.server_id(cfg_.server_id);
  ke.server_id(cfg_.server_id);
  for (int i = 0; i < k; ++i) {
    ko.env_id(uint32_t(i));
    kw.env_id(uint32_t(i));
    ke.env_id(uint32_t(i));
    obs_handles_.push_back(obs_w_->register_instance(&ko));
    world_handles_.push_back(world_w_->register_instance(&kw));
    event_handles_.push_back(event_w_->register_instance(&ke));
  }
  batch_sample_.server_id(cfg_.server_id);
  batch_handle_ = batch_w_->register_instance(&batch_sample_);
  world_batch_.server_id(cfg_.server_id);
  world_batch_handle_ = world_batch_w_->register_instance(&world_batch_);
  world_batch_.server_instance(instance_);
  world_to_env_.assign(size_t(k), 0);
  world_to_batch_.assign(size_t(k), 0);
  obs_sample_.server_id(cfg_.server_id);
  obs_sample_.server_instance(instance_);
  batch_sample_.server_instance(instance_);
  batch_sample_.obs_dim(uint32_t(layout.size));
  boot_id_ = shm::BootId();
  // Under DDS Security no shared-memory lockstep channel: it is a side
  // channel outside authentication and access control (docs/security.md).
  if (!realtime_ && c.shm_channel() && !cfg_.dds.security_dir.empty()) {
    spdlog::info("DDS Security is on: no shared-memory lockstep channel; clients use DDS");
  } else if (!realtime_ && c.shm_channel()) {
    char name[64];
    std::snprintf(name, sizeof(name), "/navsafe-%d-%016llx", int(getpid()),
                  static_cast<unsigned long long>(instance_));
    shm_spec_.server_instance = instance_;
    shm_spec_.down_slots = uint32_t(c.shm_ring_slots());
    shm_spec_.down_slot_bytes = shm::ObsSlotBytes(2 * k, layout.size);
    shm_spec_.up_slots = uint32_t(c.shm_ring_slots());
    shm_spec_.up_slot_bytes = shm::ActSlotBytes(k);
    shm::Spec offer;  // a header and two one-slot rings: only to be mapped
    offer.server_instance = instance_;
    offer.down_slots = offer.up_slots = 1;
    offer.down_slot_bytes = offer.up_slot_bytes = 8;
    Status st = shm::Segment::Create(name, offer, &shm_offer_);
    if (!st.ok()) {
      spdlog::warn("no shared-memory lockstep channel ({}); clients use DDS", st.ToString());
      shm_offer_.reset();
    }
  }
  spdlog::info("navsafe-server '{}' ({}): {} envs, {} mode, domain {}, partition '{}', {} ({})",
               cfg_.server_id, cfg_.explicit_id ? "explicit id" : "derived id", k,
               realtime_ ? "real-time" : "lockstep", o.domain_id, data_partition_,
               dds::TransportName(o.transport), cfg_.env_config_path);
  return Status::Ok();
}

Status SimServer::Impl::CheckIdFree() {
  const int64_t end = dds::MonotonicNs() + SecondsToNs(cfg_.cfg.id_check_s());
  msg::ServerStatus s;
  fdds::SampleInfo info;
  while (dds::MonotonicNs() < end) {
    while (status_r_->take_next_sample(&s, &info) == ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data || s.server_id() != cfg_.server_id.c_str()) continue;
      if (s.instance() == instance_) continue;
      // The older one keeps the id: a RUNNING server always, a STARTING one
      // when it started first (ties broken by instance).
      const bool older = s.state() == msg::SERVER_RUNNING ||
                         (s.state() == msg::SERVER_STARTING &&
                          (s.start_time_ns() < start_time_ns_ ||
                           (s.start_time_ns() == start_time_ns_ && s.instance() < instance_)));
      if (older) {
        return Status::Unavailable(
            "server id '" + cfg_.server_id + "' is already in use by a live server (host '" +
            std::string(s.host().c_str()) + "', pid " + std::to_string(s.pid()) + ") in domain " +
            std::to_string(cfg_.dds.domain_id) + ", partition '" + cfg_.dds.partition +
            "'; choose another server_id or leave it empty to derive one");
      }
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return Status::Ok();
}

// --------------------------------------------------------------- control --

bool SimServer::Impl::Matched(bool batched, const GuidPrefix& p) {
  std::lock_guard<std::mutex> lock(match_mu_);
  const auto& m = batched ? batch_matched_ : obs_matched_;
  return m.count(p) != 0;
}

void SimServer::Impl::PrepareOutput(int i, EnvOutput* o) {
  const int every = cfg_.cfg.world_state_every();
  bool to_env = false, to_batch = false;
  if (every > 0) {
    std::lock_guard<std::mutex> lock(match_mu_);
    to_env = !world_matched_.empty();
    to_batch = !world_batch_matched_.empty();
  }
  o->want_world = (to_env || to_batch) && (world_count_[i]++ % uint64_t(every) == 0);
  world_to_env_[i] = to_env;
  world_to_batch_[i] = to_batch;
}

void SimServer::Impl::PublishRow(int i, EnvOutput& o, int r) {
  if (o.want_world) {
    msg::WorldState& w = o.world[r];
    w.server_id(cfg_.server_id);
    w.server_instance(instance_);
    if (world_to_env_[i] && world_w_->write(&w, world_handles_[i]) != ReturnCode_t::RETCODE_OK)
      WriteFailed("world state");
    if (world_to_batch_[i]) {
      if (world_rows_ == size_t(msg::BOUND_WORLD_BATCH_ROWS)) FlushWorldBatch(true);
      if (world_rows_ == 0) world_first_ns_ = dds::MonotonicNs();
      auto& states = world_batch_.states();
      // Moved, not copied: o.world[r] is refilled before its next use.
      if (world_rows_ < states.size()) {
        std::swap(states[world_rows_], w);
      } else {
        states.push_back(std::move(w));
      }
      ++world_rows_;
    }
  }
  if (host_->batched(i)) {
    if (shm_writer_ && engine_->on_channel(i)) {
      // Straight into the ring; a full ring sends the row over DDS (the
      // client reads both).
      if (float* dst = shm_writer_->AddRow(o.header[r])) {
        std::memcpy(dst, o.row(r), sizeof(float) * size_t(o.dim));
        return;
      }
      if (shm_fallbacks_++ == 0) {
        spdlog::warn("shared-memory channel full ({} messages unread): rows go over DDS",
                     shm_spec_.down_slots);
      }
    }
    batch_sample_.headers().push_back(o.header[r]);
    auto& f = batch_sample_.obs();
    f.insert(f.end(), o.row(r), o.row(r) + o.dim);
    return;
  }
  obs_sample_.env_id(uint32_t(i));
  obs_sample_.header(o.header[r]);
  obs_sample_.obs().assign(o.row(r), o.row(r) + o.dim);
  if (obs_w_->write(&obs_sample_, obs_handles_[i]) != ReturnCode_t::RETCODE_OK) {
    WriteFailed("observation");
  }
}

void SimServer::Impl::Publish(int i, EnvOutput& o) {
  int r = 0;
  if (o.has_end) {
    if (o.rows > 0) PublishRow(i, o, r++);
    o.end.server_id(cfg_.server_id);
    o.end.server_instance(instance_);
    if (event_w_->write(&o.end, event_handles_[i]) != ReturnCode_t::RETCODE_OK)
      WriteFailed("episode end event");
  }
  if (o.has_start) {
    o.start.server_id(cfg_.server_id);
    o.start.server_instance(instance_);
    if (event_w_->write(&o.start, event_handles_[i]) != ReturnCode_t::RETCODE_OK)
      WriteFailed("episode start event");
  }
  for (; r < o.rows; ++r) PublishRow(i, o, r);
}

void SimServer::Impl::FlushWorldBatch(bool force) {
  if (world_rows_ == 0) return;
  if (!force && world_rows_ < size_t(cfg_.cfg.world_batch_rows()) &&
      dds::MonotonicNs() - world_first_ns_ < SecondsToNs(cfg_.cfg.world_batch_max_age_s()))
    return;
  world_batch_.states().resize(world_rows_);
  world_batch_.batch_seq(++world_batch_seq_);
  if (world_batch_w_->write(&world_batch_, world_batch_handle_) != ReturnCode_t::RETCODE_OK) {
    WriteFailed("world-state batch");
  }
  world_rows_ = 0;
}

void SimServer::Impl::FlushBatch() {
  // Observations first: the client computes its next actions while the
  // world states go out (they are off the lockstep's critical path). The
  // channel's rows first of all.
  if (shm_writer_) shm_writer_->Flush();
  if (!batch_sample_.headers().empty()) {
    batch_sample_.batch_seq(++batch_seq_);
    if (batch_w_->write(&batch_sample_, batch_handle_) != ReturnCode_t::RETCODE_OK) {
      WriteFailed("observation batch");
    }
    batch_sample_.headers().clear();
    batch_sample_.obs().clear();
  }
  FlushWorldBatch(false);
}

bool SimServer::Impl::KnowsPeer(const PeerId& p) {
  auto it = replies_.lower_bound(ReplyKey{p, ""});
  return it != replies_.end() && it->first.prefix == p;
}

void SimServer::Impl::WriteFailed(const char* what) {
  ++writes_failed_;
  if (LogBudget(&log_write_)) {
    spdlog::warn("{} write failed ({} DDS write(s) failed so far)", what, writes_failed_);
  }
}

SimServer::Impl::ReplyEntry* SimServer::Impl::ReplyEntryOf(const ReplyKey& key, int64_t now) {
  auto it = replies_.find(key);
  if (it == replies_.end()) {
    if (replies_.size() >= size_t(cfg_.cfg.reply_table_size())) {
      auto lru = replies_.begin();
      for (auto j = replies_.begin(); j != replies_.end(); ++j) {
        if (j->second.last_ns < lru->second.last_ns) lru = j;
      }
      DropReplyEntry(lru);
    }
    it = replies_.emplace(key, ReplyEntry()).first;
    ReplyInstance& inst = reply_instances_[key.client];
    if (inst.refs++ == 0) {
      msg::ControlReply k;
      k.server_id(cfg_.server_id);
      k.client_id(key.client);
      inst.handle = reply_w_->register_instance(&k);
    }
  }
  it->second.last_ns = now;
  return &it->second;
}

void SimServer::Impl::DropReplyEntry(std::map<ReplyKey, ReplyEntry>::iterator it) {
  auto inst = reply_instances_.find(it->first.client);
  if (inst != reply_instances_.end() && --inst->second.refs <= 0) {
    // Frees the writer's instance (once acknowledged) and tells readers
    // the instance has no writer.
    msg::ControlReply k;
    k.server_id(cfg_.server_id);
    k.client_id(it->first.client);
    if (inst->second.handle != eprosima::fastrtps::rtps::c_InstanceHandle_Unknown &&
        reply_w_->unregister_instance(&k, inst->second.handle) != ReturnCode_t::RETCODE_OK) {
      WriteFailed("control reply unregister");
    }
    reply_instances_.erase(inst);
  }
  replies_.erase(it);
}

void SimServer::Impl::AgeReplies(int64_t now) {
  const int64_t quiet = SecondsToNs(cfg_.cfg.client_quiet_s());
  for (auto it = replies_.begin(); it != replies_.end();) {
    auto next = std::next(it);
    if (now - it->second.last_ns >= quiet) DropReplyEntry(it);
    it = next;
  }
}

void SimServer::Impl::ForgetParticipant(const GuidPrefix& p) {
  for (auto it = replies_.lower_bound(ReplyKey{p, ""});
       it != replies_.end() && it->first.prefix == p;) {
    auto next = std::next(it);
    DropReplyEntry(it);
    it = next;
  }
}

void SimServer::Impl::WriteReply(const msg::ControlReply& r) {
  auto inst = reply_instances_.find(r.client_id().c_str());
  const bool ok =
      inst != reply_instances_.end() &&
              inst->second.handle != eprosima::fastrtps::rtps::c_InstanceHandle_Unknown
          ? reply_w_->write(const_cast<msg::ControlReply*>(&r), inst->second.handle) ==
                ReturnCode_t::RETCODE_OK
          : reply_w_->write(const_cast<msg::ControlReply*>(&r));  // bool in Fast DDS 2.9
  if (!ok) WriteFailed("control reply");
}

void SimServer::Impl::Reply(const ControlIn& in, bool ok, const std::string& error,
                            const std::vector<uint32_t>& envs, uint64_t shm_epoch,
                            bool with_config) {
  const msg::Control& c = in.c;
  if (!ok) {
    ++controls_rejected_;
    if (LogBudget(&log_rejected_)) {
      spdlog::warn("control {} from '{}' ({}) rejected: {} ({} rejected so far)", int(c.command()),
                   c.client_id().c_str(), dds::PrefixToString(in.sender), error,
                   controls_rejected_);
    }
  }
  reply_sample_.server_id(cfg_.server_id);
  reply_sample_.client_id(c.client_id());
  reply_sample_.server_instance(instance_);
  reply_sample_.request_id(c.request_id());
  reply_sample_.ok(ok);
  reply_sample_.error(error.substr(0, 255));
  reply_sample_.env_ids(envs);
  reply_sample_.shm_epoch(shm_epoch);
  reply_sample_.env_fingerprint(with_config ? env_fingerprint_ : 0);
  if (with_config) {
    reply_sample_.env_config().assign(env_config_text_.begin(), env_config_text_.end());
  } else {
    reply_sample_.env_config().clear();
  }
  ReplyEntry* e = ReplyEntryOf(ReplyKey{in.sender, c.client_id().c_str()}, dds::MonotonicNs());
  WriteReply(reply_sample_);
  spdlog::debug("reply to '{}' request {}: {}", c.client_id().c_str(), c.request_id(),
                ok ? "ok" : error);
  e->request_id = c.request_id();
  e->reply = reply_sample_;
}

void SimServer::Impl::HandleControl(const ControlIn& in) {
  const msg::Control& c = in.c;
  ++controls_received_;
  spdlog::debug("control {} from '{}' ({}), request {}", int(c.command()), c.client_id().c_str(),
                dds::PrefixToString(in.sender), c.request_id());
  if (c.server_id() != cfg_.server_id.c_str()) {
    ++controls_rejected_;  // not for us (a client publishing in our partition by mistake)
    return;
  }
  // Under DDS Security the sender's GUID prefix is bound to its
  // certificate, hence to its role: takeover, SET_STAGE and scheduling rest
  // on that, not on flags a peer sets (docs/security.md).
  if (!cfg_.dds.security_dir.empty()) {
    Status auth = dds::AuthorizeControl(dds::RoleOfPrefix(in.sender), c);
    if (!auth.ok()) return Reply(in, false, auth.message(), {});
  }
  engine_->PeerAlive(in.sender);
  // Retries carry the same request id: answer again, do not redo.
  const std::string client = c.client_id().c_str();
  if (auto it = replies_.find(ReplyKey{in.sender, client});
      it != replies_.end() && c.request_id() != 0 && c.request_id() <= it->second.request_id) {
    it->second.last_ns = dds::MonotonicNs();
    if (c.request_id() == it->second.request_id) WriteReply(it->second.reply);
    return;
  }
  if (c.command() == msg::CONTROL_GET_ENV_CONFIG) {
    if (env_config_text_.size() > kMaxEnvConfigText) {
      return Reply(in, false,
                   "the env config's text (" + std::to_string(env_config_text_.size()) +
                       " bytes) exceeds the reply's " + std::to_string(kMaxEnvConfigText),
                   {});
    }
    return Reply(in, true, "", {}, 0, true);
  }
  ControlRequest r;
  r.command = c.command();
  r.sender = in.sender;
  r.client_id = client;
  r.env_ids.assign(c.env_ids().begin(), c.env_ids().end());
  r.takeover = c.takeover();
  r.keep_owner = c.keep_owner();
  r.batched = c.batched();
  r.channel = c.shm();
  r.reset.source = c.reset_source();
  r.reset.seed = c.seed();
  r.reset.scenario = c.scenario().c_str();
  r.reset.num_humans = c.num_humans();
  r.reset.evaluation = c.evaluation();
  r.reset.request_id = c.request_id();
  r.stage = c.stage();
  const ControlResult res = engine_->Control(r);
  Reply(in, res.ok, res.error, res.envs, res.channel_epoch);
}

void SimServer::Impl::BeginSteppedPublish(const std::vector<int>& envs) {
  // The channel's rows are written only after every env of the round has
  // stepped: writing a row stalls on the ring lines the client last read
  // (their ownership moves back across cores), and between env steps those
  // stalls slowed the steps as well (performance.md). A round of all of the
  // holder's channel envs goes out in messages of a few envs, so that the
  // client copies the first rows out while the server writes the rest. A
  // round of only some of them (a client with groups of envs in flight)
  // goes out as one message (FlushBatch): the client reads it while the
  // server steps the next group, and each commit in between would cost the
  // server a cache line the client polls.
  shm_per_flush_ = 0;
  shm_since_flush_ = 0;
  if (!shm_writer_) return;
  int in_round = 0, granted = 0;
  for (int i : envs) in_round += engine_->on_channel(i);
  for (int i = 0; i < host_->num_envs(); ++i) granted += engine_->on_channel(i);
  if (in_round == granted) shm_per_flush_ = kShmRowsPerFlush;
}

void SimServer::Impl::SteppedEnvPublished(int i) {
  if (shm_per_flush_ > 0 && engine_->on_channel(i) && ++shm_since_flush_ == shm_per_flush_) {
    shm_writer_->Flush();
    shm_since_flush_ = 0;
  }
}

void SimServer::Impl::PublishStatus(msg::ServerState state) {
  msg::ServerStatus& s = status_sample_;
  s.server_id(cfg_.server_id);
  s.instance(instance_);
  s.start_time_ns(start_time_ns_);
  s.heartbeat_seq(++heartbeat_seq_);
  s.explicit_id(cfg_.explicit_id);
  s.host(host_name_.substr(0, 63));
  s.pid(uint32_t(getpid()));
  s.state(state);
  s.mode(realtime_ ? msg::MODE_REALTIME : msg::MODE_LOCKSTEP);
  s.data_partition(dds::DataPartition(cfg_.dds.partition, cfg_.server_id).substr(0, 127));
  const GuidPrefix p = dds::PrefixOf(participant_->guid());
  for (size_t b = 0; b < p.size(); ++b) s.participant_guid_prefix()[b] = p[b];
  const auto& m = *model_;
  s.profile(m.cfg.profile().substr(0, 31));
  s.dt_s(m.cfg.world().dt_s());
  s.max_steps(uint32_t(m.cfg.world().max_steps()));
  s.v_min_mps(m.cfg.robot().v_min_mps());
  s.v_max_mps(m.cfg.robot().v_max_mps());
  s.w_min_radps(m.cfg.robot().w_min_radps());
  s.w_max_radps(m.cfg.robot().w_max_radps());
  s.robot_radius_m(m.cfg.robot().radius_m());
  s.goal_radius_m(m.cfg.scenario().goal_radius_m());
  s.observation_zone_model(int32_t(m.cfg.observation().zone_model()));
  s.reward_variant(int32_t(m.cfg.reward().variant()));
  s.benchmark_set(host_->options().benchmark_set.id);
  s.lidar_first_beam_rad(m.cfg.lidar().first_beam_rad());
  s.lidar_range_max_m(m.cfg.lidar().range_max_m());
  s.realtime_rate_hz(realtime_ ? (engine_->tick_hz() > 0.0 ? engine_->tick_hz() : 1.0) : 0.0);
  s.action_timeout_s(cfg_.cfg.action_timeout_s());
  s.auto_reset(realtime_ || cfg_.cfg.auto_reset());
  s.num_envs(uint32_t(host_->num_envs()));
  const ObsLayout& l = host_->layout();
  msg::ObsLayout& ml = s.layout();
  ml.num_beams(uint32_t(l.num_beams));
  ml.max_humans(uint32_t(l.max_humans));
  ml.class_capacity(uint32_t(l.class_capacity));
  ml.human_dim(uint32_t(l.human_dim));
  ml.scan_offset(uint32_t(l.scan_offset));
  ml.humans_offset(uint32_t(l.humans_offset));
  ml.mask_offset(uint32_t(l.mask_offset));
  ml.robot_offset(uint32_t(l.robot_offset));
  ml.size(uint32_t(l.size));
  s.class_names().clear();
  for (size_t c = 0; c < m.classes.size() && c < msg::BOUND_CLASSES; ++c) {
    s.class_names().push_back(m.classes[c].name.substr(0, 31));
  }
  const HostCounters& hc = host_->counters();
  const EnvCounters ec = host_->SumEnvCounters();
  msg::ServerCounters& sc = s.counters();
  const uint64_t other = other_server_actions_.load();
  sc.actions_received(hc.actions_received + other);
  sc.actions_applied(hc.actions_applied);
  sc.actions_late(hc.actions_late);
  sc.actions_duplicate(hc.actions_duplicate);
  sc.actions_foreign(hc.actions_foreign + other);
  sc.actions_malformed(hc.actions_malformed);
  sc.action_timeouts(hc.action_timeouts);
  sc.actions_clamped(ec.actions_clamped);
  sc.actions_nonfinite(ec.actions_nonfinite);
  sc.controls_received(controls_received_);
  sc.controls_rejected(controls_rejected_);
  sc.steps(host_->total_steps());
  sc.episodes(host_->total_episodes());
  sc.clients_lost(engine_->counters().clients_lost);
  sc.reader_sample_lost(samples_lost_.load());
  sc.samples_malformed(dds::MalformedSampleCounter().load());
  sc.shm_grants(shm_grants_);
  sc.shm_rejected(shm_rejected_.load());
  sc.shm_fallbacks(shm_fallbacks_);
  sc.writes_failed(writes_failed_);
  sc.reply_instances(reply_instances_.size());
  sc.takeovers(engine_->counters().takeovers);
  sc.lost_deferred(engine_->counters().lost_deferred);
  s.envs().resize(size_t(host_->num_envs()));
  for (int i = 0; i < host_->num_envs(); ++i) {
    msg::EnvStatus& e = s.envs()[size_t(i)];
    e.env_id(uint32_t(i));
    e.phase(host_->phase(i));
    e.episode_id(host_->episode_id(i));
    e.step(uint32_t(host_->step(i)));
    e.owner(host_->owner(i).set ? host_->owner(i).client_id.substr(0, 47) : std::string());
    e.batched(host_->batched(i));
    e.shm(engine_->on_channel(i));
  }
  s.shm_segment(shm_offer_ ? shm_offer_->name() : std::string());
  s.boot_id(boot_id_);
  s.env_fingerprint(env_fingerprint_);
  if (status_w_->write(&status_sample_, status_handle_) != ReturnCode_t::RETCODE_OK)
    WriteFailed("server status");
}

int64_t SimServer::Impl::NextDeadline(int64_t now) const {
  int64_t d = std::min(next_status_ns_, engine_->NextDeadline(now));
  // Pending world states go out by their age even when no round comes. An
  // inline round may start a batch while this thread sleeps: with a reader
  // matched, wake at least every max(age, 10 ms) (a batch is then at most
  // two ages late).
  const int64_t age_ns = SecondsToNs(cfg_.cfg.world_batch_max_age_s());
  if (world_rows_ > 0) {
    d = std::min(d, world_first_ns_ + age_ns);
  } else {
    std::lock_guard<std::mutex> lock(match_mu_);
    if (!world_batch_matched_.empty())
      d = std::min(d, now + std::max<int64_t>(age_ns, 10 * 1000 * 1000));
  }
  if (!replies_.empty()) d = std::min(d, next_age_ns_);
  return std::max(d, now);
}

void SimServer::Impl::RunRound(Inbox& in) {
  for (const GuidPrefix& p : in.lost) engine_->PeerLost(p);
  for (const GuidPrefix& p : in.found) engine_->PeerAlive(p);
  for (const ControlIn& ci : in.controls) HandleControl(ci);
  for (const ActionIn& a : in.actions) engine_->Offer(a);
  if (in.match_changed || !in.controls.empty()) engine_->RecheckHeld();
  engine_->FinishRound();
  const int64_t now = dds::MonotonicNs();
  if (now >= next_age_ns_) {
    AgeReplies(now);
    next_age_ns_ = now + kNsPerS / 2;
  }
  if (now >= next_status_ns_) {
    PublishStatus(msg::SERVER_RUNNING);
    next_status_ns_ = now + SecondsToNs(cfg_.cfg.status_period_s());
  }
}

Status SimServer::Impl::Run() {
  const int64_t now = dds::MonotonicNs();
  const auto& c = cfg_.cfg;
  NAVSAFE_RETURN_IF_ERROR(engine_->Start());
  PublishStatus(msg::SERVER_RUNNING);
  next_status_ns_ = now + SecondsToNs(c.status_period_s());
  inline_rounds_ = !realtime_;
  if (shm_offer_) shm_thread_ = std::thread([this] { ShmLoop(); });
  Inbox in;
  for (;;) {
    int64_t deadline;
    {
      // Round state is read under round_mu_; an inline round may change it
      // while this thread sleeps, which NextDeadline allows for.
      std::lock_guard<std::mutex> round(round_mu_);
      deadline = NextDeadline(dds::MonotonicNs());
    }
    {
      std::unique_lock<std::mutex> lock(mu_);
      const auto tp = std::chrono::steady_clock::time_point(std::chrono::nanoseconds(deadline));
      cv_.wait_until(lock, tp, [this] { return stop_ || !inbox_.Empty(); });
      if (stop_) break;
    }
    std::lock_guard<std::mutex> round(round_mu_);
    {
      std::lock_guard<std::mutex> lock(mu_);
      std::swap(in, inbox_);
    }
    RunRound(in);
    in.Clear();
  }
  shm_stop_ = true;
  shm_cv_.notify_all();
  if (shm_thread_.joinable()) shm_thread_.join();
  std::lock_guard<std::mutex> round(round_mu_);
  Shutdown();
  return Status::Ok();
}

uint64_t SimServer::Impl::GrantChannel(const PeerId& client) {
  if (!shm_offer_) return 0;
  // A fresh data segment per grant: the previous holder's rings are never
  // shared with the new one.
  shm::Spec spec = shm_spec_;
  spec.epoch = shm_last_epoch_ + 1;
  std::unique_ptr<shm::Segment> seg;
  Status st =
      shm::Segment::Create(shm_offer_->name() + "-" + std::to_string(spec.epoch), spec, &seg);
  if (!st.ok()) {
    spdlog::warn("shared-memory channel not granted: {}", st.ToString());
    return 0;
  }
  if (shm_writer_) shm_writer_->Flush();  // the previous holder's last rows
  shm_writer_ = std::make_unique<shm::ObsWriter>(seg.get(), uint32_t(host_->layout().size));
  std::lock_guard<std::mutex> lock(shm_mu_);
  shm_ = std::move(seg);
  shm_last_epoch_ = spec.epoch;
  shm_owner_ = client;
  ++shm_grants_;
  shm_cv_.notify_all();
  spdlog::info("shared-memory channel granted to {} (epoch {})", dds::PrefixToString(client),
               shm_last_epoch_);
  return shm_last_epoch_;
}

void SimServer::Impl::RevokeChannel(const char* why) {
  spdlog::info("shared-memory channel grant {} ended: {}", engine_->channel_epoch(), why);
  shm_writer_.reset();
  std::lock_guard<std::mutex> lock(shm_mu_);
  shm_.reset();
  shm_owner_ = GuidPrefix{};
}

void SimServer::Impl::ShmLoop() {
  const int64_t max_poll_ns = int64_t(cfg_.cfg.shm_poll_us()) * 1000;
  const int64_t sleep_ns = 50 * 1000 * 1000;  // bounds how long a stop waits
  // How long the client takes to answer a round (moving average): polling
  // pays only when the answer comes within the budget. A learner that runs
  // its policy for a millisecond between steps gets a sleeping server, not
  // one that holds a core it needs for inference; a fast client gets the
  // whole budget (a shorter one would sleep on every hiccup, and waking a
  // thread on an idle vCPU costs 100-500 us here).
  int64_t answer_ns = 0;
  int64_t round_end_ns = 0;
  std::vector<ActionIn> got;
  while (!shm_stop_) {
    std::shared_ptr<shm::Segment> seg;
    GuidPrefix owner;
    {
      std::unique_lock<std::mutex> lock(shm_mu_);
      shm_cv_.wait_for(lock, std::chrono::nanoseconds(sleep_ns),
                       [this] { return shm_stop_ || shm_ != nullptr; });
      if (!shm_) continue;
      seg = shm_;
      owner = shm_owner_;
    }
    const int64_t poll_ns = answer_ns < max_poll_ns ? max_poll_ns : 0;
    if (!seg->Wait(shm::Dir::kUp, poll_ns, sleep_ns)) continue;
    got.clear();
    uint32_t bytes = 0;
    bool corrupt = false;
    while (const uint8_t* p = seg->BeginRead(shm::Dir::kUp, &bytes, &corrupt)) {
      shm::ActMsgHeader h;
      const shm::ActEntry* e = nullptr;
      Status st = shm::ParseActMsg(p, bytes, &h, &e);
      if (!st.ok() || h.epoch != seg->epoch()) {
        ++shm_rejected_;
        spdlog::debug("shared-memory action message dropped: {}",
                      st.ok() ? "not of the current grant" : st.message());
      } else {
        // The client's own send time, not this thread's wake-up: a slow
        // wake-up must not make the next one likelier.
        if (round_end_ns != 0 && h.sent_ns >= round_end_ns) {
          const int64_t gap = std::min<int64_t>(h.sent_ns - round_end_ns, sleep_ns);
          answer_ns = answer_ns == 0 ? gap : answer_ns + (gap - answer_ns) / 8;
        }
        for (uint32_t k = 0; k < h.count; ++k) {
          got.push_back(
              Decode(e[k].env_id, e[k].episode_id, e[k].step, e[k].v_mps, e[k].w_radps, owner));
        }
      }
      seg->EndRead(shm::Dir::kUp);
    }
    if (corrupt) {
      ++shm_rejected_;
      spdlog::warn("shared-memory action ring had impossible indices; skipped to its head");
    }
    if (got.empty()) continue;
    {
      std::lock_guard<std::mutex> lock(mu_);
      inbox_.actions.insert(inbox_.actions.end(), got.begin(), got.end());
    }
    Deliver();
    round_end_ns = dds::MonotonicNs();
  }
}

void SimServer::Impl::Shutdown() {
  const int ended = engine_->Shutdown();
  FlushBatch();
  FlushWorldBatch(true);
  PublishStatus(msg::SERVER_STOPPING);
  // Give readers up to 1.5 s in all to acknowledge the final samples (a
  // crashed client still matched until its lease ends must not hold us).
  const int64_t until = dds::MonotonicNs() + SecondsToNs(1.5);
  for (fdds::DataWriter* w : {obs_w_, batch_w_, world_batch_w_, event_w_, reply_w_, status_w_}) {
    const int64_t left = until - dds::MonotonicNs();
    if (w == nullptr || left <= 0) continue;
    w->wait_for_acknowledgments(
        eprosima::fastrtps::Duration_t(int32_t(left / kNsPerS), uint32_t(left % kNsPerS)));
  }
  spdlog::info("navsafe-server '{}' stopped: {} episode(s) ended as aborted, {} steps",
               cfg_.server_id, ended, host_->total_steps());
}

// ------------------------------------------------------------- SimServer --

SimServer::SimServer(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
SimServer::~SimServer() = default;

Status SimServer::Create(const ResolvedServerConfig& cfg, std::unique_ptr<SimServer>* out) {
  auto impl = std::make_unique<Impl>(cfg);
  NAVSAFE_RETURN_IF_ERROR(impl->Init());
  out->reset(new SimServer(std::move(impl)));
  return Status::Ok();
}

Status SimServer::Run() { return impl_->Run(); }
void SimServer::Stop() { impl_->Stop(); }
const std::string& SimServer::server_id() const { return impl_->id(); }
uint64_t SimServer::instance() const { return impl_->instance(); }

}  // namespace server
}  // namespace navsafe
