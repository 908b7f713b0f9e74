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

#include "navsafe/common/model.h"
#include "navsafe/idl/shm_lockstep.h"
#include "navsafe/msg/protocolPubSubTypes.h"
#include "navsafe/server/env_host.h"
#include "navsafe/server/step_pool.h"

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

class SimServer::Impl {
 public:
  explicit Impl(const ResolvedServerConfig& cfg) : cfg_(cfg) {}
  ~Impl();

  Status Init();
  Status Run();
  void Stop();

  const std::string& id() const { return cfg_.server_id; }
  uint64_t instance() const { return instance_; }

 private:
  // Samples handed over by listeners.
  struct ActionIn {
    uint32_t env = 0;
    uint64_t episode = 0;
    uint32_t step = 0;
    Action a;
    GuidPrefix sender{};
    bool other_server = false;
  };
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

  // Listeners: hand data over, never run the simulation.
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

  // Control logic: one round over an inbox (controls, actions, timeouts,
  // ticks, stepping, publishing). Runs under round_mu_, on the control
  // thread or inline on the DDS thread that delivered lockstep actions.
  void RunRound(Inbox& in);
  // Listener side of a lockstep action: runs the round inline when no other
  // round is running, else wakes the control thread.
  void Deliver();
  Status CheckIdFree();
  void HandleLost(const GuidPrefix& p);
  // A participant reported gone: an owner's loss waits client_lost_grace_s
  // for a sign of life from its prefix (Alive) before HandleLost.
  void Lost(const GuidPrefix& p, int64_t now);
  void Alive(const GuidPrefix& p);
  void ApplyDueLosses(int64_t now);
  bool Owns(const GuidPrefix& p) const;
  void HandleControl(const ControlIn& in);
  // shm_epoch: the channel grant made for this control (0: none), reported
  // even when part of a RESET failed (the envs that did reset use it).
  void Reply(const ControlIn& in, bool ok, const std::string& error,
             const std::vector<uint32_t>& envs, uint64_t shm_epoch = 0);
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
  void HandleAction(const ActionIn& in, int64_t now);
  void CheckTimeouts(int64_t now);
  void Tick(int64_t now);
  void StepReady();
  void Emit(int i, const GuidPrefix* gate, int64_t now);
  void Publish(int i, EnvOutput& o, int64_t now);
  void PublishRow(int i, EnvOutput& o, int r);
  void FlushBatch();  // the observation and world-state batches of the round
  // Sends the world-state batch when it is full or old enough, or now.
  void FlushWorldBatch(bool force);
  void CheckGates(int64_t now, bool force);
  void PublishStatus(msg::ServerState state);
  int64_t NextDeadline(int64_t now) const;
  bool Matched(bool batched, const GuidPrefix& p);
  void PrepareOutput(int i);
  void Shutdown();
  // Shared-memory channel: the thread that takes action batches from it;
  // a grant to a client (round state, under shm_mu_ for the thread).
  void ShmLoop();
  bool GrantShm(const GuidPrefix& client);
  void RevokeShm(const char* why);
  // The current grant's epoch (0: none); in rounds.
  uint64_t ShmEpoch() const { return shm_ ? shm_->epoch() : 0; }

  ResolvedServerConfig cfg_;
  std::shared_ptr<Model> model_;
  std::unique_ptr<EnvHost> host_;
  std::unique_ptr<StepPool> pool_;
  bool realtime_ = false;
  uint64_t instance_ = 0;
  uint64_t start_time_ns_ = 0;
  std::string data_partition_;
  std::string host_name_;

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

  // Control-thread state.
  std::vector<EnvOutput> out_;
  std::vector<EnvOutput> gated_out_;
  std::vector<bool> gated_;
  std::vector<GuidPrefix> gate_prefix_;
  std::vector<int64_t> gate_deadline_;
  std::vector<int64_t> published_ns_;  // lockstep: when the obs to answer went out (0 = none)
  std::vector<int64_t> command_ns_;    // real time: when the latest command arrived
  std::vector<bool> stale_counted_;    // real time: its staleness is counted
  std::vector<uint64_t> world_count_;
  std::vector<int> ready_;
  std::vector<msg::ActionSource> ready_source_;
  std::vector<bool> is_ready_;
  int64_t next_status_ns_ = 0;
  int64_t next_tick_ns_ = 0;
  int64_t tick_ns_ = 0;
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
  // Owners reported gone: when their loss applies (client_lost_grace_s).
  std::map<GuidPrefix, int64_t> pending_lost_;
  int64_t next_age_ns_ = 0;
  // Server-level counters (control thread, except samples_lost_).
  uint64_t controls_received_ = 0;
  uint64_t controls_rejected_ = 0;
  uint64_t clients_lost_ = 0;
  uint64_t other_server_actions_ = 0;
  uint64_t writes_failed_ = 0;
  uint64_t takeovers_ = 0;
  uint64_t lost_deferred_ = 0;
  uint64_t log_rejected_ = 0, log_write_ = 0, log_timeout_ = 0;
  std::atomic<uint64_t> samples_lost_{0};

  // Shared-memory lockstep channel (docs/protocol.md): the offer segment
  // (advertised, no data) and the current grant's data segment (its epoch
  // is the grant's). shm_ and shm_owner_ change in rounds, under shm_mu_
  // (the channel thread reads them); shm_env_ and shm_writer_ are round
  // state.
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
  std::vector<uint8_t> shm_env_;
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

void SimServer::Impl::OnActions(fdds::DataReader* r) {
  fdds::SampleInfo info;
  std::vector<ActionIn> got;
  std::unique_lock<std::mutex> take(take_action_mu_);
  while (r->take_next_sample(&action_sample_, &info) == ReturnCode_t::RETCODE_OK) {
    if (!info.valid_data) continue;
    ActionIn a;
    a.env = action_sample_.env_id();
    a.episode = action_sample_.episode_id();
    a.step = action_sample_.step();
    a.a.v_mps = action_sample_.v_mps();
    a.a.w_radps = action_sample_.w_radps();
    a.sender = SenderOf(info);
    a.other_server = action_sample_.server_id() != cfg_.server_id.c_str();
    got.push_back(a);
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
    const bool other = action_batch_sample_.server_id() != cfg_.server_id.c_str();
    std::lock_guard<std::mutex> lock(mu_);
    for (const msg::ActionEntry& e : action_batch_sample_.actions()) {
      ActionIn a;
      a.env = e.env_id();
      a.episode = e.episode_id();
      a.step = e.step();
      a.a.v_mps = e.v_mps();
      a.a.w_radps = e.w_radps();
      a.sender = sender;
      a.other_server = other;
      inbox_.actions.push_back(a);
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
  host_ = std::make_unique<EnvHost>(model_, ho);
  NAVSAFE_RETURN_IF_ERROR(host_->Init());
  pool_ = std::make_unique<StepPool>(std::min(c.threads(), c.num_envs()));
  const int k = c.num_envs();
  out_.resize(k);
  gated_out_.resize(k);
  gated_.assign(k, false);
  gate_prefix_.assign(k, GuidPrefix{});
  gate_deadline_.assign(k, 0);
  published_ns_.assign(k, 0);
  command_ns_.assign(k, 0);
  stale_counted_.assign(k, false);
  world_count_.assign(k, 0);
  is_ready_.assign(k, false);
  shm_env_.assign(size_t(k), 0);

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

void SimServer::Impl::PrepareOutput(int i) {
  EnvOutput& o = out_[i];
  o.Clear();
  const int every = cfg_.cfg.world_state_every();
  bool to_env = false, to_batch = false;
  if (every > 0) {
    std::lock_guard<std::mutex> lock(match_mu_);
    to_env = !world_matched_.empty();
    to_batch = !world_batch_matched_.empty();
  }
  o.want_world = (to_env || to_batch) && (world_count_[i]++ % uint64_t(every) == 0);
  world_to_env_[i] = to_env;
  world_to_batch_[i] = to_batch;
}

void SimServer::Impl::Emit(int i, const GuidPrefix* gate, int64_t now) {
  EnvOutput& o = out_[i];
  if (o.rows == 0 && !o.has_end && !o.has_start) return;
  if (gated_[i]) {
    // An older gated output goes first, whatever its match state.
    Publish(i, gated_out_[i], now);
    gated_[i] = false;
  }
  if (gate != nullptr && !realtime_ && !Matched(host_->batched(i), *gate)) {
    // Handshake: the requester's reader has not matched yet; publishing now
    // would lose this first observation (VOLATILE).
    out_[i].Own();  // held past this round: no pointers into the env
    std::swap(out_[i], gated_out_[i]);
    out_[i].Clear();
    gated_[i] = true;
    gate_prefix_[i] = *gate;
    gate_deadline_[i] = now + SecondsToNs(cfg_.cfg.match_wait_s());
    return;
  }
  Publish(i, o, now);
}

void SimServer::Impl::CheckGates(int64_t now, bool force) {
  for (int i = 0; i < host_->num_envs(); ++i) {
    if (!gated_[i]) continue;
    const bool matched = Matched(host_->batched(i), gate_prefix_[i]);
    if (!matched && !force && now < gate_deadline_[i]) continue;
    if (!matched && !force) {
      spdlog::warn("env {}: the requester's reader ({}) did not match within {} s; publishing", i,
                   dds::PrefixToString(gate_prefix_[i]), cfg_.cfg.match_wait_s());
    }
    gated_[i] = false;
    Publish(i, gated_out_[i], now);
  }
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
    if (shm_env_[i] && shm_writer_) {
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

void SimServer::Impl::Publish(int i, EnvOutput& o, int64_t now) {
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
  // The observation to answer is out: the lockstep timeout clock starts.
  published_ns_[i] = host_->phase(i) == msg::PHASE_RUNNING ? now : 0;
  o.Clear();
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

void SimServer::Impl::HandleLost(const GuidPrefix& p) {
  bool owned = false;
  const int64_t now = dds::MonotonicNs();
  for (int i = 0; i < host_->num_envs(); ++i) {
    const Owner& o = host_->owner(i);
    if (!o.set || o.prefix != p) continue;
    owned = true;
    shm_env_[i] = 0;
    spdlog::warn("env {}: client '{}' lost; {}", i, o.client_id,
                 cfg_.cfg.client_lost_policy() == server_config::CLIENT_LOST_RESET ? "resetting"
                                                                                   : "pausing");
    if (gated_[i]) {
      gated_[i] = false;
      Publish(i, gated_out_[i], now);
    }
    if (cfg_.cfg.client_lost_policy() == server_config::CLIENT_LOST_RESET) {
      PrepareOutput(i);
      host_->Abort(i, &out_[i]);
      host_->ClearOwner(i);
      Emit(i, nullptr, now);
    } else {
      host_->Pause(i);
      host_->ClearOwner(i);
    }
    published_ns_[i] = 0;
  }
  if (owned) ++clients_lost_;
  if (ShmEpoch() != 0 && shm_owner_ == p) RevokeShm("its client was lost");
}

bool SimServer::Impl::Owns(const GuidPrefix& p) const {
  for (int i = 0; i < host_->num_envs(); ++i) {
    if (host_->owner(i).set && host_->owner(i).prefix == p) return true;
  }
  return ShmEpoch() != 0 && shm_owner_ == p;
}

void SimServer::Impl::Lost(const GuidPrefix& p, int64_t now) {
  const bool owner = Owns(p);
  if (!owner && replies_.lower_bound(ReplyKey{p, ""}) == replies_.end()) return;
  if (!owner && (replies_.lower_bound(ReplyKey{p, ""})->first.prefix != p)) return;
  // Without DDS Security any process may take a live client's GUID prefix;
  // when such a participant leaves, Fast DDS reports the prefix gone. The
  // real owner announces itself every second (and sends samples): wait for
  // that before dropping it.
  const double grace = cfg_.cfg.client_lost_grace_s();
  if (grace <= 0.0) {
    HandleLost(p);
    ForgetParticipant(p);
    return;
  }
  if (pending_lost_.emplace(p, now + SecondsToNs(grace)).second) {
    spdlog::info("participant {} reported gone; {} in {} s unless it shows life",
                 dds::PrefixToString(p), owner ? "its envs go" : "its replies are forgotten",
                 grace);
  }
}

void SimServer::Impl::Alive(const GuidPrefix& p) {
  if (pending_lost_.erase(p) == 0) return;
  ++lost_deferred_;
  spdlog::warn(
      "participant {} was reported gone but is alive (another participant with its GUID "
      "prefix left?): it keeps its envs",
      dds::PrefixToString(p));
}

void SimServer::Impl::ApplyDueLosses(int64_t now) {
  for (auto it = pending_lost_.begin(); it != pending_lost_.end();) {
    if (it->second > now) {
      ++it;
      continue;
    }
    const GuidPrefix p = it->first;
    it = pending_lost_.erase(it);
    HandleLost(p);
    ForgetParticipant(p);
  }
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
                            const std::vector<uint32_t>& envs, uint64_t shm_epoch) {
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
  Alive(in.sender);
  // Retries carry the same request id: answer again, do not redo.
  const std::string client = c.client_id().c_str();
  if (auto it = replies_.find(ReplyKey{in.sender, client});
      it != replies_.end() && c.request_id() != 0 && c.request_id() <= it->second.request_id) {
    it->second.last_ns = dds::MonotonicNs();
    if (c.request_id() == it->second.request_id) WriteReply(it->second.reply);
    return;
  }
  const int k = host_->num_envs();
  std::vector<uint32_t> envs;
  if (c.env_ids().empty()) {
    for (int i = 0; i < k; ++i) envs.push_back(uint32_t(i));
  } else {
    std::vector<bool> seen(k, false);
    for (uint32_t e : c.env_ids()) {
      if (e >= uint32_t(k)) {
        return Reply(in, false,
                     "env id " + std::to_string(e) + " is out of [0, " + std::to_string(k) + ")",
                     {});
      }
      if (seen[e]) return Reply(in, false, "env id " + std::to_string(e) + " is listed twice", {});
      seen[e] = true;
      envs.push_back(e);
    }
  }
  const bool owned_cmd = c.command() == msg::CONTROL_RESET || c.command() == msg::CONTROL_PAUSE ||
                         c.command() == msg::CONTROL_RESUME || c.command() == msg::CONTROL_RELEASE;
  // A scheduling reset leaves the owner in place: it may start the next
  // episode of an env someone else drives, but not cut a running one short.
  const bool keep_owner = c.command() == msg::CONTROL_RESET && c.keep_owner();
  if (keep_owner && !c.takeover()) {
    for (uint32_t e : envs) {
      const Owner& o = host_->owner(int(e));
      if (o.set && o.prefix != in.sender && host_->phase(int(e)) == msg::PHASE_RUNNING) {
        return Reply(in, false,
                     "env " + std::to_string(e) + " is running an episode of client '" +
                         o.client_id + "' (a keep_owner reset waits for its end, or set takeover)",
                     {});
      }
    }
  } else if (owned_cmd && !c.takeover()) {
    for (uint32_t e : envs) {
      const Owner& o = host_->owner(int(e));
      if (o.set && o.prefix != in.sender) {
        return Reply(in, false,
                     "env " + std::to_string(e) + " is owned by client '" + o.client_id +
                         "' (set takeover to take it)",
                     {});
      }
    }
  }
  // Takeover is never silent: refused where the config forbids it, else
  // logged and counted per env taken from another live owner. Without DDS
  // Security any participant may set the flag (docs/deployment.md).
  if (c.takeover() && (owned_cmd || keep_owner)) {
    std::vector<uint32_t> taken;
    for (uint32_t e : envs) {
      const Owner& o = host_->owner(int(e));
      if (o.set && o.prefix != in.sender &&
          (!keep_owner || host_->phase(int(e)) == msg::PHASE_RUNNING))
        taken.push_back(e);
    }
    if (!taken.empty() && !cfg_.cfg.allow_takeover()) {
      return Reply(in, false,
                   "env " + std::to_string(taken[0]) + " is owned by client '" +
                       host_->owner(int(taken[0])).client_id +
                       "' and this server refuses takeover (allow_takeover: false)",
                   {});
    }
    for (uint32_t e : taken) {
      ++takeovers_;
      spdlog::warn("env {}: takeover by client '{}' ({}) from client '{}' ({}), command {}", e,
                   client, dds::PrefixToString(in.sender), host_->owner(int(e)).client_id,
                   dds::PrefixToString(host_->owner(int(e)).prefix), int(c.command()));
    }
  }
  const int64_t now = dds::MonotonicNs();
  Owner owner;
  owner.set = true;
  owner.prefix = in.sender;
  owner.client_id = client;
  switch (c.command()) {
    case msg::CONTROL_RESET: {
      ResetRequest r;
      r.source = c.reset_source();
      r.seed = c.seed();
      r.scenario = c.scenario().c_str();
      r.num_humans = c.num_humans();
      r.evaluation = c.evaluation();
      r.request_id = c.request_id();
      Status st = host_->PrepareReset(&r);
      if (!st.ok()) return Reply(in, false, st.message(), {});
      const bool shm = !keep_owner && c.batched() && c.shm() && GrantShm(in.sender);
      std::string errors;
      for (uint32_t e : envs) {
        const int i = int(e);
        if (gated_[i]) {
          gated_[i] = false;
          Publish(i, gated_out_[i], now);
        }
        if (!keep_owner) {
          host_->SetOwner(i, owner);
          host_->SetBatched(i, c.batched());
          shm_env_[i] = shm;
        }
        PrepareOutput(i);
        st = host_->Reset(i, r, &out_[i]);
        if (!st.ok()) errors += "env " + std::to_string(i) + ": " + st.message() + "; ";
        // The first observation waits for the reader of whoever drives the
        // env: the sender, or under keep_owner the owner (none: nobody to
        // wait for).
        const Owner& drv = host_->owner(i);
        Emit(i, !keep_owner ? &in.sender : (drv.set ? &drv.prefix : nullptr), now);
      }
      return Reply(in, errors.empty(), errors, envs, shm ? ShmEpoch() : 0);
    }
    case msg::CONTROL_PAUSE:
      for (uint32_t e : envs) {
        host_->Pause(int(e));
        published_ns_[e] = 0;
      }
      return Reply(in, true, "", envs);
    case msg::CONTROL_RESUME: {
      const bool shm = c.batched() && c.shm() && GrantShm(in.sender);
      for (uint32_t e : envs) {
        const int i = int(e);
        host_->SetOwner(i, owner);
        host_->SetBatched(i, c.batched());
        shm_env_[i] = shm;
        PrepareOutput(i);
        if (host_->Resume(i, &out_[i])) Emit(i, &in.sender, now);
      }
      return Reply(in, true, "", envs, shm ? ShmEpoch() : 0);
    }
    case msg::CONTROL_SET_STAGE: {
      // The stage of the envs listed (empty: all): each must be the
      // sender's or nobody's; another client's curriculum is its own.
      for (uint32_t e : envs) {
        const Owner& o = host_->owner(int(e));
        if (o.set && o.prefix != in.sender) {
          return Reply(in, false,
                       "env " + std::to_string(e) + " is owned by client '" + o.client_id +
                           "': only its owner sets its curriculum stage",
                       {});
        }
      }
      Status st = host_->SetStage(c.stage(), envs);
      return Reply(in, st.ok(), st.ok() ? "" : st.message(), envs);
    }
    case msg::CONTROL_RELEASE:
      for (uint32_t e : envs) {
        host_->ClearOwner(int(e));
        host_->Pause(int(e));
        published_ns_[e] = 0;
        shm_env_[e] = 0;
      }
      return Reply(in, true, "", envs);
    default:
      break;
  }
  Reply(in, false, "unknown command " + std::to_string(int(c.command())), {});
}

void SimServer::Impl::HandleAction(const ActionIn& in, int64_t now) {
  if (in.other_server) {
    ++other_server_actions_;
    return;
  }
  if (!pending_lost_.empty()) Alive(in.sender);
  const ActionVerdict v = host_->Offer(int(in.env), in.episode, in.step, in.a, in.sender);
  if (v != ActionVerdict::kAccepted) {
    spdlog::debug("action for env {} (episode {}, step {}) dropped: {}", in.env, in.episode,
                  in.step, VerdictName(v));
    return;
  }
  if (realtime_) {
    command_ns_[in.env] = now;
    stale_counted_[in.env] = false;
    return;
  }
  if (!is_ready_[in.env]) {
    is_ready_[in.env] = true;
    ready_.push_back(int(in.env));
    ready_source_.push_back(msg::ACTION_CLIENT);
  }
}

void SimServer::Impl::CheckTimeouts(int64_t now) {
  const double t = cfg_.cfg.action_timeout_s();
  if (t <= 0.0) return;
  const int64_t tn = SecondsToNs(t);
  for (int i = 0; i < host_->num_envs(); ++i) {
    if (published_ns_[i] == 0 || is_ready_[i] || gated_[i]) continue;
    if (host_->phase(i) != msg::PHASE_RUNNING || host_->has_pending(i)) continue;
    if (now - published_ns_[i] < tn) continue;
    host_->CountTimeout(i);
    if (LogBudget(&log_timeout_)) {
      spdlog::warn(
          "env {}: no action for step {} of episode {} within {} s; policy {} ({} "
          "timeout(s) so far)",
          i, host_->step(i), host_->episode_id(i), t,
          server_config::TimeoutPolicy_Name(cfg_.cfg.timeout_policy()),
          host_->counters().action_timeouts);
    }
    published_ns_[i] = 0;
    switch (cfg_.cfg.timeout_policy()) {
      case server_config::TIMEOUT_HOLD:
      case server_config::TIMEOUT_STOP:
        is_ready_[i] = true;
        ready_.push_back(i);
        ready_source_.push_back(cfg_.cfg.timeout_policy() == server_config::TIMEOUT_HOLD
                                    ? msg::ACTION_HOLD
                                    : msg::ACTION_STOP);
        break;
      case server_config::TIMEOUT_ABORT: {
        PrepareOutput(i);
        host_->Abort(i, &out_[i]);
        if (host_->options().auto_reset) {
          Status st = host_->Reset(i, ResetRequest(), &out_[i]);
          if (!st.ok()) spdlog::error("env {}: reset after timeout failed: {}", i, st.ToString());
        }
        Emit(i, nullptr, now);
        break;
      }
    }
  }
}

void SimServer::Impl::Tick(int64_t now) {
  const int64_t stale = SecondsToNs(cfg_.cfg.command_timeout_s());
  for (int i = 0; i < host_->num_envs(); ++i) {
    if (host_->phase(i) != msg::PHASE_RUNNING || is_ready_[i]) continue;
    msg::ActionSource src = msg::ACTION_STOP;
    if (host_->has_command(i)) {
      if (now - command_ns_[i] <= stale) {
        src = msg::ACTION_LATEST;
      } else if (!stale_counted_[i]) {
        host_->CountTimeout(i);  // once per command that went stale
        stale_counted_[i] = true;
      }
    }
    is_ready_[i] = true;
    ready_.push_back(i);
    ready_source_.push_back(src);
  }
}

void SimServer::Impl::StepReady() {
  if (ready_.empty()) return;
  for (int i : ready_) {
    PrepareOutput(i);
    // Every env steps once and is emitted before it steps again: its rows
    // can point into the env (one copy fewer, straight into the ring).
    out_[i].borrow = true;
  }
  pool_->Run(static_cast<int>(ready_.size()), [this](int k) {
    const int i = ready_[k];
    host_->Step(i, ready_source_[k], &out_[i]);
  });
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
  const int64_t now = dds::MonotonicNs();
  int per_flush = 0;  // channel rows per message; 0: one message
  if (shm_writer_) {
    int in_round = 0, granted = 0;
    for (int i : ready_) in_round += shm_env_[i];
    for (uint8_t g : shm_env_) granted += g;
    if (in_round == granted) per_flush = kShmRowsPerFlush;
  }
  int since_flush = 0;
  for (int i : ready_) {
    Emit(i, nullptr, now);
    is_ready_[i] = false;
    if (per_flush > 0 && shm_env_[i] && ++since_flush == per_flush) {
      shm_writer_->Flush();
      since_flush = 0;
    }
  }
  ready_.clear();
  ready_source_.clear();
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
  s.realtime_rate_hz(realtime_ ? double(kNsPerS) / double(tick_ns_ > 0 ? tick_ns_ : kNsPerS) : 0.0);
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
  sc.actions_received(hc.actions_received + other_server_actions_);
  sc.actions_applied(hc.actions_applied);
  sc.actions_late(hc.actions_late);
  sc.actions_duplicate(hc.actions_duplicate);
  sc.actions_foreign(hc.actions_foreign + other_server_actions_);
  sc.actions_malformed(hc.actions_malformed);
  sc.action_timeouts(hc.action_timeouts);
  sc.actions_clamped(ec.actions_clamped);
  sc.actions_nonfinite(ec.actions_nonfinite);
  sc.controls_received(controls_received_);
  sc.controls_rejected(controls_rejected_);
  sc.steps(host_->total_steps());
  sc.episodes(host_->total_episodes());
  sc.clients_lost(clients_lost_);
  sc.reader_sample_lost(samples_lost_.load());
  sc.samples_malformed(dds::MalformedSampleCounter().load());
  sc.shm_grants(shm_grants_);
  sc.shm_rejected(shm_rejected_.load());
  sc.shm_fallbacks(shm_fallbacks_);
  sc.writes_failed(writes_failed_);
  sc.reply_instances(reply_instances_.size());
  sc.takeovers(takeovers_);
  sc.lost_deferred(lost_deferred_);
  s.envs().resize(size_t(host_->num_envs()));
  for (int i = 0; i < host_->num_envs(); ++i) {
    msg::EnvStatus& e = s.envs()[size_t(i)];
    e.env_id(uint32_t(i));
    e.phase(host_->phase(i));
    e.episode_id(host_->episode_id(i));
    e.step(uint32_t(host_->step(i)));
    e.owner(host_->owner(i).set ? host_->owner(i).client_id.substr(0, 47) : std::string());
    e.batched(host_->batched(i));
    e.shm(shm_env_[size_t(i)] != 0);
  }
  s.shm_segment(shm_offer_ ? shm_offer_->name() : std::string());
  s.boot_id(boot_id_);
  if (status_w_->write(&status_sample_, status_handle_) != ReturnCode_t::RETCODE_OK)
    WriteFailed("server status");
}

int64_t SimServer::Impl::NextDeadline(int64_t now) const {
  int64_t d = next_status_ns_;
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
  if (realtime_) d = std::min(d, next_tick_ns_);
  const double t = cfg_.cfg.action_timeout_s();
  if (!realtime_ && t > 0.0) {
    const int64_t tn = SecondsToNs(t);
    // An inline round may publish an observation while this thread sleeps:
    // its timeout cannot end before now + t.
    d = std::min(d, now + tn);
    for (int i = 0; i < host_->num_envs(); ++i) {
      if (published_ns_[i] != 0 && host_->phase(i) == msg::PHASE_RUNNING && !gated_[i]) {
        d = std::min(d, published_ns_[i] + tn);
      }
    }
  }
  for (int i = 0; i < host_->num_envs(); ++i) {
    if (gated_[i]) d = std::min(d, gate_deadline_[i]);
  }
  for (const auto& [p, when] : pending_lost_) d = std::min(d, when);
  if (!replies_.empty()) d = std::min(d, next_age_ns_);
  return std::max(d, now);
}

void SimServer::Impl::RunRound(Inbox& in) {
  int64_t now = dds::MonotonicNs();
  for (const GuidPrefix& p : in.lost) Lost(p, now);
  for (const GuidPrefix& p : in.found) Alive(p);
  for (const ControlIn& ci : in.controls) HandleControl(ci);
  for (const ActionIn& a : in.actions) HandleAction(a, now);
  if (in.match_changed || !in.controls.empty()) CheckGates(now, false);
  if (realtime_) {
    if (now >= next_tick_ns_) {
      Tick(now);
      next_tick_ns_ += tick_ns_;
      if (next_tick_ns_ < now) next_tick_ns_ = now + tick_ns_;  // overrun: skip, never burst
    }
  } else {
    CheckTimeouts(now);
  }
  StepReady();
  FlushBatch();
  now = dds::MonotonicNs();
  CheckGates(now, false);
  FlushBatch();
  ApplyDueLosses(now);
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
  int64_t now = dds::MonotonicNs();
  const auto& c = cfg_.cfg;
  if (realtime_) {
    const double hz =
        c.realtime_rate_hz() > 0.0 ? c.realtime_rate_hz() : 1.0 / model_->cfg.world().dt_s();
    tick_ns_ = std::max<int64_t>(SecondsToNs(1.0 / hz), 100000);
    next_tick_ns_ = now + tick_ns_;
    if (c.realtime_autostart()) {
      for (int i = 0; i < host_->num_envs(); ++i) {
        PrepareOutput(i);
        Status st = host_->Reset(i, ResetRequest(), &out_[i]);
        if (!st.ok()) return st;
        Emit(i, nullptr, now);
      }
      FlushBatch();
    }
  }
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

bool SimServer::Impl::GrantShm(const GuidPrefix& client) {
  if (!shm_offer_) return false;
  if (ShmEpoch() != 0 && shm_owner_ == client) return true;
  if (ShmEpoch() != 0) {
    // One client at a time: the holder keeps it while it drives envs
    // through it.
    for (int i = 0; i < host_->num_envs(); ++i) {
      if (shm_env_[i] && host_->owner(i).set && host_->owner(i).prefix == shm_owner_) return false;
    }
  }
  // A fresh data segment per grant: the previous holder's rings are never
  // shared with the new one.
  shm::Spec spec = shm_spec_;
  spec.epoch = shm_last_epoch_ + 1;
  std::unique_ptr<shm::Segment> seg;
  Status st =
      shm::Segment::Create(shm_offer_->name() + "-" + std::to_string(spec.epoch), spec, &seg);
  if (!st.ok()) {
    spdlog::warn("shared-memory channel not granted: {}", st.ToString());
    return false;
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
  return true;
}

void SimServer::Impl::RevokeShm(const char* why) {
  spdlog::info("shared-memory channel grant {} ended: {}", ShmEpoch(), why);
  for (int i = 0; i < host_->num_envs(); ++i) {
    if (host_->owner(i).set && host_->owner(i).prefix == shm_owner_) shm_env_[i] = 0;
  }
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
          ActionIn a;
          a.env = e[k].env_id;
          a.episode = e[k].episode_id;
          a.step = e[k].step;
          a.a.v_mps = e[k].v_mps;
          a.a.w_radps = e[k].w_radps;
          a.sender = owner;
          got.push_back(a);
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
  const int64_t now = dds::MonotonicNs();
  CheckGates(now, true);
  int ended = 0;
  for (int i = 0; i < host_->num_envs(); ++i) {
    const msg::EnvPhase ph = host_->phase(i);
    if (ph != msg::PHASE_RUNNING && ph != msg::PHASE_PAUSED) continue;
    PrepareOutput(i);
    host_->Abort(i, &out_[i]);
    Publish(i, out_[i], now);
    ++ended;
  }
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
