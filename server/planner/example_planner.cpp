// navsafe-example-planner: an external planner that drives one robot of a
// navsafe-server through the DDS topics alone — the generated IDL types and
// the shipped QoS profiles, no navsafe::client, no simulation code — to show
// that any planner (in any language) can be swapped in by following
// docs/protocol.md. Policy: goal seeking with reactive avoidance from the
// LiDAR scan (slow down and veer to the freer side when the front is close).
//
// Works in lockstep (answers every observation) and real time (answers the
// newest observation). Runs until SIGINT/SIGTERM (the default: --episodes 0),
// or until --episodes E finished episodes or --steps N steps.
// With --no-reset it joins the running episode and never resets (someone
// else owns the episodes). Prints one line per episode and a summary:
//   summary: episodes=E success=S collision=C timeout=T aborted=A steps=N
// Exit codes: 0 done, 1 env id out of range, 2 bad arguments or no server /
// handshake failed, 3 the server went away.
#include <signal.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include <fastdds/dds/publisher/DataWriterListener.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>

#include "navsafe/common/cli_app.h"
#include "navsafe/idl/dds_setup.h"
#include "navsafe/msg/protocolPubSubTypes.h"

namespace {

namespace fdds = eprosima::fastdds::dds;
namespace nd = navsafe::dds;
namespace msg = navsafe::msg;
using eprosima::fastrtps::types::ReturnCode_t;
using Clock = std::chrono::steady_clock;

std::atomic<bool> g_stop{false};
void OnSignal(int) { g_stop = true; }

struct Args {
  nd::DdsOptions dds;
  std::string server_id;  // empty: the first server found
  int env_id = 0;
  int episodes = 0;       // stop after this many finished episodes (0 = until stopped)
  int max_steps = 0;      // stop after this many steps (0 = no limit)
  bool reset = true;      // RESET the env first (take ownership)
  bool takeover = false;  // the RESET may take the env from another live client
  uint64_t seed = 0;      // 0: the server's seed stream, else RESET_SEED
  double timeout_s = 20.0;
  std::string client_id;
};

// The command line into `a` (over the NAVSAFE_* environment); -1 to go on,
// else the exit code (2: a bad command line).
int ParseArgs(int argc, char** argv, Args* a) {
  namespace cli = navsafe::cli;
  a->dds.security_role = nd::Role::kPlanner;
  const navsafe::Status env = nd::ApplyEnvironment(&a->dds);
  if (!env.ok()) {
    std::fprintf(stderr, "navsafe-example-planner: %s\n", env.ToString().c_str());
    return 2;
  }
  CLI::App app(
      "An external planner that drives one robot of a navsafe-server through the DDS topics "
      "alone (docs/protocol.md): goal seeking with reactive avoidance from the LiDAR scan.",
      "navsafe-example-planner");
  cli::Configure(&app);
  cli::AddString(&app, {"--server-id", {"--server"}}, &a->server_id,
                 "The server to drive (default: the first one found)", "ID");
  cli::AddInt(&app, {"--env-id", {"--env"}}, &a->env_id, 0, 65535, "Env id on the server");
  cli::AddInt(&app, "--episodes", &a->episodes, 0, 100000000,
              "Stop after this many finished episodes (0: until stopped)");
  cli::AddInt(&app, "--steps", &a->max_steps, 0, 100000000,
              "Stop after this many steps (0: no limit)");
  bool no_reset = false;
  cli::AddFlag(&app, "--no-reset", &no_reset,
               "Join the running episode and never reset (someone else owns the episodes)");
  cli::AddFlag(&app, "--takeover", &a->takeover,
               "The RESET may take the env from another live client (logged and counted by the "
               "server; refused with allow_takeover: false)");
  cli::AddU64(&app, "--seed", &a->seed, "0: the server's seed stream, else RESET_SEED with it");
  cli::AddDouble(&app, "--timeout", &a->timeout_s, 0.001, 1e6,
                 "Seconds to wait for the server and for each observation");
  cli::AddInt(&app, "--domain", &a->dds.domain_id, 0, 232, "DDS domain id");
  cli::AddString(&app, "--partition", &a->dds.partition, "DDS partition", "P");
  cli::AddParsed(
      &app, "--transport",
      [a](const std::string& v) {
        const navsafe::Status st = nd::ParseTransport(v, &a->dds.transport);
        return st.ok() ? std::string() : st.message();
      },
      "DDS transports", "shm_udp|udp|loopback|discovery");
  cli::AddString(&app, "--client-id", &a->client_id, "This client's id", "ID");
  app.footer(
      "Prints one line per episode and a summary. Exit codes: 0 done, 1 env id out of range, 2 "
      "bad arguments or no server / handshake failed, 3 the server went away.");
  const int rc = cli::Parse(&app, argc, argv);
  a->reset = !no_reset;
  return rc;
}

// Counts matched remote endpoints per participant.
class MatchWriter : public fdds::DataWriterListener {
 public:
  void on_publication_matched(fdds::DataWriter*, const fdds::PublicationMatchedStatus& s) override {
    std::lock_guard<std::mutex> l(mu);
    peers[nd::PrefixOf(s.last_subscription_handle)] += s.current_count_change;
  }
  bool Has(const nd::GuidPrefix& p) {
    std::lock_guard<std::mutex> l(mu);
    return peers[p] > 0;
  }
  std::mutex mu;
  std::map<nd::GuidPrefix, int> peers;
};
class MatchReader : public fdds::DataReaderListener {
 public:
  void on_subscription_matched(fdds::DataReader*,
                               const fdds::SubscriptionMatchedStatus& s) override {
    std::lock_guard<std::mutex> l(mu);
    peers[nd::PrefixOf(s.last_publication_handle)] += s.current_count_change;
  }
  bool Has(const nd::GuidPrefix& p) {
    std::lock_guard<std::mutex> l(mu);
    return peers[p] > 0;
  }
  std::mutex mu;
  std::map<nd::GuidPrefix, int> peers;
};

struct Policy {
  msg::ObsLayout layout;
  double first_beam_rad = -M_PI / 2;
  double range_max_m = 8.0;
  double v_max = 0.6, v_min = 0.0, w_max = 0.52, w_min = -0.52;

  // Beam index of a robot-frame angle.
  int Beam(double angle_rad) const {
    const int n = int(layout.num_beams());
    const double step = 2.0 * M_PI / n;
    int b = int(std::lround((angle_rad - first_beam_rad) / step)) % n;
    return b < 0 ? b + n : b;
  }
  double SectorMin(const float* scan, double from, double to) const {
    double m = range_max_m;
    for (double a = from; a <= to; a += M_PI / 180.0) m = std::min(m, double(scan[Beam(a)]));
    return m;
  }
  double SectorMean(const float* scan, double from, double to) const {
    double s = 0;
    int n = 0;
    for (double a = from; a <= to; a += M_PI / 180.0, ++n) s += scan[Beam(a)];
    return n ? s / n : range_max_m;
  }
  // Goal seeking with reactive avoidance.
  void Act(const std::vector<float>& obs, double* v, double* w) const {
    const float* scan = obs.data() + layout.scan_offset();
    const float* robot = obs.data() + layout.robot_offset();
    const double d_goal = robot[0];  // d_ag [m]
    const double phi = robot[6];     // goal angle in the robot frame [rad]
    const double deg = M_PI / 180.0;
    const double front = SectorMin(scan, -30 * deg, 30 * deg);
    const double left = SectorMean(scan, 20 * deg, 90 * deg);
    const double right = SectorMean(scan, -90 * deg, -20 * deg);
    double turn = 1.5 * phi;
    double speed = v_max * std::clamp(1.0 - std::fabs(phi) / (M_PI / 2), 0.15, 1.0);
    speed = std::min(speed, 0.6 * d_goal + 0.1);  // arrive, do not orbit
    if (front < 2.0) {
      // Something ahead: slow down and veer towards the freer side.
      speed *= std::clamp((front - 0.5) / 1.5, 0.0, 1.0);
      turn += (left >= right ? 1.0 : -1.0) * w_max * std::clamp((2.0 - front) / 1.5, 0.0, 1.0);
    }
    *v = std::clamp(speed, v_min, v_max);
    *w = std::clamp(turn, w_min, w_max);
  }
};

int Run(const Args& a) {
  fdds::DomainParticipant* p = nullptr;
  navsafe::Status st = nd::CreateParticipant(a.dds, nullptr, fdds::StatusMask::none(), &p);
  if (!st.ok()) {
    std::fprintf(stderr, "planner: %s\n", st.ToString().c_str());
    return 2;
  }
  struct Cleanup {
    fdds::DomainParticipant* p;
    ~Cleanup() { nd::DeleteParticipant(p); }
  } cleanup{p};
  const auto deadline = Clock::now() + std::chrono::milliseconds(int64_t(a.timeout_s * 1000));

  // 1. Find the server on the status topic (experiment partition).
  fdds::Topic* t_status;
  fdds::Subscriber* status_sub;
  fdds::DataReader* status_r;
  if (!nd::GetTopicOf<msg::ServerStatusPubSubType>(p, nd::kTopicServerStatus, &t_status).ok() ||
      !nd::CreateSubscriber(p, a.dds.partition, &status_sub).ok() ||
      !nd::CreateReader(status_sub, t_status, nd::kQosStatusReader, nullptr,
                        fdds::StatusMask::none(), &status_r)
           .ok()) {
    return 2;
  }
  msg::ServerStatus server;
  bool found = false;
  while (!found && !g_stop && Clock::now() < deadline) {
    fdds::SampleInfo info;
    msg::ServerStatus s;
    while (status_r->take_next_sample(&s, &info) == ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data || s.state() != msg::SERVER_RUNNING) continue;
      if (!a.server_id.empty() && s.server_id() != a.server_id.c_str()) continue;
      server = s;
      found = true;
    }
    if (!found) std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  if (!found) {
    std::fprintf(stderr, "planner: no running server found\n");
    return 2;
  }
  const std::string sid = server.server_id().c_str();
  if (a.env_id >= int(server.num_envs())) {
    std::fprintf(stderr, "planner: env %d out of range (server has %u)\n", a.env_id,
                 server.num_envs());
    return 1;
  }
  nd::GuidPrefix server_prefix;
  for (size_t i = 0; i < server_prefix.size(); ++i) {
    server_prefix[i] = server.participant_guid_prefix()[i];
  }
  Policy pol;
  pol.layout = server.layout();
  pol.first_beam_rad = server.lidar_first_beam_rad();
  pol.range_max_m = server.lidar_range_max_m();
  pol.v_min = server.v_min_mps();
  pol.v_max = server.v_max_mps();
  pol.w_min = server.w_min_radps();
  pol.w_max = server.w_max_radps();
  const bool realtime = server.mode() == msg::MODE_REALTIME;
  std::printf("planner: server '%s' (%s), env %d\n", sid.c_str(),
              realtime ? "real time" : "lockstep", a.env_id);

  // 2. The server's data partition: observations in, actions and control out.
  fdds::Publisher* pub;
  fdds::Subscriber* sub;
  fdds::Topic *t_obs, *t_act, *t_ctrl, *t_reply;
  fdds::DataReader *obs_r, *reply_r;
  fdds::DataWriter *act_w, *ctrl_w;
  MatchReader obs_m;
  MatchWriter act_m, ctrl_m;
  const std::string part = server.data_partition().c_str();
  if (!nd::GetTopicOf<msg::ObservationPubSubType>(p, nd::kTopicObservation, &t_obs).ok() ||
      !nd::GetTopicOf<msg::ActionPubSubType>(p, nd::kTopicAction, &t_act).ok() ||
      !nd::GetTopicOf<msg::ControlPubSubType>(p, nd::kTopicControl, &t_ctrl).ok() ||
      !nd::GetTopicOf<msg::ControlReplyPubSubType>(p, nd::kTopicControlReply, &t_reply).ok() ||
      !nd::CreatePublisher(p, part, &pub).ok() || !nd::CreateSubscriber(p, part, &sub).ok() ||
      !nd::CreateReader(sub, t_obs, nd::kQosObservationReader, &obs_m,
                        fdds::StatusMask::subscription_matched(), &obs_r)
           .ok() ||
      !nd::CreateReader(sub, t_reply, nd::kQosControlReplyReader, nullptr, fdds::StatusMask::none(),
                        &reply_r)
           .ok() ||
      !nd::CreateWriter(pub, t_act, nd::kQosActionWriter, &act_m,
                        fdds::StatusMask::publication_matched(), &act_w)
           .ok() ||
      !nd::CreateWriter(pub, t_ctrl, nd::kQosControlWriter, &ctrl_m,
                        fdds::StatusMask::publication_matched(), &ctrl_w)
           .ok()) {
    std::fprintf(stderr, "planner: cannot create the data endpoints\n");
    return 2;
  }
  // 3. Handshake: every endpoint matched with the server's participant, so
  // neither the RESET, nor the first observation, nor an action is lost.
  while (!(obs_m.Has(server_prefix) && act_m.Has(server_prefix) && ctrl_m.Has(server_prefix))) {
    if (g_stop || Clock::now() >= deadline) {
      std::fprintf(stderr, "planner: handshake with '%s' timed out\n", sid.c_str());
      return 2;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  const std::string cid = a.client_id.empty() ? "planner-" + nd::DeriveServerId() : a.client_id;
  uint64_t request = 0;
  auto reset = [&]() -> bool {
    msg::Control c;
    c.server_id(sid);
    c.client_id(cid.substr(0, 47));
    c.request_id(++request);
    c.command(msg::CONTROL_RESET);
    c.env_ids({uint32_t(a.env_id)});
    c.reset_source(a.seed != 0 ? msg::RESET_SEED : msg::RESET_STREAM);
    c.seed(a.seed + request - 1);
    c.num_humans(-1);
    c.takeover(a.takeover);
    ctrl_w->write(&c);
    const auto until = Clock::now() + std::chrono::seconds(5);
    while (Clock::now() < until && !g_stop) {
      msg::ControlReply r;
      fdds::SampleInfo info;
      while (reply_r->take_next_sample(&r, &info) == ReturnCode_t::RETCODE_OK) {
        if (info.valid_data && r.client_id() == c.client_id() && r.request_id() == c.request_id()) {
          if (!r.ok()) std::fprintf(stderr, "planner: reset refused: %s\n", r.error().c_str());
          return r.ok();
        }
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    return false;
  };
  if (a.reset && !reset()) return 2;

  // 4. Act on every observation of our env.
  int episodes = 0, success = 0, collision = 0, timeout = 0, aborted = 0;
  long steps = 0;
  uint64_t last_ep = 0;
  uint32_t last_step = 0;
  bool last_done = false;
  bool have = false;
  uint64_t reset_after = ~0ull;  // the finished episode our last RESET followed
  auto last_seen = Clock::now();
  msg::Observation o;
  msg::Action act;
  act.server_id(sid);
  act.env_id(uint32_t(a.env_id));
  // Lockstep: the action sent last is sent again every second while no
  // newer observation comes (a lost sample must not stall the env; the
  // server counts the extra copies as duplicates).
  bool sent = false;
  auto sent_at = Clock::now();
  const auto resend_every = std::chrono::seconds(1);
  int rc = 0;
  // Replies to other clients (every reply of the partition reaches this
  // reader) are taken as they come, so that they never pile up in its
  // history: a peer's control flood would otherwise grow it to its resource
  // limits between two of our resets.
  auto drain_replies = [&] {
    msg::ControlReply r;
    fdds::SampleInfo info;
    while (reply_r->take_next_sample(&r, &info) == ReturnCode_t::RETCODE_OK) {
    }
  };
  while (!g_stop) {
    drain_replies();
    if (a.episodes > 0 && episodes >= a.episodes) break;
    if (a.max_steps > 0 && steps >= a.max_steps) break;
    const eprosima::fastrtps::Duration_t wait(0, 200000000);
    if (!obs_r->wait_for_unread_message(wait)) {
      if (sent && !last_done && Clock::now() - sent_at >= resend_every) {
        act_w->write(&act);
        sent_at = Clock::now();
      }
      if (Clock::now() - last_seen > std::chrono::milliseconds(int64_t(a.timeout_s * 1000))) {
        std::fprintf(stderr, "planner: no observation for %.1f s: server gone?\n", a.timeout_s);
        rc = 3;
        break;
      }
      continue;
    }
    // Take everything; act on the newest observation of our env.
    fdds::SampleInfo info;
    bool fresh = false;
    std::vector<float> obs;
    msg::StepHeader h;
    while (obs_r->take_next_sample(&o, &info) == ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data || o.env_id() != uint32_t(a.env_id)) continue;
      if (o.obs().size() != pol.layout.size()) continue;
      const msg::StepHeader& oh = o.header();
      const bool newer =
          !have || oh.episode_id() > last_ep ||
          (oh.episode_id() == last_ep &&
           (oh.step() > last_step || (oh.step() == last_step && oh.done() && !last_done)));
      if (!newer) continue;
      have = true;
      last_ep = oh.episode_id();
      last_step = oh.step();
      last_done = oh.done();
      if (oh.done()) {
        ++episodes;
        switch (oh.outcome()) {
          case msg::OUTCOME_SUCCESS:
            ++success;
            break;
          case msg::OUTCOME_COLLISION:
            ++collision;
            break;
          case msg::OUTCOME_TIMEOUT:
            ++timeout;
            break;
          default:
            ++aborted;
            break;
        }
        std::printf("planner: episode %llu ended: outcome %d after %u steps (%.1f s)\n",
                    static_cast<unsigned long long>(oh.episode_id()), int(oh.outcome()), oh.step(),
                    oh.sim_time_s());
        std::fflush(stdout);
        fresh = false;
        continue;
      }
      h = oh;
      obs = o.obs();
      fresh = true;
    }
    last_seen = Clock::now();
    if (!fresh) {
      // Our env's episode ended; without auto-reset it waits for a RESET,
      // one per finished episode. (Nothing fresh can also mean only other
      // envs' observations came: a RESET then would abort our episode.)
      if (a.reset && have && last_done && reset_after != last_ep && !server.auto_reset() &&
          (a.episodes == 0 || episodes < a.episodes)) {
        reset_after = last_ep;
        if (!reset()) break;
      }
      continue;
    }
    double v, w;
    pol.Act(obs, &v, &w);
    act.episode_id(h.episode_id());
    act.step(h.step());
    act.v_mps(v);
    act.w_radps(w);
    act_w->write(&act);
    sent = true;
    sent_at = Clock::now();
    ++steps;
  }
  std::printf("summary: episodes=%d success=%d collision=%d timeout=%d aborted=%d steps=%ld\n",
              episodes, success, collision, timeout, aborted, steps);
  std::fflush(stdout);
  return rc;
}

}  // namespace

int main(int argc, char** argv) {
  Args a;
  if (const int rc = ParseArgs(argc, argv, &a); rc >= 0) return rc;
  signal(SIGINT, OnSignal);
  signal(SIGTERM, OnSignal);
  return Run(a);
}
