#include "navsafe/client/client.h"

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdlib>
#include <cstring>
#include <map>
#include <mutex>
#include <set>
#include <thread>

#include <spdlog/spdlog.h>
#include <fastdds/dds/publisher/DataWriterListener.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>

#include "navsafe/common/env_fingerprint.h"
#include "navsafe/idl/shm_lockstep.h"
#include "navsafe/msg/protocolPubSubTypes.h"

namespace navsafe {
namespace client {

namespace fdds = eprosima::fastdds::dds;
using dds::GuidPrefix;
using eprosima::fastrtps::rtps::InstanceHandle_t;
using eprosima::fastrtps::types::ReturnCode_t;

namespace {

using Clock = std::chrono::steady_clock;

Clock::time_point Deadline(double timeout_s) {
  return Clock::now() + std::chrono::microseconds(int64_t(std::max(0.0, timeout_s) * 1e6));
}

ObsLayout ToLayout(const msg::ObsLayout& m) {
  ObsLayout l;
  l.num_beams = int(m.num_beams());
  l.max_humans = int(m.max_humans());
  l.class_capacity = int(m.class_capacity());
  l.human_dim = int(m.human_dim());
  l.scan_offset = int(m.scan_offset());
  l.humans_offset = int(m.humans_offset());
  l.mask_offset = int(m.mask_offset());
  l.robot_offset = int(m.robot_offset());
  l.size = int(m.size());
  return l;
}

GuidPrefix PrefixOfStatus(const msg::ServerStatus& s) {
  GuidPrefix p;
  for (size_t i = 0; i < p.size(); ++i) p[i] = s.participant_guid_prefix()[i];
  return p;
}

}  // namespace

class Client::Impl {
 public:
  struct Link;

  // A reader listener forwarding to one Impl method.
  class ReaderCb : public fdds::DataReaderListener {
   public:
    ReaderCb(Impl* c, Link* l, void (Impl::*on_data)(Link*, fdds::DataReader*),
             std::map<GuidPrefix, int>* matched)
        : c_(c), l_(l), on_data_(on_data), matched_(matched) {}
    void on_data_available(fdds::DataReader* r) override { (c_->*on_data_)(l_, r); }
    void on_subscription_matched(fdds::DataReader*,
                                 const fdds::SubscriptionMatchedStatus& st) override {
      if (matched_ != nullptr) {
        c_->OnMatched(matched_, dds::PrefixOf(st.last_publication_handle), st.current_count_change);
      }
    }

   private:
    Impl* c_;
    Link* l_;
    void (Impl::*on_data_)(Link*, fdds::DataReader*);
    std::map<GuidPrefix, int>* matched_;
  };
  using WriterCb = dds::PublicationMatchForwarder<Impl>;
  class StatusCb : public fdds::DataReaderListener {
   public:
    explicit StatusCb(Impl* c) : c_(c) {}
    void on_data_available(fdds::DataReader* r) override { c_->OnStatus(r); }

   private:
    Impl* c_;
  };
  using ParticipantCb = dds::ParticipantLossForwarder<Impl>;

  // The entities that talk to one server (its data partition).
  struct Link {
    Link(Impl* c, const std::string& id_)
        : id(id_),
          obs_cb(c, this, &Impl::OnObs, &obs_matched),
          batch_cb(c, this, &Impl::OnBatch, &batchr_matched),
          reply_cb(c, this, &Impl::OnReply, nullptr),
          event_cb(c, this, &Impl::OnEvent, nullptr),
          action_cb(c, &action_matched),
          batchw_cb(c, &batchw_matched),
          control_cb(c, &control_matched) {
      slot_of_env.assign(msg::BOUND_ENVS, -1);
      action_handles.assign(msg::BOUND_ENVS, InstanceHandle_t());
    }
    std::string id;
    fdds::Publisher* pub = nullptr;
    fdds::Subscriber* sub = nullptr;
    fdds::DataWriter* action_w = nullptr;
    fdds::DataWriter* batch_w = nullptr;
    fdds::DataWriter* control_w = nullptr;
    fdds::DataReader* obs_r = nullptr;
    fdds::DataReader* batch_r = nullptr;
    fdds::DataReader* reply_r = nullptr;
    fdds::DataReader* event_r = nullptr;
    // Matched remote endpoints by participant (guarded by mu_).
    std::map<GuidPrefix, int> obs_matched, batchr_matched, action_matched, batchw_matched,
        control_matched;
    ReaderCb obs_cb, batch_cb, reply_cb, event_cb;
    WriterCb action_cb, batchw_cb, control_cb;
    std::vector<int> slot_of_env;
    std::vector<InstanceHandle_t> action_handles;
    InstanceHandle_t batch_handle, control_handle;
    // Listener-thread samples; Fast DDS may call one reader's listener from
    // two receive threads (SHM and UDP), hence take_mu.
    std::mutex take_mu;
    msg::Observation obs_sample;
    msg::ObservationBatch batch_sample;
    msg::ControlReply reply_sample;
    msg::EpisodeEvent event_sample;
    // Writer-side samples (user thread).
    msg::Action action_sample;
    msg::ActionBatch action_batch;
    uint64_t batch_seq = 0;
    std::map<uint64_t, msg::ControlReply> replies;  // guarded by mu_
    uint64_t instance = 0;                          // the server instance the slots follow
    // Shared-memory lockstep channel (docs/protocol.md). shm_offer_ok: the
    // offer of server instance shm_instance could be mapped. shm: the data
    // segment of the current grant (nullptr: none; actions go over DDS),
    // drained by shm_rx (asleep on a futex) or by a user thread polling in
    // WaitReady, one at a time (shm_drain_mu).
    bool shm_offer_ok = false;
    std::unique_ptr<shm::Segment> shm;
    std::string shm_offer;
    uint64_t shm_instance = 0;
    uint64_t shm_seq = 0;
    std::thread shm_rx;
    std::atomic<bool> shm_stop{false};
    std::mutex shm_drain_mu;
    msg::StepHeader shm_header;
    std::vector<shm::ActEntry> shm_actions;
    void StopShm() {
      shm_stop = true;
      if (shm_rx.joinable()) shm_rx.join();
      shm_stop = false;
      shm.reset();
    }
  };

  enum class Await { kNone, kStep, kReset };

  struct Slot {
    EnvRef ref;
    Link* link = nullptr;
    bool batched = true;
    bool want_shm = true;  // AttachOptions.shm
    bool shm = false;      // its rows and actions use the link's channel (mu_)
    ResetSpec spec;
    // Newest accepted row (guarded by mu_).
    uint64_t instance = 0;
    bool have = false;
    uint64_t ep = 0;
    uint32_t step = 0;
    bool done = false;
    bool auto_reset = true;
    uint64_t seq = 0;
    msg::StepHeader latest_header;  // its floats: st_final if done, else st_obs
    // Staging for the user thread.
    Await await = Await::kNone;
    bool st_ready = false;
    msg::StepHeader st_header;
    std::vector<float> st_obs;
    bool st_ended = false;
    msg::StepHeader st_final_header;
    std::vector<float> st_final;
    // The last action sent and the observation it answers (mu_): re-sent
    // while the slot's newest row is still that observation.
    bool sent = false;
    uint64_t sent_ep = 0;
    uint32_t sent_step = 0;
    Action sent_act;
  };

  explicit Impl(const ClientOptions& o) : opt_(o) {}
  ~Impl() {
    for (auto& [id, l] : links_) l->StopShm();  // their threads use slots_
    dds::DeleteParticipant(participant_);
  }

  Status Init();

  // Listener side.
  void OnStatus(fdds::DataReader* r);
  void OnObs(Link* l, fdds::DataReader* r);
  void OnBatch(Link* l, fdds::DataReader* r);
  void OnReply(Link* l, fdds::DataReader* r);
  void OnEvent(Link* l, fdds::DataReader* r);
  void OnMatched(std::map<GuidPrefix, int>* m, const GuidPrefix& p, int change);
  void OnParticipantLost(const GuidPrefix& p);
  void AcceptRow(Link* l, uint64_t instance, const msg::StepHeader& h, const float* obs, size_t n);
  // Takes every message waiting in l's channel (blocking: wait for another
  // drainer; else skip if one is at it). true: rows were handed over.
  bool DrainShm(Link* l, bool blocking);

  // User side.
  Status WaitServer(const std::string& id, Clock::time_point deadline, uint64_t not_instance);
  Status GetLink(const std::string& id, Link** out);
  Status Handshake(Link* l, bool batched, Clock::time_point deadline);
  // Maps the channel of l's server when it offers one on this host; true
  // when mapped (a failure is logged once and DDS carries the batches).
  bool PrepareShm(Link* l);
  // Maps grant `epoch`'s data segment and starts draining it.
  Status StartShm(Link* l, uint64_t epoch);
  // After a RESET/RESUME/RELEASE reply: which of l's envs use the channel
  // (epoch 0: none of `envs`).
  Status NoteShmGrant(Link* l, const std::vector<uint32_t>& envs, uint64_t epoch) {
    Status st;
    if (epoch != 0) st = StartShm(l, epoch);
    std::lock_guard<std::mutex> lock(mu_);
    for (uint32_t e : envs) {
      const int slot = l->slot_of_env[e];
      if (slot >= 0) slots_[size_t(slot)].shm = epoch != 0 && st.ok();
    }
    if (!st.ok()) {
      return Status::Unavailable("server '" + l->id +
                                 "' granted its shared-memory channel, which cannot be mapped (" +
                                 st.message() + "); NAVSAFE_SHM=0 uses DDS only");
    }
    return Status::Ok();
  }
  Status Control(Link* l, msg::Control c, Clock::time_point deadline, msg::ControlReply* reply);
  // Sends again, over DDS, the last action of each of `slots` whose newest
  // row is still the observation that action answered.
  void ResendActions(const std::vector<int>& slots);
  Status WaitReady(const std::vector<int>& slots, Clock::time_point deadline, const char* what);
  void CopyOut(const std::vector<int>& slots);
  Status ResetSlots(const std::vector<int>& slots, const ResetSpec& spec, bool takeover,
                    Clock::time_point deadline);
  Status SimpleControl(const std::vector<int>& slots, msg::ControlCommand cmd, bool resume,
                       Clock::time_point deadline);
  std::string ServerProblem(const Slot& s) const;  // "" if fine (mu_ held)
  std::vector<int> AllSlots() const {
    std::vector<int> v(slots_.size());
    for (size_t i = 0; i < v.size(); ++i) v[i] = int(i);
    return v;
  }

  ClientOptions opt_;
  std::string client_id_;
  // Under DDS Security: whether this client's role may write actions
  // (a scheduler may not). Without security: true.
  bool can_drive_ = true;
  std::string role_name_;
  ParticipantCb participant_cb_{this};
  StatusCb status_cb_{this};
  fdds::DomainParticipant* participant_ = nullptr;
  fdds::Subscriber* status_sub_ = nullptr;
  fdds::DataReader* status_r_ = nullptr;
  std::mutex status_take_mu_;  // guards status_sample_ (listener threads)
  msg::ServerStatus status_sample_;

  mutable std::mutex mu_;
  std::condition_variable cv_;
  std::map<std::string, ServerInfo> servers_;
  std::map<std::string, std::unique_ptr<Link>> links_;
  std::vector<Slot> slots_;
  ClientStats stats_;
  uint64_t next_request_ = 1;
  std::function<void(const msg::EpisodeEvent&)> event_cb_;

  int obs_dim_ = 0;
  ObsLayout layout_;
  std::vector<float> obs_, final_;
  std::vector<SlotResult> results_;
};

// ------------------------------------------------------------ listeners --

void Client::Impl::OnStatus(fdds::DataReader* r) {
  fdds::SampleInfo info;
  std::lock_guard<std::mutex> take(status_take_mu_);
  bool any = false;
  while (r->take_next_sample(&status_sample_, &info) == ReturnCode_t::RETCODE_OK) {
    if (!info.valid_data) continue;
    const msg::ServerStatus& s = status_sample_;
    std::lock_guard<std::mutex> lock(mu_);
    ServerInfo& si = servers_[s.server_id().c_str()];
    if (si.instance != s.instance()) {
      // Statuses of a dead instance cannot arrive after the new one's, but
      // a STARTING heartbeat of a refused duplicate can: ignore those.
      if (s.state() == msg::SERVER_STARTING && si.alive && si.instance != 0) continue;
      if (si.instance != 0) ++si.restarts;
      si.instance = s.instance();
    }
    si.server_id = s.server_id().c_str();
    si.status = s;
    si.alive = s.state() != msg::SERVER_STOPPING;
    si.layout = ToLayout(s.layout());
    any = true;
  }
  if (any) cv_.notify_all();
}

void Client::Impl::OnParticipantLost(const GuidPrefix& p) {
  std::lock_guard<std::mutex> lock(mu_);
  for (auto& [id, si] : servers_) {
    if (si.alive && PrefixOfStatus(si.status) == p) {
      si.alive = false;
      spdlog::warn("client: server '{}' lost", id);
    }
  }
  cv_.notify_all();
}

void Client::Impl::OnMatched(std::map<GuidPrefix, int>* m, const GuidPrefix& p, int change) {
  std::lock_guard<std::mutex> lock(mu_);
  int& n = (*m)[p];
  n += change;
  if (n <= 0) m->erase(p);
  cv_.notify_all();
}

void Client::Impl::AcceptRow(Link* l, uint64_t instance, const msg::StepHeader& h, const float* obs,
                             size_t n) {
  const uint32_t env = h.env_id();
  if (env >= msg::BOUND_ENVS || l->slot_of_env[env] < 0) {
    ++stats_.rows_unattached;
    return;
  }
  Slot& s = slots_[size_t(l->slot_of_env[env])];
  if (n != size_t(obs_dim_)) {
    ++stats_.rows_malformed;
    return;
  }
  if (instance != s.instance) {
    // Rows of a server instance other than the one followed are stale,
    // unless that server restarted and the slot follows the new one.
    if (s.instance != 0 && instance != l->instance) {
      ++stats_.rows_stale;
      return;
    }
    s.instance = instance;
    s.have = false;
  }
  const bool newer = !s.have || h.episode_id() > s.ep ||
                     (h.episode_id() == s.ep &&
                      (h.step() > s.step || (h.step() == s.step && h.done() && !s.done)));
  if (!newer) {
    ++stats_.rows_stale;
    return;
  }
  ++stats_.rows_accepted;
  s.have = true;
  s.ep = h.episode_id();
  s.step = h.step();
  s.done = h.done();
  ++s.seq;
  s.latest_header = h;
  if (h.done()) {
    s.st_ended = true;
    s.st_final_header = h;
    s.st_final.assign(obs, obs + n);
    // Without auto-reset the final observation is the one to "act on"
    // (the caller resets); with it the next episode's first row follows.
    if (s.await == Await::kStep && !s.auto_reset) {
      s.st_header = h;
      s.st_obs.assign(obs, obs + n);
      s.st_ready = true;
    }
  } else {
    s.st_header = h;
    s.st_obs.assign(obs, obs + n);
    s.st_ready = true;
  }
}

void Client::Impl::OnObs(Link* l, fdds::DataReader* r) {
  fdds::SampleInfo info;
  std::lock_guard<std::mutex> take(l->take_mu);
  bool any = false;
  while (r->take_next_sample(&l->obs_sample, &info) == ReturnCode_t::RETCODE_OK) {
    if (!info.valid_data) continue;
    const msg::Observation& o = l->obs_sample;
    std::lock_guard<std::mutex> lock(mu_);
    if (o.header().env_id() != o.env_id()) {
      ++stats_.rows_malformed;
      continue;
    }
    AcceptRow(l, o.server_instance(), o.header(), o.obs().data(), o.obs().size());
    any = true;
  }
  if (any) cv_.notify_all();
}

void Client::Impl::OnBatch(Link* l, fdds::DataReader* r) {
  fdds::SampleInfo info;
  std::lock_guard<std::mutex> take(l->take_mu);
  bool any = false;
  while (r->take_next_sample(&l->batch_sample, &info) == ReturnCode_t::RETCODE_OK) {
    if (!info.valid_data) continue;
    const msg::ObservationBatch& b = l->batch_sample;
    std::lock_guard<std::mutex> lock(mu_);
    const size_t dim = b.obs_dim();
    if (dim == 0 || b.obs().size() != dim * b.headers().size()) {
      ++stats_.rows_malformed;
      continue;
    }
    for (size_t k = 0; k < b.headers().size(); ++k) {
      AcceptRow(l, b.server_instance(), b.headers()[k], b.obs().data() + k * dim, dim);
    }
    any = true;
  }
  if (any) cv_.notify_all();
}

void Client::Impl::OnReply(Link* l, fdds::DataReader* r) {
  fdds::SampleInfo info;
  std::lock_guard<std::mutex> take(l->take_mu);
  bool any = false;
  while (r->take_next_sample(&l->reply_sample, &info) == ReturnCode_t::RETCODE_OK) {
    if (!info.valid_data || l->reply_sample.client_id() != client_id_.c_str()) continue;
    std::lock_guard<std::mutex> lock(mu_);
    l->replies[l->reply_sample.request_id()] = l->reply_sample;
    any = true;
  }
  if (any) cv_.notify_all();
}

void Client::Impl::OnEvent(Link* l, fdds::DataReader* r) {
  fdds::SampleInfo info;
  std::lock_guard<std::mutex> take(l->take_mu);
  while (r->take_next_sample(&l->event_sample, &info) == ReturnCode_t::RETCODE_OK) {
    if (!info.valid_data) continue;
    std::function<void(const msg::EpisodeEvent&)> cb;
    {
      std::lock_guard<std::mutex> lock(mu_);
      cb = event_cb_;
    }
    if (cb) cb(l->event_sample);
  }
}

// ---------------------------------------------------------------- setup --

Status ShmFromEnvironment(bool* shm) {
  const char* v = std::getenv("NAVSAFE_SHM");
  if (v == nullptr) return Status::Ok();
  const std::string sv = v;
  if (sv != "0" && sv != "1") {
    return Status::InvalidArgument("NAVSAFE_SHM='" + sv + "' must be 0 or 1");
  }
  *shm = sv == "1";
  return Status::Ok();
}

Status Client::Impl::Init() {
  if (opt_.apply_environment) {
    NAVSAFE_RETURN_IF_ERROR(dds::ApplyEnvironment(&opt_.dds));
    NAVSAFE_RETURN_IF_ERROR(ShmFromEnvironment(&opt_.shm));
  }
  if (opt_.shm_poll_us < 0 || opt_.shm_poll_us > 100000) {
    return Status::InvalidArgument("shm_poll_us " + std::to_string(opt_.shm_poll_us) +
                                   " is out of [0, 100000]");
  }
  client_id_ = opt_.client_id;
  if (client_id_.empty()) client_id_ = ("client-" + dds::DeriveServerId()).substr(0, 47);
  if (client_id_.size() > 47) {
    return Status::InvalidArgument("client id '" + client_id_ + "' is longer than 47 characters");
  }
  dds::DdsOptions o = opt_.dds;
  o.participant_name = "navsafe-client " + client_id_;
  if (o.security_role == dds::Role::kNone) o.security_role = dds::Role::kLearner;
  can_drive_ = o.security_dir.empty() || dds::MayPublish(o.security_role, dds::kTopicAction);
  role_name_ = dds::RoleName(o.security_role);
  NAVSAFE_RETURN_IF_ERROR(
      dds::CreateParticipant(o, &participant_cb_, fdds::StatusMask::none(), &participant_));
  fdds::Topic* t_status;
  NAVSAFE_RETURN_IF_ERROR(dds::GetTopicOf<msg::ServerStatusPubSubType>(
      participant_, dds::kTopicServerStatus, &t_status));
  NAVSAFE_RETURN_IF_ERROR(dds::CreateSubscriber(participant_, o.partition, &status_sub_));
  return dds::CreateReader(status_sub_, t_status, dds::kQosStatusReader, &status_cb_,
                           fdds::StatusMask::data_available(), &status_r_);
}

Status Client::Impl::WaitServer(const std::string& id, Clock::time_point deadline,
                                uint64_t not_instance) {
  std::unique_lock<std::mutex> lock(mu_);
  const bool ok = cv_.wait_until(lock, deadline, [&] {
    auto it = servers_.find(id);
    return it != servers_.end() && it->second.alive && it->second.instance != not_instance &&
           it->second.status.state() == msg::SERVER_RUNNING;
  });
  if (!ok) return Status::Unavailable("server '" + id + "' not found (or not running)");
  return Status::Ok();
}

bool Client::Impl::DrainShm(Link* l, bool blocking) {
  std::unique_lock<std::mutex> drain(l->shm_drain_mu, std::defer_lock);
  if (blocking) {
    drain.lock();
  } else if (!drain.try_lock()) {
    return false;
  }
  shm::Segment* seg = l->shm.get();
  bool any = false;
  uint32_t bytes = 0;
  bool corrupt = false;
  while (const uint8_t* p = seg->BeginRead(shm::Dir::kDown, &bytes, &corrupt)) {
    shm::ObsMsgHeader h;
    Status st = shm::ParseObsMsg(p, bytes, &h);
    {
      std::lock_guard<std::mutex> lock(mu_);
      if (!st.ok()) {
        ++stats_.rows_malformed;
        spdlog::debug("client: shared-memory message from '{}' dropped: {}", l->id, st.message());
      } else if (h.server_instance != l->shm_instance) {
        stats_.rows_stale += h.rows;
      } else {
        for (uint32_t k = 0; k < h.rows; ++k) {
          st = shm::UnpackRowHeader(shm::ObsRow(p, h, k), &l->shm_header);
          if (!st.ok()) {
            ++stats_.rows_malformed;
            spdlog::debug("client: shared-memory row from '{}' dropped: {}", l->id, st.message());
            continue;
          }
          AcceptRow(l, h.server_instance, l->shm_header, shm::ObsRowFloats(p, h, k), h.obs_dim);
          any = true;
        }
      }
    }
    seg->EndRead(shm::Dir::kDown);
  }
  if (corrupt) {
    std::lock_guard<std::mutex> lock(mu_);
    ++stats_.rows_malformed;
  }
  drain.unlock();
  if (any) cv_.notify_all();
  return any;
}

bool Client::Impl::PrepareShm(Link* l) {
  std::string name, boot;
  uint64_t instance;
  {
    std::lock_guard<std::mutex> lock(mu_);
    const msg::ServerStatus& st = servers_[l->id].status;
    name = st.shm_segment().c_str();
    boot = st.boot_id().c_str();
    instance = servers_[l->id].instance;
  }
  if (l->shm_instance == instance) return l->shm_offer_ok;
  l->StopShm();  // another server instance: its segments are gone
  l->shm_instance = instance;
  l->shm_offer = name;
  l->shm_offer_ok = false;
  static const std::string kBoot = shm::BootId();
  if (name.empty() || boot.empty() || boot != kBoot) return false;
  // Map the offer once: the same host can still have another /dev/shm
  // (containers that share a kernel but not their IPC namespace).
  std::unique_ptr<shm::Segment> offer;
  Status st = shm::Segment::Open(name, instance, &offer);
  if (!st.ok()) {
    spdlog::info("client: server '{}': no shared-memory channel ({}); using DDS", l->id,
                 st.message());
    return false;
  }
  l->shm_offer_ok = true;
  return true;
}

Status Client::Impl::StartShm(Link* l, uint64_t epoch) {
  if (l->shm != nullptr && l->shm->epoch() == epoch) return Status::Ok();
  l->StopShm();
  std::unique_ptr<shm::Segment> seg;
  const std::string name = l->shm_offer + "-" + std::to_string(epoch);
  NAVSAFE_RETURN_IF_ERROR(shm::Segment::Open(name, l->shm_instance, &seg));
  if (seg->epoch() != epoch) {
    return Status::InvalidArgument("shared-memory segment " + name + " serves grant " +
                                   std::to_string(seg->epoch()));
  }
  l->shm = std::move(seg);
  l->shm_rx = std::thread([this, l] {
    const int64_t sleep_ns = 50 * 1000 * 1000;  // bounds how long a stop waits
    while (!l->shm_stop) {
      if (l->shm->Wait(shm::Dir::kDown, 0, sleep_ns)) DrainShm(l, true);
    }
  });
  return Status::Ok();
}

Status Client::Impl::GetLink(const std::string& id, Link** out) {
  if (auto it = links_.find(id); it != links_.end()) {
    *out = it->second.get();
    return Status::Ok();
  }
  std::string partition;
  {
    std::lock_guard<std::mutex> lock(mu_);
    partition = servers_[id].status.data_partition().c_str();
  }
  if (partition.empty()) partition = dds::DataPartition(opt_.dds.partition, id);
  auto l = std::make_unique<Link>(this, id);
  dds::DataTopics topics;
  NAVSAFE_RETURN_IF_ERROR(dds::GetDataTopics(participant_, &topics));
  NAVSAFE_RETURN_IF_ERROR(dds::CreatePublisher(participant_, partition, &l->pub));
  NAVSAFE_RETURN_IF_ERROR(dds::CreateSubscriber(participant_, partition, &l->sub));
  const auto wm = fdds::StatusMask::publication_matched();
  const auto rm = fdds::StatusMask::data_available() << fdds::StatusMask::subscription_matched();
  // A role that may not drive envs (the scheduler) gets only the control
  // endpoints: access control would refuse the others (Attach refuses it).
  if (can_drive_) {
    NAVSAFE_RETURN_IF_ERROR(dds::CreateWriter(l->pub, topics.action, dds::kQosActionWriter,
                                              &l->action_cb, wm, &l->action_w));
    NAVSAFE_RETURN_IF_ERROR(dds::CreateWriter(l->pub, topics.action_batch, dds::kQosBatchWriter,
                                              &l->batchw_cb, wm, &l->batch_w));
  }
  NAVSAFE_RETURN_IF_ERROR(dds::CreateWriter(l->pub, topics.control, dds::kQosControlWriter,
                                            &l->control_cb, wm, &l->control_w));
  if (can_drive_) {
    NAVSAFE_RETURN_IF_ERROR(dds::CreateReader(
        l->sub, topics.observation, dds::kQosObservationReader, &l->obs_cb, rm, &l->obs_r));
    NAVSAFE_RETURN_IF_ERROR(dds::CreateReader(l->sub, topics.observation_batch,
                                              dds::kQosBatchReader, &l->batch_cb, rm, &l->batch_r));
  }
  NAVSAFE_RETURN_IF_ERROR(dds::CreateReader(l->sub, topics.control_reply,
                                            dds::kQosControlReplyReader, &l->reply_cb,
                                            fdds::StatusMask::data_available(), &l->reply_r));
  if (opt_.subscribe_events) {
    NAVSAFE_RETURN_IF_ERROR(dds::CreateReader(l->sub, topics.episode_event,
                                              dds::kQosEpisodeEventReader, &l->event_cb,
                                              fdds::StatusMask::data_available(), &l->event_r));
  }
  l->action_batch.server_id(id);
  if (l->batch_w != nullptr) l->batch_handle = l->batch_w->register_instance(&l->action_batch);
  msg::Control kc;
  kc.server_id(id);
  l->control_handle = l->control_w->register_instance(&kc);
  l->action_sample.server_id(id);
  {
    std::lock_guard<std::mutex> lock(mu_);
    l->instance = servers_[id].instance;
  }
  *out = l.get();
  links_[id] = std::move(l);
  return Status::Ok();
}

// Both directions matched with the server's participant: the control will
// be received, the first observations will not be lost, and neither will
// the first actions.
Status Client::Impl::Handshake(Link* l, bool batched, Clock::time_point deadline) {
  std::unique_lock<std::mutex> lock(mu_);
  GuidPrefix server{};
  const bool ok = cv_.wait_until(lock, deadline, [&] {
    auto it = servers_.find(l->id);
    if (it == servers_.end() || !it->second.alive) return false;
    server = PrefixOfStatus(it->second.status);
    const auto& obs = batched ? l->batchr_matched : l->obs_matched;
    const auto& act = batched ? l->batchw_matched : l->action_matched;
    return obs.count(server) != 0 && act.count(server) != 0 &&
           l->control_matched.count(server) != 0;
  });
  if (!ok) {
    return Status::Unavailable("handshake with server '" + l->id +
                               "' timed out (its topics did not match)");
  }
  return Status::Ok();
}

Status Client::Impl::Control(Link* l, msg::Control c, Clock::time_point deadline,
                             msg::ControlReply* reply) {
  uint64_t rid;
  {
    std::lock_guard<std::mutex> lock(mu_);
    rid = next_request_++;
  }
  c.server_id(l->id);
  c.client_id(client_id_);
  c.request_id(rid);
  // Reliable delivery once matched; a retry (same request id, answered once
  // by the server) covers a server that restarted in between.
  for (int attempt = 0;; ++attempt) {
    if (l->control_w->write(&c, l->control_handle) != ReturnCode_t::RETCODE_OK) {
      return Status::Internal("control write to '" + l->id + "' failed");
    }
    std::unique_lock<std::mutex> lock(mu_);
    const auto retry = std::min(deadline, Clock::now() + std::chrono::seconds(2));
    const bool got = cv_.wait_until(lock, retry, [&] { return l->replies.count(rid) != 0; });
    if (got) {
      msg::ControlReply rep = l->replies[rid];
      l->replies.erase(rid);
      if (reply != nullptr) *reply = rep;
      if (!rep.ok()) {
        return Status::InvalidArgument(
            "server '" + l->id + "' refused the command: " + std::string(rep.error().c_str()));
      }
      return Status::Ok();
    }
    if (Clock::now() >= deadline) {
      return Status::Unavailable("no reply from server '" + l->id + "' to control request " +
                                 std::to_string(rid));
    }
    ++stats_.control_retries;
  }
}

std::string Client::Impl::ServerProblem(const Slot& s) const {
  auto it = servers_.find(s.ref.server_id);
  if (it == servers_.end() || !it->second.alive) {
    return "server '" + s.ref.server_id + "' is gone";
  }
  if (s.link->instance != 0 && it->second.instance != s.link->instance) {
    return "server '" + s.ref.server_id + "' restarted";
  }
  return "";
}

Status Client::Impl::WaitReady(const std::vector<int>& slots, Clock::time_point deadline,
                               const char* what) {
  // Slots on a shared-memory channel: poll it from this thread for a while
  // (the answer usually comes within the server's step time), then sleep
  // like DDS slots do while the channel's thread hands rows over.
  std::vector<Link*> polled;
  {
    std::lock_guard<std::mutex> lock(mu_);
    for (int i : slots) {
      Link* l = slots_[size_t(i)].link;
      if (slots_[size_t(i)].shm && l->shm &&
          std::find(polled.begin(), polled.end(), l) == polled.end())
        polled.push_back(l);
    }
  }
  std::unique_lock<std::mutex> lock(mu_, std::defer_lock);
  std::string problem;
  auto done = [&] {
    bool all = true;
    for (int i : slots) {
      const Slot& s = slots_[size_t(i)];
      if (s.await == Await::kNone || s.st_ready) continue;
      all = false;
      problem = ServerProblem(s);
      if (!problem.empty()) return true;
    }
    return all;
  };
  bool finished = false;
  if (!polled.empty()) {
    for (Link* l : polled) l->shm->SetPolling(shm::Dir::kDown, true);
    const auto poll_end =
        std::min(deadline, Clock::now() + std::chrono::microseconds(opt_.shm_poll_us));
    lock.lock();
    finished = done();  // rows may have come before the call
    lock.unlock();
    for (int k = 0; !finished; ++k) {
      bool got = false;
      for (Link* l : polled) {
        if (!l->shm->Empty(shm::Dir::kDown)) got = DrainShm(l, false) || got;
      }
      if (got) {
        lock.lock();
        finished = done();
        lock.unlock();
      }
      if ((k & 63) == 63 && Clock::now() >= poll_end) break;
      shm::CpuRelax();
    }
    for (Link* l : polled) l->shm->SetPolling(shm::Dir::kDown, false);
  }
  lock.lock();
  // Lockstep re-send: wake every action_resend_s and send again what is
  // still unanswered.
  const auto resend = std::chrono::microseconds(int64_t(opt_.action_resend_s * 1e6));
  while (!finished && opt_.action_resend_s > 0.0) {
    const auto wake = std::min(deadline, Clock::now() + resend);
    if (cv_.wait_until(lock, wake, done)) {
      finished = true;
      break;
    }
    if (Clock::now() >= deadline) break;
    std::vector<int> waiting;
    for (int i : slots) {
      const Slot& s = slots_[size_t(i)];
      if (s.await == Await::kStep && !s.st_ready) waiting.push_back(i);
    }
    lock.unlock();
    ResendActions(waiting);
    lock.lock();
  }
  if (!finished && !cv_.wait_until(lock, deadline, done)) {
    std::string missing;
    int n = 0;
    for (int i : slots) {
      const Slot& s = slots_[size_t(i)];
      if (s.await != Await::kNone && !s.st_ready && n++ < 8) {
        missing += " " + std::to_string(i) + "(" + s.ref.server_id + "/" +
                   std::to_string(s.ref.env_id) + ")";
      }
    }
    return Status::Unavailable(std::string(what) + " timed out; waiting for slot(s)" + missing);
  }
  if (!problem.empty()) return Status::Unavailable(std::string(what) + ": " + problem);
  return Status::Ok();
}

void Client::Impl::ResendActions(const std::vector<int>& slots) {
  struct Out {
    Link* link;
    bool batched;
    uint32_t env;
    uint64_t ep;
    uint32_t step;
    Action a;
  };
  std::vector<Out> out;
  {
    std::lock_guard<std::mutex> lock(mu_);
    for (int i : slots) {
      const Slot& s = slots_[size_t(i)];
      if (!s.sent || s.link == nullptr || s.ep != s.sent_ep || s.step != s.sent_step) continue;
      out.push_back(Out{s.link, s.batched || s.shm, uint32_t(s.ref.env_id), s.sent_ep, s.sent_step,
                        s.sent_act});
    }
    stats_.actions_resent += out.size();
  }
  if (!out.empty()) spdlog::debug("client: re-sending {} unanswered action(s)", out.size());
  // One batch per server for batched slots (the channel's included: the
  // server takes them from either), one sample per env otherwise.
  std::map<Link*, msg::ActionBatch> batches;
  for (const Out& o : out) {
    if (o.batched) {
      msg::ActionEntry e;
      e.env_id(o.env);
      e.episode_id(o.ep);
      e.step(o.step);
      e.v_mps(o.a.v_mps);
      e.w_radps(o.a.w_radps);
      batches[o.link].actions().push_back(e);
      continue;
    }
    msg::Action a;
    a.server_id(o.link->id);
    a.env_id(o.env);
    a.episode_id(o.ep);
    a.step(o.step);
    a.v_mps(o.a.v_mps);
    a.w_radps(o.a.w_radps);
    InstanceHandle_t hd;
    {
      std::lock_guard<std::mutex> lock(mu_);
      hd = o.link->action_handles[size_t(o.env)];
    }
    const bool ok = hd == eprosima::fastrtps::rtps::c_InstanceHandle_Unknown
                        ? o.link->action_w->write(&a)
                        : o.link->action_w->write(&a, hd) == ReturnCode_t::RETCODE_OK;
    if (!ok) spdlog::warn("client: re-sent action to '{}' failed", o.link->id);
  }
  for (auto& [l, b] : batches) {
    b.server_id(l->id);
    b.batch_seq(++l->batch_seq);
    if (l->batch_w->write(&b, l->batch_handle) != ReturnCode_t::RETCODE_OK)
      spdlog::warn("client: re-sent action batch to '{}' failed", l->id);
  }
}

void Client::Impl::CopyOut(const std::vector<int>& slots) {
  std::lock_guard<std::mutex> lock(mu_);
  const size_t d = size_t(obs_dim_);
  for (int i : slots) {
    Slot& s = slots_[size_t(i)];
    SlotResult& r = results_[size_t(i)];
    if (s.await == Await::kNone) {
      r.episode_ended = false;
      continue;
    }
    r.header = s.st_header;
    std::memcpy(obs_.data() + size_t(i) * d, s.st_obs.data(), d * sizeof(float));
    r.episode_ended = s.st_ended;
    if (s.st_ended) {
      r.final_header = s.st_final_header;
      std::memcpy(final_.data() + size_t(i) * d, s.st_final.data(), d * sizeof(float));
    }
    s.st_ended = false;
    s.st_ready = false;
    s.await = Await::kNone;
  }
}

Status Client::Impl::ResetSlots(const std::vector<int>& slots, const ResetSpec& spec, bool takeover,
                                Clock::time_point deadline) {
  // Group by server, keeping slot order.
  std::map<Link*, std::vector<int>> groups;
  for (int i : slots) groups[slots_[size_t(i)].link].push_back(i);
  size_t seed_index = 0;
  for (auto& [l, group] : groups) {
    NAVSAFE_RETURN_IF_ERROR(WaitServer(l->id, deadline, 0));
    bool batched = slots_[size_t(group[0])].batched;
    NAVSAFE_RETURN_IF_ERROR(Handshake(l, batched, deadline));
    const bool want_shm = batched && slots_[size_t(group[0])].want_shm && PrepareShm(l);
    {
      std::lock_guard<std::mutex> lock(mu_);
      const ServerInfo& si = servers_[l->id];
      l->instance = si.instance;
      for (int i : group) {
        Slot& s = slots_[size_t(i)];
        s.await = Await::kReset;
        s.st_ready = false;
        s.auto_reset = si.status.auto_reset();
        if (s.instance != si.instance) {
          s.instance = si.instance;
          s.have = false;
        }
      }
    }
    // One control per distinct seed (usually one per server).
    std::map<uint64_t, std::vector<uint32_t>> by_seed;
    for (int i : group) {
      uint64_t seed = 0;
      if (spec.seeds.size() == 1) seed = spec.seeds[0];
      if (spec.seeds.size() > 1 && seed_index < spec.seeds.size()) seed = spec.seeds[seed_index];
      ++seed_index;
      by_seed[seed].push_back(uint32_t(slots_[size_t(i)].ref.env_id));
    }
    for (auto& [seed, envs] : by_seed) {
      msg::Control c;
      c.command(msg::CONTROL_RESET);
      c.env_ids(envs);
      c.reset_source(spec.source);
      c.seed(seed);
      c.scenario(spec.scenario.substr(0, 255));
      c.num_humans(spec.num_humans);
      c.evaluation(spec.evaluation);
      c.batched(batched);
      c.takeover(takeover);
      c.shm(want_shm);
      msg::ControlReply rep;
      const Status cst = Control(l, c, deadline, &rep);
      // A refused or partly failed RESET can still carry a grant: the envs
      // that did reset send their rows through the channel.
      NAVSAFE_RETURN_IF_ERROR(NoteShmGrant(l, envs, rep.shm_epoch()));
      NAVSAFE_RETURN_IF_ERROR(cst);
    }
  }
  NAVSAFE_RETURN_IF_ERROR(WaitReady(slots, deadline, "reset"));
  CopyOut(slots);
  return Status::Ok();
}

Status Client::Impl::SimpleControl(const std::vector<int>& slots, msg::ControlCommand cmd,
                                   bool resume, Clock::time_point deadline) {
  std::map<Link*, std::vector<int>> groups;
  for (int i : slots) groups[slots_[size_t(i)].link].push_back(i);
  for (auto& [l, group] : groups) {
    const bool batched = slots_[size_t(group[0])].batched;
    if (resume) {
      NAVSAFE_RETURN_IF_ERROR(Handshake(l, batched, deadline));
      std::lock_guard<std::mutex> lock(mu_);
      for (int i : group) {
        Slot& s = slots_[size_t(i)];
        s.await = Await::kReset;
        s.st_ready = false;
        s.have = false;  // the re-emitted observation must be taken
      }
    }
    msg::Control c;
    c.command(cmd);
    std::vector<uint32_t> envs;
    for (int i : group) envs.push_back(uint32_t(slots_[size_t(i)].ref.env_id));
    c.env_ids(envs);
    c.batched(batched);
    c.shm(resume && batched && slots_[size_t(group[0])].want_shm && PrepareShm(l));
    msg::ControlReply rep;
    const Status cst = Control(l, c, deadline, &rep);
    if (resume) {
      NAVSAFE_RETURN_IF_ERROR(NoteShmGrant(l, envs, rep.shm_epoch()));
    } else if (cmd == msg::CONTROL_RELEASE && cst.ok()) {
      NAVSAFE_RETURN_IF_ERROR(NoteShmGrant(l, envs, 0));
    }
    NAVSAFE_RETURN_IF_ERROR(cst);
  }
  if (resume) {
    NAVSAFE_RETURN_IF_ERROR(WaitReady(slots, deadline, "resume"));
    CopyOut(slots);
  }
  return Status::Ok();
}

// --------------------------------------------------------------- Client --

Client::Client(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Client::~Client() = default;

Status Client::Create(const ClientOptions& opt, std::unique_ptr<Client>* out) {
  auto impl = std::make_unique<Impl>(opt);
  NAVSAFE_RETURN_IF_ERROR(impl->Init());
  out->reset(new Client(std::move(impl)));
  return Status::Ok();
}

const std::string& Client::client_id() const { return impl_->client_id_; }

Status Client::WaitForServers(int n, double timeout_s) {
  std::unique_lock<std::mutex> lock(impl_->mu_);
  const bool ok = impl_->cv_.wait_until(lock, Deadline(timeout_s), [&] {
    int alive = 0;
    for (const auto& [id, si] : impl_->servers_) {
      alive += si.alive && si.status.state() == msg::SERVER_RUNNING ? 1 : 0;
    }
    return alive >= n;
  });
  if (!ok) {
    return Status::Unavailable("fewer than " + std::to_string(n) + " server(s) found in domain " +
                               std::to_string(impl_->opt_.dds.domain_id) + ", partition '" +
                               impl_->opt_.dds.partition + "' within " + std::to_string(timeout_s) +
                               " s: start one there (navsafe-server --config "
                               "configs/server/lockstep.pbtxt, with the same NAVSAFE_DOMAIN_ID / "
                               "NAVSAFE_PARTITION or --domain / --partition), or let the launcher "
                               "start them (navsafe train --servers N, navsafe eval)");
  }
  return Status::Ok();
}

Status Client::WaitForServer(const std::string& id, double timeout_s, uint64_t not_instance) {
  return impl_->WaitServer(id, Deadline(timeout_s), not_instance);
}

std::vector<ServerInfo> Client::Servers() const {
  std::lock_guard<std::mutex> lock(impl_->mu_);
  std::vector<ServerInfo> v;
  for (const auto& [id, si] : impl_->servers_) {
    if (si.alive && si.status.state() == msg::SERVER_RUNNING) v.push_back(si);
  }
  return v;
}

bool Client::Server(const std::string& id, ServerInfo* out) const {
  std::lock_guard<std::mutex> lock(impl_->mu_);
  auto it = impl_->servers_.find(id);
  if (it == impl_->servers_.end()) return false;
  *out = it->second;
  return true;
}

Status Client::Attach(const std::vector<EnvRef>& envs, const AttachOptions& opt) {
  Impl& m = *impl_;
  const auto deadline = Deadline(opt.timeout_s);
  if (envs.empty()) return Status::InvalidArgument("Attach: no envs");
  if (!m.can_drive_) {
    return Status::InvalidArgument("Attach: DDS Security role " + m.role_name_ +
                                   " may not write actions (docs/security.md)");
  }
  std::vector<int> added;
  for (const EnvRef& e : envs) {
    NAVSAFE_RETURN_IF_ERROR(m.WaitServer(e.server_id, deadline, 0));
    ServerInfo si;
    Server(e.server_id, &si);
    if (e.env_id < 0 || e.env_id >= int(si.status.num_envs())) {
      return Status::InvalidArgument("env " + std::to_string(e.env_id) + " of server '" +
                                     e.server_id + "' is out of [0, " +
                                     std::to_string(si.status.num_envs()) + ")");
    }
    if (m.obs_dim_ == 0) {
      m.obs_dim_ = si.layout.size;
      m.layout_ = si.layout;
    } else if (si.layout.size != m.obs_dim_) {
      return Status::InvalidArgument("server '" + e.server_id + "' has observations of " +
                                     std::to_string(si.layout.size) + " floats, not " +
                                     std::to_string(m.obs_dim_));
    }
    Impl::Link* l = nullptr;
    NAVSAFE_RETURN_IF_ERROR(m.GetLink(e.server_id, &l));
    std::lock_guard<std::mutex> lock(m.mu_);
    if (l->slot_of_env[size_t(e.env_id)] >= 0) {
      return Status::InvalidArgument("env " + std::to_string(e.env_id) + " of server '" +
                                     e.server_id + "' is attached twice");
    }
    Impl::Slot s;
    s.ref = e;
    s.link = l;
    s.batched = opt.batched;
    s.want_shm = opt.shm && m.opt_.shm;
    s.spec = opt.reset_spec;
    s.auto_reset = si.status.auto_reset();
    l->slot_of_env[size_t(e.env_id)] = int(m.slots_.size());
    added.push_back(int(m.slots_.size()));
    m.slots_.push_back(std::move(s));
  }
  m.obs_.resize(m.slots_.size() * size_t(m.obs_dim_), 0.0f);
  m.final_.resize(m.slots_.size() * size_t(m.obs_dim_), 0.0f);
  m.results_.resize(m.slots_.size());
  if (opt.reset) return m.ResetSlots(added, opt.reset_spec, opt.takeover, deadline);
  // Without a reset the slots follow what the server publishes (real-time
  // envs) or wait for a Resume(); nothing is awaited here.
  return Status::Ok();
}

int Client::num_slots() const { return int(impl_->slots_.size()); }
int Client::obs_dim() const { return impl_->obs_dim_; }
const ObsLayout& Client::layout() const { return impl_->layout_; }
const EnvRef& Client::slot_env(int slot) const { return impl_->slots_[size_t(slot)].ref; }
const float* Client::obs() const { return impl_->obs_.data(); }
const float* Client::final_obs(int slot) const {
  return impl_->final_.data() + size_t(slot) * size_t(impl_->obs_dim_);
}
const SlotResult& Client::result(int slot) const { return impl_->results_[size_t(slot)]; }

Status Client::SendActions(const Action* actions) {
  return SendActions(impl_->AllSlots(), actions);
}

Status Client::SendActions(const std::vector<int>& slots, const Action* actions) {
  Impl& m = *impl_;
  std::vector<Impl::Link*> touched, touched_shm;
  std::vector<std::pair<int, Impl::Link*>> singles;
  {
    std::lock_guard<std::mutex> lock(m.mu_);
    for (auto& [id, l] : m.links_) {
      l->action_batch.actions().clear();
      l->shm_actions.clear();
    }
    for (int slot : slots) {
      if (slot < 0 || slot >= int(m.slots_.size())) {
        return Status::InvalidArgument("bad slot " + std::to_string(slot));
      }
      const size_t i = size_t(slot);
      Impl::Slot& s = m.slots_[i];
      if (!s.have)
        return Status::InvalidArgument("slot " + std::to_string(i) + " has no observation");
      const msg::StepHeader& h = m.results_[i].header;
      if (h.done()) continue;  // finished without auto-reset: Reset it
      s.await = Impl::Await::kStep;
      s.st_ready = false;
      s.sent = true;
      s.sent_ep = h.episode_id();
      s.sent_step = h.step();
      s.sent_act = actions[i];
      if (s.shm && s.link->shm != nullptr) {
        shm::ActEntry e{};
        e.env_id = uint32_t(s.ref.env_id);
        e.step = h.step();
        e.episode_id = h.episode_id();
        e.v_mps = actions[i].v_mps;
        e.w_radps = actions[i].w_radps;
        if (s.link->shm_actions.empty()) touched_shm.push_back(s.link);
        s.link->shm_actions.push_back(e);
      } else if (s.batched) {
        msg::ActionEntry e;
        e.env_id(uint32_t(s.ref.env_id));
        e.episode_id(h.episode_id());
        e.step(h.step());
        e.v_mps(actions[i].v_mps);
        e.w_radps(actions[i].w_radps);
        if (s.link->action_batch.actions().empty()) touched.push_back(s.link);
        s.link->action_batch.actions().push_back(e);
      } else {
        singles.emplace_back(int(i), s.link);
      }
    }
  }
  // Writes outside the lock: listeners need it to take the answers. A full
  // (or broken) channel ring sends its entries over DDS instead.
  for (Impl::Link* l : touched_shm) {
    const int n = int(l->shm_actions.size());
    const int sent =
        shm::WriteActions(l->shm.get(), l->shm->epoch(), ++l->shm_seq, l->shm_actions.data(), n);
    if (sent == n) continue;
    spdlog::warn("client: shared-memory channel of '{}' full; {} action(s) go over DDS", l->id,
                 n - sent);
    for (int k = sent; k < n; ++k) {
      const shm::ActEntry& a = l->shm_actions[size_t(k)];
      msg::ActionEntry e;
      e.env_id(a.env_id);
      e.episode_id(a.episode_id);
      e.step(a.step);
      e.v_mps(a.v_mps);
      e.w_radps(a.w_radps);
      l->action_batch.actions().push_back(e);
    }
    if (std::find(touched.begin(), touched.end(), l) == touched.end()) touched.push_back(l);
  }
  for (Impl::Link* l : touched) {
    l->action_batch.batch_seq(++l->batch_seq);
    if (l->batch_w->write(&l->action_batch, l->batch_handle) != ReturnCode_t::RETCODE_OK) {
      return Status::Internal("action batch write to '" + l->id + "' failed");
    }
  }
  for (auto& [i, l] : singles) {
    const Impl::Slot& s = m.slots_[size_t(i)];
    const msg::StepHeader& h = m.results_[size_t(i)].header;
    msg::Action& a = l->action_sample;
    a.env_id(uint32_t(s.ref.env_id));
    a.episode_id(h.episode_id());
    a.step(h.step());
    a.v_mps(actions[i].v_mps);
    a.w_radps(actions[i].w_radps);
    InstanceHandle_t& hd = l->action_handles[size_t(s.ref.env_id)];
    if (hd == eprosima::fastrtps::rtps::c_InstanceHandle_Unknown)
      hd = l->action_w->register_instance(&a);
    if (l->action_w->write(&a, hd) != ReturnCode_t::RETCODE_OK) {
      return Status::Internal("action write to '" + l->id + "' failed");
    }
  }
  return Status::Ok();
}

Status Client::AwaitStep(double timeout_s) { return AwaitStep(impl_->AllSlots(), timeout_s); }

Status Client::AwaitStep(const std::vector<int>& slots, double timeout_s) {
  for (int slot : slots) {
    if (slot < 0 || slot >= num_slots()) {
      return Status::InvalidArgument("bad slot " + std::to_string(slot));
    }
  }
  NAVSAFE_RETURN_IF_ERROR(impl_->WaitReady(slots, Deadline(timeout_s), "step"));
  impl_->CopyOut(slots);
  return Status::Ok();
}

Status Client::Step(const Action* actions, double timeout_s) {
  NAVSAFE_RETURN_IF_ERROR(SendActions(actions));
  return AwaitStep(timeout_s);
}

Status Client::WaitObservation(int slot, double timeout_s, uint64_t* seq, msg::StepHeader* header,
                               std::vector<float>* obs) {
  Impl& m = *impl_;
  if (slot < 0 || slot >= num_slots()) return Status::InvalidArgument("bad slot");
  std::unique_lock<std::mutex> lock(m.mu_);
  Impl::Slot& s = m.slots_[size_t(slot)];
  const uint64_t after = *seq;
  const auto deadline = Deadline(timeout_s);
  auto fresh = [&] { return s.seq > after && s.have; };
  // Re-send the action that answered the newest row while none comes.
  while (m.opt_.action_resend_s > 0.0 && !fresh()) {
    const auto wake = std::min(deadline, Deadline(m.opt_.action_resend_s));
    if (m.cv_.wait_until(lock, wake, fresh) || Clock::now() >= deadline) break;
    lock.unlock();
    m.ResendActions({slot});
    lock.lock();
  }
  if (!m.cv_.wait_until(lock, deadline, fresh)) {
    const std::string p = m.ServerProblem(s);
    return Status::Unavailable("no observation for slot " + std::to_string(slot) +
                               (p.empty() ? std::string() : ": " + p));
  }
  *seq = s.seq;
  if (header != nullptr) *header = s.latest_header;
  if (obs != nullptr) *obs = s.latest_header.done() ? s.st_final : s.st_obs;
  return Status::Ok();
}

Status Client::SendAction(int slot, const Action& act) {
  Impl& m = *impl_;
  if (slot < 0 || slot >= num_slots()) return Status::InvalidArgument("bad slot");
  Impl::Slot& s = m.slots_[size_t(slot)];
  Impl::Link* l = s.link;
  uint64_t ep;
  uint32_t step;
  {
    std::lock_guard<std::mutex> lock(m.mu_);
    if (!s.have)
      return Status::InvalidArgument("slot " + std::to_string(slot) + " has no observation");
    ep = s.ep;
    step = s.step;
    s.sent = true;
    s.sent_ep = ep;
    s.sent_step = step;
    s.sent_act = act;
  }
  if (s.batched) {
    msg::ActionEntry e;
    e.env_id(uint32_t(s.ref.env_id));
    e.episode_id(ep);
    e.step(step);
    e.v_mps(act.v_mps);
    e.w_radps(act.w_radps);
    msg::ActionBatch b;
    b.server_id(l->id);
    b.batch_seq(++l->batch_seq);
    b.actions().push_back(e);
    if (l->batch_w->write(&b, l->batch_handle) != ReturnCode_t::RETCODE_OK) {
      return Status::Internal("action write failed");
    }
    return Status::Ok();
  }
  msg::Action& a = l->action_sample;
  a.env_id(uint32_t(s.ref.env_id));
  a.episode_id(ep);
  a.step(step);
  a.v_mps(act.v_mps);
  a.w_radps(act.w_radps);
  InstanceHandle_t& hd = l->action_handles[size_t(s.ref.env_id)];
  if (hd == eprosima::fastrtps::rtps::c_InstanceHandle_Unknown)
    hd = l->action_w->register_instance(&a);
  if (l->action_w->write(&a, hd) != ReturnCode_t::RETCODE_OK) {
    return Status::Internal("action write failed");
  }
  return Status::Ok();
}

Status Client::Reset(const std::vector<int>& slots, const ResetSpec& spec, double timeout_s) {
  for (int i : slots) {
    if (i < 0 || i >= num_slots()) return Status::InvalidArgument("bad slot " + std::to_string(i));
  }
  return impl_->ResetSlots(slots, spec, false, Deadline(timeout_s));
}

Status Client::Pause(const std::vector<int>& slots, double timeout_s) {
  return impl_->SimpleControl(slots, msg::CONTROL_PAUSE, false, Deadline(timeout_s));
}
Status Client::Resume(const std::vector<int>& slots, double timeout_s) {
  return impl_->SimpleControl(slots, msg::CONTROL_RESUME, true, Deadline(timeout_s));
}
Status Client::Release(const std::vector<int>& slots, double timeout_s) {
  return impl_->SimpleControl(slots, msg::CONTROL_RELEASE, false, Deadline(timeout_s));
}

Status Client::SetStage(const std::string& server_id, int stage, double timeout_s) {
  msg::Control c;
  c.command(msg::CONTROL_SET_STAGE);
  c.stage(stage);
  // The envs this client drives there (a server refuses to change envs
  // another client owns; clients sharing a server set their own); none
  // attached: every env.
  {
    std::lock_guard<std::mutex> lock(impl_->mu_);
    for (const Impl::Slot& s : impl_->slots_) {
      if (s.ref.server_id == server_id) c.env_ids().push_back(uint32_t(s.ref.env_id));
    }
  }
  return SendControl(server_id, c, timeout_s);
}

Status Client::SendControl(const std::string& server_id, msg::Control c, double timeout_s,
                           msg::ControlReply* reply) {
  const auto deadline = Deadline(timeout_s);
  NAVSAFE_RETURN_IF_ERROR(impl_->WaitServer(server_id, deadline, 0));
  Impl::Link* l = nullptr;
  NAVSAFE_RETURN_IF_ERROR(impl_->GetLink(server_id, &l));
  {
    // The control writer must be matched or the (volatile) sample is lost.
    std::unique_lock<std::mutex> lock(impl_->mu_);
    const bool ok = impl_->cv_.wait_until(lock, deadline, [&] {
      auto it = impl_->servers_.find(server_id);
      return it != impl_->servers_.end() &&
             l->control_matched.count(PrefixOfStatus(it->second.status)) != 0;
    });
    if (!ok) return Status::Unavailable("control topic of '" + server_id + "' did not match");
  }
  return impl_->Control(l, std::move(c), deadline, reply);
}

Status Client::GetEnvConfig(const std::string& server_id, double timeout_s, config::EnvConfig* cfg,
                            uint64_t* fingerprint) {
  msg::Control c;
  c.command(msg::CONTROL_GET_ENV_CONFIG);
  msg::ControlReply r;
  NAVSAFE_RETURN_IF_ERROR(SendControl(server_id, c, timeout_s, &r));
  const std::string text(r.env_config().begin(), r.env_config().end());
  config::EnvConfig got;
  Status st = EnvConfigFromText(text, &got);
  if (!st.ok()) {
    return Status::Corrupt("server '" + server_id +
                           "' sent an env config that does not parse: " + st.message());
  }
  if (fingerprint != nullptr) *fingerprint = r.env_fingerprint();
  *cfg = std::move(got);
  return Status::Ok();
}

Status Client::CheckEnvConfig(const ServerInfo& si, const config::EnvConfig& mine,
                              double timeout_s) {
  const uint64_t want = EnvFingerprint(mine);
  const uint64_t have = si.status.env_fingerprint();
  if (have == want) return Status::Ok();
  const std::string head = "server '" + si.server_id + "' plays another env config (fingerprint " +
                           FingerprintToString(have) + ", here " + FingerprintToString(want) + ")";
  config::EnvConfig theirs;
  Status st = GetEnvConfig(si.server_id, timeout_s, &theirs);
  if (!st.ok()) return Status::InvalidArgument(head + "; its config: " + st.message());
  const std::vector<std::string> d = EnvConfigDiff(theirs, mine);
  if (d.empty()) {
    // Same fields, another hash: a server built with another canonical form.
    return Status::InvalidArgument(head + " although no field differs (another navsafe build?)");
  }
  std::string fields;
  for (size_t k = 0; k < d.size() && k < 8; ++k) fields += (k ? "; " : "") + d[k];
  if (d.size() > 8) fields += "; and " + std::to_string(d.size() - 8) + " more";
  return Status::InvalidArgument(head + ": " + fields + " (server's value vs this side's)");
}

Status Client::Recover(double timeout_s) {
  Impl& m = *impl_;
  const auto deadline = Deadline(timeout_s);
  std::map<Impl::Link*, std::vector<int>> broken;
  {
    std::lock_guard<std::mutex> lock(m.mu_);
    for (size_t i = 0; i < m.slots_.size(); ++i) {
      if (!m.ServerProblem(m.slots_[i]).empty()) broken[m.slots_[i].link].push_back(int(i));
    }
  }
  for (auto& [l, group] : broken) {
    uint64_t old;
    {
      std::lock_guard<std::mutex> lock(m.mu_);
      old = l->instance;
    }
    NAVSAFE_RETURN_IF_ERROR(m.WaitServer(l->id, deadline, old));
    // The interrupted episodes end here, as aborted, from the client's view:
    // their last observations become the final ones.
    const size_t d = size_t(m.obs_dim_);
    std::vector<msg::StepHeader> last;
    std::vector<float> last_obs;
    for (int i : group) {
      last.push_back(m.results_[size_t(i)].header);
      last_obs.insert(last_obs.end(), m.obs_.begin() + i * d, m.obs_.begin() + (i + 1) * d);
    }
    NAVSAFE_RETURN_IF_ERROR(m.ResetSlots(group, m.slots_[size_t(group[0])].spec, true, deadline));
    for (size_t k = 0; k < group.size(); ++k) {
      const size_t i = size_t(group[k]);
      SlotResult& r = m.results_[i];
      r.episode_ended = true;
      r.final_header = last[k];
      r.final_header.done(true);
      r.final_header.truncated(true);
      r.final_header.outcome(msg::OUTCOME_ABORTED);
      std::copy(last_obs.begin() + k * d, last_obs.begin() + (k + 1) * d, m.final_.begin() + i * d);
    }
  }
  return Status::Ok();
}

void Client::SetEpisodeCallback(std::function<void(const msg::EpisodeEvent&)> cb) {
  std::lock_guard<std::mutex> lock(impl_->mu_);
  impl_->event_cb_ = std::move(cb);
}

ClientStats Client::stats() const {
  std::lock_guard<std::mutex> lock(impl_->mu_);
  return impl_->stats_;
}

}  // namespace client
}  // namespace navsafe
