// navsafe-server under bad conditions, with real processes on loopback: a
// client killed mid-episode, a server killed and restarted, foreign,
// duplicated, late and malformed samples, two servers in one domain, an
// explicit server id already in use, a clean SIGTERM shutdown, and the
// shared-memory lockstep channel's killed client and foreign messages.
#include <signal.h>
#include <sys/wait.h>

#include <atomic>
#include <cmath>
#include <cstring>
#include <mutex>
#include <thread>

#include <fastcdr/Cdr.h>
#include <fastcdr/FastBuffer.h>
#include <fastdds/dds/publisher/DataWriterListener.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>

#include "navsafe/common/scenario.h"
#include "navsafe/idl/shm_lockstep.h"
#include "navsafe/msg/protocolPubSubTypes.h"
#include "raw_peer.h"
#include "test_support.h"

namespace navsafe {
namespace {

namespace fdds = eprosima::fastdds::dds;
using eprosima::fastrtps::types::ReturnCode_t;
using testing::ClientOpts;
using testing::Eventually;
using testing::MakeTestDds;
using testing::MatchCount;
using testing::RawPeer;
using testing::StartServer;
using testing::TestDds;
using testing::WriteServerConfig;

// ---------------------------------------------------------------- helpers --

std::unique_ptr<client::Client> NewClient(const TestDds& t, const std::string& id = "") {
  std::unique_ptr<client::Client> c;
  Status st = client::Client::Create(ClientOpts(t, id), &c);
  EXPECT_TRUE(st.ok()) << st.ToString();
  return c;
}

std::vector<Action> Forward(int n) { return std::vector<Action>(size_t(n), Action{0.3, 0.05}); }

// Latest status of `id` as seen by `c`, after `pred` holds (or timeout).
template <class Pred>
bool StatusWhere(client::Client& c, const std::string& id, double timeout_s, Pred pred,
                 msg::ServerStatus* out) {
  client::ServerInfo si;
  const bool ok = Eventually(timeout_s, [&] { return c.Server(id, &si) && pred(si.status); });
  *out = si.status;
  return ok;
}

// A Control-named type that writes a payload whose `evaluation` boolean is
// 7: Fast CDR throws on it. Same type name and key kind, so it matches.
class BadControlType : public fdds::TopicDataType {
 public:
  BadControlType() {
    setName("navsafe::msg::Control");
    m_typeSize = 512;
    m_isGetKeyDefined = true;
  }
  bool serialize(void*, eprosima::fastrtps::rtps::SerializedPayload_t* payload) override {
    eprosima::fastcdr::FastBuffer fb(reinterpret_cast<char*>(payload->data), payload->max_size);
    eprosima::fastcdr::Cdr ser(fb, eprosima::fastcdr::Cdr::DEFAULT_ENDIAN,
                               eprosima::fastcdr::Cdr::DDS_CDR);
    payload->encapsulation =
        ser.endianness() == eprosima::fastcdr::Cdr::BIG_ENDIANNESS ? CDR_BE : CDR_LE;
    ser.serialize_encapsulation();
    ser << std::string(server_id) << std::string("bad-client") << uint64_t(1) << uint32_t(0);
    ser << uint32_t(0);                     // env_ids: empty
    ser << uint32_t(0) << uint64_t(0);      // reset_source, seed
    ser << std::string("") << int32_t(-1);  // scenario, num_humans
    ser << uint8_t(7);                      // evaluation: not a boolean
    ser << uint8_t(0) << uint8_t(0) << int32_t(0);
    payload->length = uint32_t(ser.getSerializedDataLength());
    return true;
  }
  bool deserialize(eprosima::fastrtps::rtps::SerializedPayload_t*, void*) override { return false; }
  std::function<uint32_t()> getSerializedSizeProvider(void*) override {
    return [] { return 512u; };
  }
  void* createData() override { return new int(0); }
  void deleteData(void* d) override { delete static_cast<int*>(d); }
  bool getKey(void*, eprosima::fastrtps::rtps::InstanceHandle_t* h, bool) override {
    msg::Control c;
    c.server_id(server_id);
    msg::ControlPubSubType t;
    return t.getKey(&c, h, false);
  }
  std::string server_id;
};

// ------------------------------------------------------------------ tests --

TEST(RobustnessTest, ForeignDuplicatedLateAndMalformedSamplesAreDroppedAndCounted) {
  auto t = MakeTestDds("samples");
  server::ChildProcess srv;
  ASSERT_TRUE(StartServer(t, WriteServerConfig(t, "s", "num_envs: 2"), "server", &srv).ok());
  auto c = NewClient(t);
  const std::string id = testing::OnlyServerId(*c);
  ASSERT_FALSE(id.empty()) << srv.ReadLog();
  client::ServerInfo si;
  ASSERT_TRUE(c->Server(id, &si));
  RawPeer raw;
  ASSERT_TRUE(raw.Init(t, si.status).ok());

  // The raw peer owns env 1 through a RESET and answers by hand.
  msg::Control reset;
  reset.command(msg::CONTROL_RESET);
  reset.env_ids({1});
  msg::ControlReply rep;
  ASSERT_TRUE(raw.Control(reset, &rep).ok());
  ASSERT_TRUE(rep.ok()) << rep.error();
  msg::Observation o;
  ASSERT_TRUE(raw.WaitObs(1, ~0ull, 0, &o));
  const uint64_t ep = o.header().episode_id();
  raw.Act(1, ep, 0, 0.3, 0.0);
  ASSERT_TRUE(raw.WaitObs(1, ep, 1, &o));
  EXPECT_EQ(o.header().action_source(), msg::ACTION_CLIENT);
  raw.Act(1, ep, 0, 0.3, 0.0);  // duplicate of the answered step 0
  raw.Act(1, ep, 1, 0.3, 0.0);  // accepted
  ASSERT_TRUE(raw.WaitObs(1, ep, 2, &o));
  raw.Act(1, ep, 0, 0.3, 0.0);           // late: two steps old
  raw.Act(1, ep, 99, 0.3, 0.0);          // malformed: future step
  raw.Act(40, ep, 0, 0.3, 0.0);          // malformed: no such env
  raw.Act(1, ep, 2, 0.3, 0.0, "other");  // foreign: another server's id
  // Another participant acting on the raw peer's env: foreign.
  {
    RawPeer intruder;
    ASSERT_TRUE(intruder.Init(t, si.status).ok());
    intruder.Act(1, ep, 2, 0.3, 0.0);
    // Delivered before the intruder's participant goes away.
    intruder.act_w->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(2, 0));
  }
  // NaN and out-of-range commands are the core's business: stop / clamp.
  raw.Act(1, ep, 2, std::nan(""), 0.0);
  ASSERT_TRUE(raw.WaitObs(1, ep, 3, &o));
  EXPECT_TRUE(o.header().action_rejected());
  EXPECT_EQ(o.header().applied_v_mps(), 0.0);
  raw.Act(1, ep, 3, 50.0, 0.0);
  ASSERT_TRUE(raw.WaitObs(1, ep, 4, &o));
  EXPECT_TRUE(o.header().action_clamped());
  EXPECT_DOUBLE_EQ(o.header().applied_v_mps(), 0.6);

  // Malformed controls: an env id out of range (refused with a reason) and
  // a payload that does not deserialise (rejected, counted, no crash).
  msg::Control bad;
  bad.command(msg::CONTROL_PAUSE);
  bad.env_ids({70});
  ASSERT_TRUE(raw.Control(bad, &rep).ok());
  EXPECT_FALSE(rep.ok());
  EXPECT_NE(std::string(rep.error().c_str()).find("70"), std::string::npos) << rep.error();
  {
    auto* type = new BadControlType();
    type->server_id = id;
    fdds::TypeSupport ts(type);
    // A separate participant: one process cannot register two types of one name.
    dds::DdsOptions o2;
    o2.domain_id = t.domain;
    o2.partition = t.partition;
    o2.transport = dds::Transport::kLoopback;
    fdds::DomainParticipant* p = nullptr;
    ASSERT_TRUE(dds::CreateParticipant(o2, nullptr, fdds::StatusMask::none(), &p).ok());
    ASSERT_EQ(ts.register_type(p), ReturnCode_t::RETCODE_OK);
    fdds::Topic* topic =
        p->create_topic(dds::kTopicControl, ts.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
    fdds::Publisher* pub = nullptr;
    ASSERT_TRUE(dds::CreatePublisher(p, si.status.data_partition().c_str(), &pub).ok());
    MatchCount mc;
    fdds::DataWriter* w = nullptr;
    ASSERT_TRUE(dds::CreateWriter(pub, topic, dds::kQosControlWriter, &mc,
                                  fdds::StatusMask::publication_matched(), &w)
                    .ok());
    ASSERT_TRUE(Eventually(10.0, [&] { return mc.Of(raw.prefix) > 0; }));
    int dummy = 0;
    for (int k = 0; k < 3; ++k) w->write(&dummy);
    w->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(2, 0));
    dds::DeleteParticipant(p);
  }
  // Still serving: a valid control and a step afterwards.
  msg::Control stage;
  stage.command(msg::CONTROL_SET_STAGE);
  stage.stage(1);
  ASSERT_TRUE(raw.Control(stage, &rep).ok());
  EXPECT_TRUE(rep.ok()) << rep.error();
  raw.Act(1, ep, 4, 0.2, 0.0);
  ASSERT_TRUE(raw.WaitObs(1, ep, 5, &o));

  msg::ServerStatus s;
  ASSERT_TRUE(StatusWhere(
      *c, id, 5.0,
      [](const msg::ServerStatus& x) {
        return x.counters().samples_malformed() >= 1 && x.counters().actions_foreign() >= 2;
      },
      &s))
      << srv.ReadLog();
  const msg::ServerCounters& k = s.counters();
  EXPECT_EQ(k.actions_duplicate(), 1u);
  EXPECT_EQ(k.actions_late(), 1u);
  EXPECT_EQ(k.actions_malformed(), 2u);
  EXPECT_EQ(k.actions_foreign(), 2u);
  EXPECT_EQ(k.actions_nonfinite(), 1u);
  EXPECT_EQ(k.actions_clamped(), 1u);
  EXPECT_GE(k.controls_rejected(), 1u);
  EXPECT_GE(k.samples_malformed(), 1u);
  EXPECT_TRUE(srv.running());
  EXPECT_EQ(srv.Stop(5.0), 0) << srv.ReadLog();
}

// Lockstep timeouts: HOLD repeats the last applied command, ABORT ends the
// episode (and auto-reset starts the next); both are counted and visible in
// the header (action_source), so a learner can drop those transitions.
TEST(RobustnessTest, LockstepTimeoutPoliciesApplyAndAreCounted) {
  auto t = MakeTestDds("timeouts");
  server::ChildProcess hold_srv, abort_srv;
  ASSERT_TRUE(StartServer(t,
                          WriteServerConfig(t, "hold",
                                            "num_envs: 1\naction_timeout_s: 0.3\n"
                                            "timeout_policy: TIMEOUT_HOLD\nserver_id: \"hold-" +
                                                std::to_string(getpid()) + "\"\nid_check_s: 0"),
                          "hold", &hold_srv)
                  .ok());
  ASSERT_TRUE(StartServer(t,
                          WriteServerConfig(t, "abort",
                                            "num_envs: 1\naction_timeout_s: 0.3\n"
                                            "timeout_policy: TIMEOUT_ABORT\nserver_id: \"abort-" +
                                                std::to_string(getpid()) + "\"\nid_check_s: 0"),
                          "abort", &abort_srv)
                  .ok());
  auto c = NewClient(t);
  const std::string hold = "hold-" + std::to_string(getpid());
  const std::string abort = "abort-" + std::to_string(getpid());
  ASSERT_TRUE(c->WaitForServer(hold, 20.0).ok());
  ASSERT_TRUE(c->WaitForServer(abort, 20.0).ok());
  client::AttachOptions ao;
  ao.batched = false;
  ASSERT_TRUE(c->Attach({{hold, 0}, {abort, 0}}, ao).ok());
  const std::vector<Action> a(2, Action{0.4, 0.1});
  ASSERT_TRUE(c->Step(a.data(), 5.0).ok());
  const uint64_t abort_ep = c->result(1).header.episode_id();
  // Now the client falls silent.
  uint64_t seq = 0;
  msg::StepHeader h;
  ASSERT_TRUE(c->WaitObservation(0, 1.0, &seq, &h, nullptr).ok());  // the current one
  ASSERT_TRUE(c->WaitObservation(0, 5.0, &seq, &h, nullptr).ok());  // after the timeout
  EXPECT_EQ(h.action_source(), msg::ACTION_HOLD);
  // Step 2 at the first timeout; a loaded machine that delays this thread
  // past 0.3 s more lets further holds happen before the wait returns.
  EXPECT_GE(h.step(), 2u);
  EXPECT_DOUBLE_EQ(h.applied_v_mps(), 0.4);  // the previous command, again
  EXPECT_DOUBLE_EQ(h.applied_w_radps(), 0.1);
  uint64_t seq1 = 0;
  msg::StepHeader h1;
  ASSERT_TRUE(c->WaitObservation(1, 1.0, &seq1, &h1, nullptr).ok());
  ASSERT_TRUE(Eventually(5.0, [&] {
    c->WaitObservation(1, 0.5, &seq1, &h1, nullptr);
    return h1.episode_id() > abort_ep;
  }));
  EXPECT_EQ(h1.step(), 0u);  // the next episode's first observation
  msg::ServerStatus s;
  ASSERT_TRUE(StatusWhere(
      *c, hold, 5.0, [](const msg::ServerStatus& x) { return x.counters().action_timeouts() >= 1; },
      &s));
  ASSERT_TRUE(StatusWhere(
      *c, abort, 5.0,
      [](const msg::ServerStatus& x) {
        return x.counters().action_timeouts() >= 1 && x.counters().episodes() >= 1;
      },
      &s));
  EXPECT_EQ(hold_srv.Stop(5.0), 0);
  EXPECT_EQ(abort_srv.Stop(5.0), 0);
}

// A client process killed mid-episode: its env pauses after the lease
// (3 s), the server keeps serving another client, and the paused episode
// can be resumed by a new owner.
TEST(RobustnessTest, ClientKilledMidEpisodePausesItsEnvOnly) {
  auto t = MakeTestDds("killclient");
  server::ChildProcess srv;
  ASSERT_TRUE(StartServer(t, WriteServerConfig(t, "s", "num_envs: 2"), "server", &srv).ok());
  auto c = NewClient(t, "survivor");
  const std::string id = testing::OnlyServerId(*c);
  ASSERT_FALSE(id.empty());
  client::AttachOptions ao;
  ASSERT_TRUE(c->Attach({{id, 1}}, ao).ok());
  server::ChildProcess planner;
  ASSERT_TRUE(planner
                  .Start({NAVSAFE_PLANNER_EXE, "--env", "0", "--episodes", "0", "--domain",
                          std::to_string(t.domain), "--partition", t.partition, "--transport",
                          "loopback", "--client-id", "victim"},
                         {}, t.dir + "/planner.log")
                  .ok());
  msg::ServerStatus s;
  ASSERT_TRUE(StatusWhere(
      *c, id, 15.0,
      [](const msg::ServerStatus& x) {
        return x.envs().size() == 2 && x.envs()[0].owner() == "victim" && x.envs()[0].step() > 20;
      },
      &s))
      << planner.ReadLog();
  planner.Signal(SIGKILL);
  ASSERT_TRUE(planner.Wait(5.0));
  // The survivor keeps stepping while the server notices the loss.
  const auto a = Forward(1);
  int steps = 0;
  const bool paused = Eventually(12.0, [&] {
    EXPECT_TRUE(c->Step(a.data(), 5.0).ok());
    ++steps;
    client::ServerInfo si;
    return c->Server(id, &si) && si.status.envs()[0].phase() == msg::PHASE_PAUSED &&
           si.status.counters().clients_lost() == 1;
  });
  ASSERT_TRUE(paused) << srv.ReadLog();
  EXPECT_GT(steps, 10);
  ASSERT_TRUE(StatusWhere(
      *c, id, 2.0, [](const msg::ServerStatus&) { return true; }, &s));
  EXPECT_EQ(std::string(s.envs()[0].owner().c_str()), "");
  const uint64_t paused_ep = s.envs()[0].episode_id();
  const uint32_t paused_step = s.envs()[0].step();
  // A new owner resumes the frozen episode where it stopped.
  auto c2 = NewClient(t, "heir");
  client::AttachOptions follow;
  follow.reset = false;
  follow.batched = false;
  ASSERT_TRUE(c2->Attach({{id, 0}}, follow).ok());
  Status st = c2->Resume({0}, 10.0);
  ASSERT_TRUE(st.ok()) << st.ToString();
  EXPECT_EQ(c2->result(0).header.episode_id(), paused_ep);
  EXPECT_EQ(c2->result(0).header.step(), paused_step);
  ASSERT_TRUE(c2->Step(a.data(), 5.0).ok());
  EXPECT_EQ(c2->result(0).header.step(), paused_step + 1);
  EXPECT_EQ(srv.Stop(5.0), 0);
}

TEST(RobustnessTest, KeepOwnerResetSchedulesEpisodesWithoutTakingTheEnv) {
  auto t = MakeTestDds("keepowner");
  server::ChildProcess srv;
  ASSERT_TRUE(
      StartServer(t, WriteServerConfig(t, "s", "num_envs: 1\nauto_reset: false"), "server", &srv)
          .ok());
  auto sched = NewClient(t, "scheduler");
  const std::string id = testing::OnlyServerId(*sched);
  ASSERT_FALSE(id.empty());
  auto reset = [&](bool takeover, msg::ControlReply* reply) {
    msg::Control c;
    c.command(msg::CONTROL_RESET);
    c.env_ids().push_back(0);
    c.reset_source(msg::RESET_BENCHMARK);
    c.seed(EpisodeSeed(SeedStream::kEvaluation, 1, 0));
    c.num_humans(-1);
    c.evaluation(true);
    c.keep_owner(true);
    c.takeover(takeover);
    return sched->SendControl(id, c, 10.0, reply);
  };
  // 1. An idle env without an owner: the episode starts, nobody owns it.
  msg::ControlReply reply;
  Status st = reset(false, &reply);
  ASSERT_TRUE(st.ok()) << st.ToString();
  msg::ServerStatus s;
  ASSERT_TRUE(StatusWhere(
      *sched, id, 5.0,
      [](const msg::ServerStatus& x) {
        return x.envs().size() == 1 && x.envs()[0].phase() == msg::PHASE_RUNNING;
      },
      &s));
  EXPECT_EQ(std::string(s.envs()[0].owner().c_str()), "");
  // 2. A driver takes the env with its own reset.
  auto driver = NewClient(t, "driver");
  ASSERT_TRUE(driver->WaitForServers(1, 20.0).ok());
  client::AttachOptions ao;
  ASSERT_TRUE(driver->Attach({{id, 0}}, ao).ok());
  const auto a = Forward(1);
  ASSERT_TRUE(driver->Step(a.data(), 5.0).ok());
  const uint64_t driven_ep = driver->result(0).header.episode_id();
  // 3. Its running episode is not the scheduler's to cut short ...
  st = reset(false, &reply);
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.message().find("keep_owner"), std::string::npos) << st.ToString();
  ASSERT_TRUE(driver->Step(a.data(), 5.0).ok());
  EXPECT_EQ(driver->result(0).header.episode_id(), driven_ep);
  // 4. ... unless it insists; even then the driver keeps the env and drives
  // the new episode.
  st = reset(true, &reply);
  ASSERT_TRUE(st.ok()) << st.ToString();
  ASSERT_TRUE(StatusWhere(
      *sched, id, 5.0,
      [&](const msg::ServerStatus& x) {
        return x.envs().size() == 1 && x.envs()[0].episode_id() > driven_ep;
      },
      &s));
  EXPECT_EQ(std::string(s.envs()[0].owner().c_str()), "driver") << srv.ReadLog();
  // The driver follows it through the single-slot API (as navsafe-agent run
  // does): the new episode's first observation reaches it, and its action
  // is applied.
  uint64_t seq = 0;
  msg::StepHeader h;
  std::vector<float> row;
  const bool got_new = Eventually(10.0, [&] {
    return driver->WaitObservation(0, 0.5, &seq, &h, &row).ok() && h.episode_id() > driven_ep;
  });
  ASSERT_TRUE(got_new) << srv.ReadLog();
  EXPECT_EQ(h.step(), 0u);
  ASSERT_TRUE(driver->SendAction(0, Action{0.5, 0.0}).ok());
  ASSERT_TRUE(driver->WaitObservation(0, 5.0, &seq, &h, &row).ok());
  EXPECT_EQ(h.step(), 1u);
  EXPECT_EQ(h.action_source(), msg::ACTION_CLIENT);
  ASSERT_TRUE(StatusWhere(
      *sched, id, 5.0,
      [](const msg::ServerStatus& x) { return x.envs().size() == 1 && x.envs()[0].step() >= 1; },
      &s));
  EXPECT_EQ(s.counters().actions_foreign(), 0u);
  EXPECT_EQ(srv.Stop(5.0), 0);
}

TEST(RobustnessTest, ClientLostWithResetPolicyEndsItsEpisode) {
  auto t = MakeTestDds("lostreset");
  server::ChildProcess srv;
  ASSERT_TRUE(
      StartServer(t,
                  WriteServerConfig(t, "s", "num_envs: 1\nclient_lost_policy: CLIENT_LOST_RESET"),
                  "server", &srv)
          .ok());
  auto observer = NewClient(t, "observer");
  const std::string id = testing::OnlyServerId(*observer);
  ASSERT_FALSE(id.empty());
  {
    // A client in this process; deleting it removes its participant at once.
    auto c = NewClient(t, "short-lived");
    ASSERT_TRUE(c->Attach({{id, 0}}, client::AttachOptions()).ok());
    const auto a = Forward(1);
    for (int i = 0; i < 5; ++i) ASSERT_TRUE(c->Step(a.data(), 5.0).ok());
  }
  msg::ServerStatus s;
  ASSERT_TRUE(StatusWhere(
      *observer, id, 10.0,
      [](const msg::ServerStatus& x) {
        return x.envs().size() == 1 && x.envs()[0].phase() == msg::PHASE_IDLE &&
               x.counters().clients_lost() == 1;
      },
      &s))
      << srv.ReadLog();
  EXPECT_EQ(s.counters().episodes(), 1u);  // the interrupted one, as aborted
  EXPECT_EQ(srv.Stop(5.0), 0);
}

// A server killed and restarted with the same explicit id is rediscovered;
// the client re-attaches its slots and carries on.
TEST(RobustnessTest, ServerKilledAndRestartedIsRediscovered) {
  auto t = MakeTestDds("restart");
  const std::string sid = "restart-" + std::to_string(getpid());
  const std::string cfg =
      WriteServerConfig(t, "s", "num_envs: 2\nid_check_s: 0.5\nserver_id: \"" + sid + "\"");
  server::ChildProcess srv;
  ASSERT_TRUE(StartServer(t, cfg, "server1", &srv).ok());
  auto c = NewClient(t);
  ASSERT_TRUE(c->WaitForServer(sid, 20.0).ok());
  client::ServerInfo first;
  ASSERT_TRUE(c->Server(sid, &first));
  ASSERT_TRUE(c->Attach({{sid, 0}, {sid, 1}}, client::AttachOptions()).ok());
  const auto a = Forward(2);
  for (int i = 0; i < 20; ++i) ASSERT_TRUE(c->Step(a.data(), 5.0).ok());
  srv.Kill();
  // The next step fails once the server is gone (participant lease 3 s).
  Status st = c->Step(a.data(), 10.0);
  EXPECT_FALSE(st.ok());
  EXPECT_EQ(st.code(), Status::kUnavailable);
  server::ChildProcess srv2;
  ASSERT_TRUE(StartServer(t, cfg, "server2", &srv2, {"--log-level", "debug"}).ok());
  st = c->Recover(20.0);
  ASSERT_TRUE(st.ok()) << st.ToString() << "\n" << srv2.ReadLog();
  client::ServerInfo second;
  ASSERT_TRUE(c->Server(sid, &second));
  EXPECT_NE(second.instance, first.instance);
  EXPECT_GE(second.restarts, 1);
  for (int i = 0; i < 2; ++i) {
    EXPECT_TRUE(c->result(i).episode_ended);
    EXPECT_EQ(c->result(i).final_header.outcome(), msg::OUTCOME_ABORTED);
    EXPECT_EQ(c->result(i).header.step(), 0u);
  }
  int ended = 0;
  for (int i = 0; i < 20; ++i) {
    ASSERT_TRUE(c->Step(a.data(), 5.0).ok());
    ended += c->result(0).episode_ended ? 1 : 0;
  }
  if (ended == 0) {
    EXPECT_EQ(c->result(0).header.step(), 20u);
  }
  EXPECT_EQ(srv2.Stop(5.0), 0);
}

// Two servers in one domain and partition: told apart by id, each gets
// only its own actions; a server in another domain stays invisible.
TEST(RobustnessTest, TwoServersShareADomainAndOtherDomainsStayApart) {
  auto t = MakeTestDds("two");
  const std::string cfg = WriteServerConfig(t, "s", "num_envs: 3");
  server::ChildProcess a_srv, b_srv, other;
  ASSERT_TRUE(StartServer(t, cfg, "a", &a_srv).ok());
  ASSERT_TRUE(StartServer(t, cfg, "b", &b_srv).ok());
  TestDds elsewhere = t;
  elsewhere.domain = t.domain % 200 + 1;
  elsewhere.partition = t.partition + "-elsewhere";
  ASSERT_TRUE(
      StartServer(elsewhere, WriteServerConfig(elsewhere, "o", "num_envs: 1"), "other", &other)
          .ok());
  auto c = NewClient(t);
  ASSERT_TRUE(c->WaitForServers(2, 20.0).ok());
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));  // give "other" a chance
  const auto servers = c->Servers();
  ASSERT_EQ(servers.size(), 2u);  // not the one elsewhere
  ASSERT_NE(servers[0].server_id, servers[1].server_id);
  std::vector<client::EnvRef> envs;
  for (const auto& s : servers)
    for (int i = 0; i < 3; ++i) envs.push_back({s.server_id, i});
  ASSERT_TRUE(c->Attach(envs, client::AttachOptions()).ok());
  const auto a = Forward(6);
  for (int i = 0; i < 50; ++i) ASSERT_TRUE(c->Step(a.data(), 5.0).ok());
  for (const auto& s : servers) {
    msg::ServerStatus st;
    ASSERT_TRUE(StatusWhere(
        *c, s.server_id, 5.0,
        [](const msg::ServerStatus& x) { return x.counters().actions_applied() == 150u; }, &st))
        << st.counters().actions_applied();
    EXPECT_EQ(st.counters().actions_foreign(), 0u);
    EXPECT_EQ(st.counters().actions_received(), 150u);
  }
  EXPECT_EQ(a_srv.Stop(5.0), 0);
  EXPECT_EQ(b_srv.Stop(5.0), 0);
  EXPECT_EQ(other.Stop(5.0), 0);
}

TEST(RobustnessTest, ExplicitIdAlreadyInUseIsRefused) {
  auto t = MakeTestDds("dupid");
  const std::string sid = "dup-" + std::to_string(getpid());
  const std::string cfg = WriteServerConfig(t, "s", "num_envs: 1\nserver_id: \"" + sid + "\"");
  server::ChildProcess first, second;
  ASSERT_TRUE(StartServer(t, cfg, "first", &first).ok());
  auto c = NewClient(t);
  ASSERT_TRUE(c->WaitForServer(sid, 20.0).ok());
  ASSERT_TRUE(StartServer(t, cfg, "second", &second).ok());
  int code = -1;
  ASSERT_TRUE(second.Wait(15.0, &code)) << "the duplicate kept running";
  EXPECT_EQ(code, 2);
  EXPECT_NE(second.ReadLog().find("already in use"), std::string::npos) << second.ReadLog();
  // The first one is untouched.
  ASSERT_TRUE(c->Attach({{sid, 0}}, client::AttachOptions()).ok());
  const auto a = Forward(1);
  ASSERT_TRUE(c->Step(a.data(), 5.0).ok());
  EXPECT_EQ(first.Stop(5.0), 0);
}

// SIGTERM: running episodes end with OUTCOME_ABORTED, their final
// observation and end event reach the client, the exit is clean.
TEST(RobustnessTest, SigtermEndsEpisodesAsAbortedAndExitsCleanly) {
  auto t = MakeTestDds("sigterm");
  server::ChildProcess srv;
  ASSERT_TRUE(StartServer(t, WriteServerConfig(t, "s", "num_envs: 2"), "server", &srv).ok());
  client::ClientOptions o = ClientOpts(t);
  o.subscribe_events = true;
  std::unique_ptr<client::Client> c;
  ASSERT_TRUE(client::Client::Create(o, &c).ok());
  std::mutex mu;
  int aborted_events = 0;
  c->SetEpisodeCallback([&](const msg::EpisodeEvent& e) {
    std::lock_guard<std::mutex> l(mu);
    if (e.kind() == msg::EPISODE_END && e.outcome() == msg::OUTCOME_ABORTED) ++aborted_events;
  });
  const std::string id = testing::OnlyServerId(*c);
  client::AttachOptions ao;
  ao.batched = false;
  ASSERT_TRUE(c->Attach({{id, 0}, {id, 1}}, ao).ok());
  const auto a = Forward(2);
  for (int i = 0; i < 5; ++i) ASSERT_TRUE(c->Step(a.data(), 5.0).ok());
  uint64_t seq = 0;
  msg::StepHeader h;
  ASSERT_TRUE(c->WaitObservation(0, 1.0, &seq, &h, nullptr).ok());
  srv.Signal(SIGTERM);
  int code = -1;
  ASSERT_TRUE(srv.Wait(10.0, &code));
  EXPECT_EQ(code, 0) << srv.ReadLog();
  ASSERT_TRUE(c->WaitObservation(0, 5.0, &seq, &h, nullptr).ok());
  EXPECT_TRUE(h.done());
  EXPECT_EQ(h.outcome(), msg::OUTCOME_ABORTED);
  EXPECT_EQ(h.step(), 5u);
  EXPECT_TRUE(Eventually(5.0, [&] {
    std::lock_guard<std::mutex> l(mu);
    return aborted_events == 2;
  }));
}

}  // namespace
}  // namespace navsafe

namespace navsafe {
namespace {

// The shared-memory lockstep channel under bad conditions: its client
// killed mid-episode (the grant ends with it; the next client gets a fresh
// one), and messages in its action ring that are not the grant's (a stale
// epoch, a malformed one): dropped and counted, the lockstep goes on.
TEST(RobustnessTest, SharedMemoryChannelSurvivesAKilledClientAndForeignMessages) {
  auto t = MakeTestDds("shmkill");
  server::ChildProcess srv;
  ASSERT_TRUE(StartServer(t, WriteServerConfig(t, "s", "num_envs: 2"), "server", &srv).ok());
  // The victim: a separate process driving both envs through the channel.
  // Forked before this process has any DDS participant.
  const pid_t victim = fork();
  ASSERT_GE(victim, 0);
  if (victim == 0) {
    std::unique_ptr<client::Client> vc;
    if (!client::Client::Create(ClientOpts(t, "victim"), &vc).ok()) _exit(3);
    const std::string vid = testing::OnlyServerId(*vc);
    if (vid.empty() || !vc->Attach({{vid, 0}, {vid, 1}}, client::AttachOptions()).ok()) _exit(4);
    const auto a = Forward(2);
    for (;;) {
      if (!vc->Step(a.data(), 10.0).ok()) _exit(5);
    }
  }
  auto c = NewClient(t, "heir");
  const std::string id = testing::OnlyServerId(*c);
  ASSERT_FALSE(id.empty());
  msg::ServerStatus s;
  const bool driven = StatusWhere(
      *c, id, 20.0,
      [](const msg::ServerStatus& x) {
        return x.envs().size() == 2 && x.envs()[0].owner() == "victim" && x.envs()[0].shm() &&
               x.envs()[1].shm() && x.envs()[0].step() > 20;
      },
      &s);
  kill(victim, SIGKILL);
  int wstatus = 0;
  ASSERT_EQ(waitpid(victim, &wstatus, 0), victim);
  ASSERT_TRUE(driven) << "victim exit " << wstatus << "\n" << srv.ReadLog();
  EXPECT_EQ(s.counters().shm_grants(), 1u);
  const std::string offer = s.shm_segment().c_str();
  ASSERT_FALSE(offer.empty());
  // The loss ends its grant; the envs pause.
  ASSERT_TRUE(StatusWhere(
      *c, id, 15.0,
      [](const msg::ServerStatus& x) {
        return x.counters().clients_lost() == 1 && !x.envs()[0].shm() && !x.envs()[1].shm();
      },
      &s))
      << srv.ReadLog();
  // The heir takes the envs with a reset and gets a grant of its own.
  ASSERT_TRUE(c->Attach({{id, 0}, {id, 1}}, client::AttachOptions()).ok());
  const auto a = Forward(2);
  for (int i = 0; i < 30; ++i) ASSERT_TRUE(c->Step(a.data(), 5.0).ok()) << "step " << i;
  ASSERT_TRUE(StatusWhere(
      *c, id, 5.0,
      [](const msg::ServerStatus& x) {
        return x.counters().shm_grants() == 2 && x.envs()[0].shm() && x.envs()[0].owner() == "heir";
      },
      &s))
      << srv.ReadLog();
  const uint64_t applied = s.counters().actions_applied();

  // A stranger maps the heir's data segment and writes into its action
  // ring: an entry of the victim's old grant (epoch 1), then garbage.
  std::unique_ptr<shm::Segment> seg;
  Status st = shm::Segment::Open(offer + "-2", s.instance(), &seg);
  ASSERT_TRUE(st.ok()) << st.ToString();
  EXPECT_EQ(seg->epoch(), 2u);
  shm::ActEntry stale{0, c->result(0).header.step(), c->result(0).header.episode_id(), 9.0, 9.0};
  ASSERT_EQ(shm::WriteActions(seg.get(), 1, 77, &stale, 1), 1);
  uint8_t* p = seg->BeginWrite(shm::Dir::kUp);
  ASSERT_NE(p, nullptr);
  std::memset(p, 0xff, 4);
  seg->CommitWrite(shm::Dir::kUp, 4);
  // The heir's lockstep is unaffected: every step applies its own command.
  // A step that ended an episode returns the next one's first observation
  // (no action applied yet); the step's own row is its final header.
  for (int i = 0; i < 20; ++i) {
    ASSERT_TRUE(c->Step(a.data(), 5.0).ok()) << "step " << i;
    const client::SlotResult& r = c->result(0);
    const msg::StepHeader& h = r.episode_ended ? r.final_header : r.header;
    ASSERT_EQ(h.action_source(), msg::ACTION_CLIENT) << "step " << i;
    ASSERT_NEAR(h.applied_v_mps(), 0.3, 1e-9) << "step " << i;
  }
  ASSERT_TRUE(StatusWhere(
      *c, id, 5.0,
      [&](const msg::ServerStatus& x) {
        return x.counters().shm_rejected() >= 2 && x.counters().actions_applied() >= applied + 40;
      },
      &s))
      << s.counters().shm_rejected();
  EXPECT_EQ(s.counters().shm_rejected(), 2u);
  EXPECT_EQ(srv.Stop(5.0), 0);
}

}  // namespace
}  // namespace navsafe
