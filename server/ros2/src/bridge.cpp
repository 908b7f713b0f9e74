#include "navsafe/ros2/bridge.h"

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <chrono>
#include <condition_variable>
#include <mutex>
#include <thread>
#include <vector>

#include <spdlog/spdlog.h>
#include <fastdds/dds/subscriber/SampleInfo.hpp>

#include "navsafe/client/client.h"
#include "navsafe/msg/protocolPubSubTypes.h"
#include "navsafe/ros2/convert.h"
#include "navsafe/ros2/ros2_msgsPubSubTypes.h"

namespace navsafe {
namespace ros2 {

namespace fdds = eprosima::fastdds::dds;
using ReturnCode_t = eprosima::fastrtps::types::ReturnCode_t;
using Clock = std::chrono::steady_clock;

std::string RosTopic(const std::string& ros_name) {
  return "rt/" + (ros_name.rfind('/', 0) == 0 ? ros_name.substr(1) : ros_name);
}

Status ValidateRobotPrefix(const std::string& prefix) {
  bool ok = !prefix.empty() && prefix.size() <= 32 &&
            (std::isalpha(static_cast<unsigned char>(prefix[0])) || prefix[0] == '_');
  for (char c : prefix) ok = ok && (std::isalnum(static_cast<unsigned char>(c)) || c == '_');
  if (!ok) {
    return Status::InvalidArgument("robot prefix '" + prefix +
                                   "' is not a ROS 2 name token ([A-Za-z_][A-Za-z0-9_]*, at "
                                   "most 32 characters)");
  }
  return Status::Ok();
}

class Bridge::Impl {
 public:
  explicit Impl(const BridgeOptions& o) : opt(o) {}
  ~Impl() {
    for (auto* p : participants) dds::DeleteParticipant(p);
  }

  // Hands each valid Twist of robot k to the relay loop.
  class CmdListener : public fdds::DataReaderListener {
   public:
    CmdListener(Impl* m, int k) : m_(m), k_(k) {}
    void on_data_available(fdds::DataReader* r) override {
      gm::Twist_ t;
      fdds::SampleInfo info;
      while (r->take_next_sample(&t, &info) == ReturnCode_t::RETCODE_OK) {
        if (info.valid_data) m_->OnTwist(k_, t);
      }
    }

   private:
    Impl* m_;
    int k_;
  };

  // Keeps the newest world state of each env of our server.
  class WorldListener : public fdds::DataReaderListener {
   public:
    explicit WorldListener(Impl* m) : m_(m) {}
    void on_data_available(fdds::DataReader* r) override {
      msg::WorldState w;
      fdds::SampleInfo info;
      while (r->take_next_sample(&w, &info) == ReturnCode_t::RETCODE_OK) {
        if (info.valid_data) m_->OnWorld(w);
      }
    }

   private:
    Impl* m_;
  };

  void OnTwist(int k, const gm::Twist_& t) {
    const TwistVerdict v = JudgeTwist(t, box);
    std::lock_guard<std::mutex> lock(mu);
    ++st.twists;
    if (v.nonfinite) {
      if (st.twists_nonfinite++ < 20) {
        spdlog::warn("{}/cmd_vel: non-finite Twist (linear.x {}, angular.z {}): a stop",
                     names[size_t(k)], t.linear().x(), t.angular().z());
      }
    }
    if (v.out_of_box) ++st.twists_out_of_box;
    if (v.other_axes) ++st.twists_other_axes;
    robots[size_t(k)].cmd = v;
    robots[size_t(k)].cmd_pending = true;
    cv.notify_one();
  }

  void OnWorld(const msg::WorldState& w) {
    std::lock_guard<std::mutex> lock(mu);
    if (std::string(w.server_id().c_str()) != server_id || w.server_instance() != instance ||
        w.env_id() >= robots.size()) {
      ++st.world_foreign;
      return;
    }
    Robot& r = robots[w.env_id()];
    r.world = w;
    ++r.world_seq;
  }

  Status Init();
  Status Relay();
  template <class T>
  void Write(fdds::DataWriter* w, T* sample) {
    // write(data, handle): write(data) returns a bool in Fast DDS 2.9.
    const ReturnCode_t rc = w->write(sample, fdds::HANDLE_NIL);
    if (rc != ReturnCode_t::RETCODE_OK) {
      std::lock_guard<std::mutex> lock(mu);
      if (st.writes_failed++ < 10) {
        spdlog::warn("write on {} failed: return code {}", w->get_topic()->get_name(), rc());
      }
    }
  }

  struct Robot {
    fdds::DataWriter* scan_w = nullptr;
    fdds::DataWriter* odom_w = nullptr;
    fdds::DataWriter* people_w = nullptr;
    fdds::DataReader* cmd_r = nullptr;
    std::unique_ptr<CmdListener> cmd_listener;
    double t_s = 0.0;  // sim time of its newest observation
    // Guarded by mu.
    bool cmd_pending = false;
    TwistVerdict cmd;
    msg::WorldState world;
    uint64_t world_seq = 0;
    uint64_t world_sent = 0;
  };

  BridgeOptions opt;
  std::unique_ptr<client::Client> client;
  std::string server_id;
  uint64_t instance = 0;
  ScanGeometry geom;
  CommandBox box;
  double dt_s = 0.1;
  std::vector<std::string> names;
  std::vector<RobotFrames> frames;
  std::vector<fdds::DomainParticipant*> participants;
  fdds::DataWriter* tf_w = nullptr;
  fdds::DataWriter* clock_w = nullptr;
  std::unique_ptr<WorldListener> world_listener;

  mutable std::mutex mu;
  std::condition_variable cv;
  std::vector<Robot> robots;
  BridgeStats st;
  std::atomic<bool> stop{false};
};

Status Bridge::Impl::Init() {
  NAVSAFE_RETURN_IF_ERROR(ValidateRobotPrefix(opt.robot_prefix));
  if (opt.ros_domain_id < -1 || opt.ros_domain_id > 232) {
    return Status::InvalidArgument("ROS 2 domain id " + std::to_string(opt.ros_domain_id) +
                                   " is out of [0, 232]");
  }
  // The navsafe side: the client library, following the envs.
  client::ClientOptions co;
  co.dds = opt.dds;
  co.dds.participant_name = "navsafe-ros2-bridge";
  co.apply_environment = false;
  co.shm = false;            // real-time servers offer no channel
  co.action_resend_s = 0.0;  // real time: a command is the latest, never re-sent
  co.client_id = "navsafe-ros2-bridge-" + std::to_string(::getpid());  // in EnvStatus.owner
  NAVSAFE_RETURN_IF_ERROR(client::Client::Create(co, &client));
  client::ServerInfo si;
  if (opt.server_id.empty()) {
    const auto deadline = Clock::now() + std::chrono::duration<double>(opt.server_timeout_s);
    for (;;) {
      for (const client::ServerInfo& s : client->Servers()) {
        if (s.alive && s.status.mode() == msg::MODE_REALTIME) {
          si = s;
          break;
        }
      }
      if (!si.server_id.empty()) break;
      if (Clock::now() >= deadline) {
        return Status::Unavailable("no real-time navsafe server in domain " +
                                   std::to_string(opt.dds.domain_id) + ", partition '" +
                                   opt.dds.partition + "' within " +
                                   std::to_string(opt.server_timeout_s) + " s");
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
  } else {
    NAVSAFE_RETURN_IF_ERROR(client->WaitForServer(opt.server_id, opt.server_timeout_s));
    client->Server(opt.server_id, &si);
  }
  const msg::ServerStatus& s = si.status;
  if (s.mode() != msg::MODE_REALTIME) {
    return Status::InvalidArgument("server '" + si.server_id +
                                   "' runs in lockstep; the ROS 2 bridge needs a real-time "
                                   "server (mode: MODE_REALTIME)");
  }
  server_id = si.server_id;
  instance = si.instance;
  dt_s = s.dt_s() > 0.0 ? s.dt_s() : 0.1;
  geom.first_beam_rad = s.lidar_first_beam_rad();
  geom.range_max_m = s.lidar_range_max_m();
  geom.scan_time_s = s.realtime_rate_hz() > 0.0 ? 1.0 / s.realtime_rate_hz() : dt_s;
  box = {s.v_min_mps(), s.v_max_mps(), s.w_min_radps(), s.w_max_radps()};
  const int n = int(s.num_envs());
  robots.resize(size_t(n));
  std::vector<client::EnvRef> envs;
  for (int k = 0; k < n; ++k) {
    names.push_back(opt.robot_prefix + std::to_string(k));
    frames.push_back(FramesOf(names.back()));
    envs.push_back({server_id, k});
  }
  client::AttachOptions ao;
  ao.batched = false;
  ao.shm = false;
  ao.reset = opt.own;
  NAVSAFE_RETURN_IF_ERROR(client->Attach(envs, ao));

  // The ROS 2 side: no partition, ROS 2's QoS profiles.
  dds::DdsOptions ro = opt.dds;
  ro.domain_id = opt.ros_domain_id >= 0 ? opt.ros_domain_id : opt.dds.domain_id;
  ro.participant_name = "navsafe-ros2-bridge";
  fdds::DomainParticipant* rp = nullptr;
  NAVSAFE_RETURN_IF_ERROR(dds::CreateParticipant(ro, nullptr, fdds::StatusMask::none(), &rp));
  participants.push_back(rp);
  fdds::DomainParticipant* np = rp;
  if (ro.domain_id != opt.dds.domain_id) {
    dds::DdsOptions no = opt.dds;
    no.participant_name = "navsafe-ros2-bridge";
    NAVSAFE_RETURN_IF_ERROR(dds::CreateParticipant(no, nullptr, fdds::StatusMask::none(), &np));
    participants.push_back(np);
  }
  fdds::Publisher* pub = rp->create_publisher(fdds::PUBLISHER_QOS_DEFAULT);
  fdds::Subscriber* sub = rp->create_subscriber(fdds::SUBSCRIBER_QOS_DEFAULT);
  if (pub == nullptr || sub == nullptr) return Status::Internal("cannot create ROS 2 endpoints");
  using namespace sensor_msgs::msg::dds_;
  for (int k = 0; k < n; ++k) {
    Robot& r = robots[size_t(k)];
    fdds::Topic* t = nullptr;
    const std::string base = RosTopic(names[size_t(k)]) + "/";
    NAVSAFE_RETURN_IF_ERROR(dds::GetTopicOf<LaserScan_PubSubType>(rp, (base + "scan").c_str(), &t));
    NAVSAFE_RETURN_IF_ERROR(dds::CreateWriter(pub, t, "ros2.sensor_data.writer", nullptr,
                                              fdds::StatusMask::none(), &r.scan_w));
    NAVSAFE_RETURN_IF_ERROR(
        dds::GetTopicOf<nav_msgs::msg::dds_::Odometry_PubSubType>(rp, (base + "odom").c_str(), &t));
    NAVSAFE_RETURN_IF_ERROR(dds::CreateWriter(pub, t, "ros2.default.writer", nullptr,
                                              fdds::StatusMask::none(), &r.odom_w));
    NAVSAFE_RETURN_IF_ERROR(
        dds::GetTopicOf<vm::MarkerArray_PubSubType>(rp, (base + "people").c_str(), &t));
    NAVSAFE_RETURN_IF_ERROR(dds::CreateWriter(pub, t, "ros2.default.writer", nullptr,
                                              fdds::StatusMask::none(), &r.people_w));
    NAVSAFE_RETURN_IF_ERROR(
        dds::GetTopicOf<gm::Twist_PubSubType>(rp, (base + "cmd_vel").c_str(), &t));
    r.cmd_listener = std::make_unique<CmdListener>(this, k);
    NAVSAFE_RETURN_IF_ERROR(dds::CreateReader(sub, t, "ros2.default.reader", r.cmd_listener.get(),
                                              fdds::StatusMask::data_available(), &r.cmd_r));
  }
  fdds::Topic* t = nullptr;
  NAVSAFE_RETURN_IF_ERROR(
      dds::GetTopicOf<tf2_msgs::msg::dds_::TFMessage_PubSubType>(rp, RosTopic("/tf").c_str(), &t));
  NAVSAFE_RETURN_IF_ERROR(
      dds::CreateWriter(pub, t, "ros2.tf.writer", nullptr, fdds::StatusMask::none(), &tf_w));
  if (opt.publish_clock) {
    NAVSAFE_RETURN_IF_ERROR(dds::GetTopicOf<rosgraph_msgs::msg::dds_::Clock_PubSubType>(
        rp, RosTopic("/clock").c_str(), &t));
    NAVSAFE_RETURN_IF_ERROR(dds::CreateWriter(pub, t, "ros2.clock.writer", nullptr,
                                              fdds::StatusMask::none(), &clock_w));
  }

  // People: the server's world states, in its data partition.
  fdds::Subscriber* wsub = nullptr;
  NAVSAFE_RETURN_IF_ERROR(
      dds::CreateSubscriber(np, std::string(s.data_partition().c_str()), &wsub));
  NAVSAFE_RETURN_IF_ERROR(
      dds::GetTopicOf<msg::WorldStatePubSubType>(np, dds::kTopicWorldState, &t));
  world_listener = std::make_unique<WorldListener>(this);
  fdds::DataReader* wr = nullptr;
  NAVSAFE_RETURN_IF_ERROR(dds::CreateReader(wsub, t, dds::kQosWorldStateReader,
                                            world_listener.get(),
                                            fdds::StatusMask::data_available(), &wr));
  spdlog::info("bridging server '{}' ({} robots {}0..{}{}, ROS 2 domain {}){}", server_id, n,
               opt.robot_prefix, opt.robot_prefix, n - 1, ro.domain_id,
               opt.own ? ", owning its envs" : "");
  return Status::Ok();
}

Status Bridge::Impl::Relay() {
  const int n = int(robots.size());
  SimClock sim(n, dt_s);
  double clock_sent_s = -1.0;
  std::vector<uint64_t> seq(size_t(n), 0);
  msg::StepHeader h;
  std::vector<float> obs;
  const ObsLayout lay = client->layout();
  auto last_seen = Clock::now();
  auto next_check = Clock::now();
  while (!stop.load()) {
    // Observations: scan, odometry, TF of each robot with a new row.
    tf2_msgs::msg::dds_::TFMessage_ tf;
    for (int k = 0; k < n; ++k) {
      uint64_t s = seq[size_t(k)];
      if (!client->WaitObservation(k, 0.0, &s, &h, &obs).ok() || s == seq[size_t(k)]) continue;
      seq[size_t(k)] = s;
      Robot& r = robots[size_t(k)];
      r.t_s = sim.Observe(k, h.episode_id(), h.step(), h.done());
      const bi::Time_ stamp = ToTime(r.t_s);
      if (size_t(lay.scan_offset) + size_t(lay.num_beams) <= obs.size()) {
        auto scan = ToLaserScan(obs.data() + lay.scan_offset, lay.num_beams, geom, stamp,
                                frames[size_t(k)].base_link);
        Write(r.scan_w, &scan);
      }
      auto odom = ToOdometry(h.robot(), stamp, frames[size_t(k)]);
      Write(r.odom_w, &odom);
      tf.transforms().push_back(ToTransform(h.robot(), stamp, frames[size_t(k)]));
      std::lock_guard<std::mutex> lock(mu);
      ++st.scans;
      ++st.odoms;
    }
    if (!tf.transforms().empty()) Write(tf_w, &tf);
    if (clock_w != nullptr && sim.Time() > clock_sent_s) {
      clock_sent_s = sim.Time();
      rosgraph_msgs::msg::dds_::Clock_ c;
      c.clock(ToTime(clock_sent_s));
      Write(clock_w, &c);
      std::lock_guard<std::mutex> lock(mu);
      ++st.clocks;
    }

    // Commands and people handed over by the listeners.
    std::vector<std::pair<int, TwistVerdict>> cmds;
    std::vector<std::pair<int, msg::WorldState>> worlds;
    {
      std::unique_lock<std::mutex> lock(mu);
      for (int k = 0; k < n; ++k) {
        Robot& r = robots[size_t(k)];
        if (r.cmd_pending) {
          cmds.emplace_back(k, r.cmd);
          r.cmd_pending = false;
        }
        if (r.world_seq != r.world_sent) {
          worlds.emplace_back(k, r.world);
          r.world_sent = r.world_seq;
        }
      }
    }
    for (const auto& [k, v] : cmds) {
      Action a;
      a.v_mps = v.v_mps;
      a.w_radps = v.w_radps;
      const Status s = client->SendAction(k, a);
      std::lock_guard<std::mutex> lock(mu);
      if (s.ok()) {
        ++st.twists_forwarded;
      } else if (st.twists_dropped++ < 20) {
        spdlog::warn("{}/cmd_vel: not forwarded: {}", names[size_t(k)], s.ToString());
      }
    }
    for (auto& [k, w] : worlds) {
      auto markers = ToPeopleMarkers(w, ToTime(robots[size_t(k)].t_s), frames[size_t(k)]);
      Write(robots[size_t(k)].people_w, &markers);
      std::lock_guard<std::mutex> lock(mu);
      ++st.people;
    }

    // The server's liveness (its status heartbeat, through the client).
    const auto now = Clock::now();
    if (now >= next_check) {
      next_check = now + std::chrono::milliseconds(500);
      client::ServerInfo si;
      if (client->Server(server_id, &si) && si.alive && si.instance == instance) {
        last_seen = now;
      } else if (now - last_seen > std::chrono::duration<double>(opt.server_lost_s)) {
        return Status::Unavailable("server '" + server_id + "' is gone (or restarted) for " +
                                   std::to_string(opt.server_lost_s) + " s");
      }
    }
    // Sleep until a command arrives or 10 ms pass: observations come at the
    // server's rate (10 Hz by default) and go out within 10 ms; commands go
    // out at once. (5 ms cost 3.5 % of a core on a loaded 2-core machine.)
    std::unique_lock<std::mutex> lock(mu);
    cv.wait_for(lock, std::chrono::milliseconds(10), [&] {
      if (stop.load()) return true;
      for (const Robot& r : robots)
        if (r.cmd_pending) return true;
      return false;
    });
  }
  return Status::Ok();
}

Bridge::Bridge(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Bridge::~Bridge() = default;

Status Bridge::Create(const BridgeOptions& opt, std::unique_ptr<Bridge>* out) {
  auto impl = std::make_unique<Impl>(opt);
  NAVSAFE_RETURN_IF_ERROR(impl->Init());
  out->reset(new Bridge(std::move(impl)));
  return Status::Ok();
}

const std::string& Bridge::server_id() const { return impl_->server_id; }
int Bridge::num_robots() const { return int(impl_->robots.size()); }
Status Bridge::Run() { return impl_->Relay(); }
void Bridge::Stop() {
  impl_->stop = true;
  std::lock_guard<std::mutex> lock(impl_->mu);
  impl_->cv.notify_all();
}
BridgeStats Bridge::stats() const {
  std::lock_guard<std::mutex> lock(impl_->mu);
  BridgeStats s = impl_->st;
  s.twists_malformed = dds::MalformedSampleCounter().load();
  return s;
}

}  // namespace ros2
}  // namespace navsafe
