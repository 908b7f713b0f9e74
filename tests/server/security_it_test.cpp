// DDS Security with real participants: a navsafe-server process secured
// with a directory made by `navsafe security init` in the test, and
// participants in this process. An unauthenticated participant discovers
// no endpoint, reads no scan and moves no robot; an authenticated
// evaluator can create no action or control writer (access control denies
// it); a planner may not take over or set the curriculum (the server's
// check on the authenticated role); each identity's GUID prefix names its
// role. Loopback, the test's own domain and partition, bounded waits.
#include <gtest/gtest.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include <fastdds/dds/domain/DomainParticipantListener.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>

#include "navsafe/idl/dds_setup.h"
#include "navsafe/idl/security.h"
#include "navsafe/msg/protocolPubSubTypes.h"
#include "test_support.h"

namespace navsafe {
namespace testing {
namespace {

namespace fdds = eprosima::fastdds::dds;

// `navsafe security init DIR` (the launcher, as a user runs it).
std::string InitSecurity(const TestDds& t) {
  const std::string dir = t.dir + "/security";
  server::ChildProcess p;
  EXPECT_TRUE(
      p.Start({NAVSAFE_LAUNCHER_EXE, "security", "init", dir}, {}, t.dir + "/init.log").ok());
  int code = -1;
  if (!p.Wait(60.0, &code)) p.Kill();
  EXPECT_EQ(code, 0) << p.ReadLog();
  return dir;
}

Status StartSecureServer(const TestDds& t, const std::string& sec, server::ChildProcess* srv) {
  const std::string cfg =
      WriteServerConfig(t, "secure", "num_envs: 2\nmode: MODE_LOCKSTEP\nauto_reset: false\n");
  return StartServer(t, cfg, "server", srv, {}, {{"NAVSAFE_SECURITY", sec}});
}

client::ClientOptions SecureOpts(const TestDds& t, const std::string& sec, dds::Role role,
                                 const std::string& id) {
  client::ClientOptions o = ClientOpts(t, id);
  o.dds.security_dir = sec;
  o.dds.security_role = role;
  return o;
}

// Counts what a participant learns of the others.
class Seen : public fdds::DomainParticipantListener {
 public:
  // Fast DDS reports the participant's own endpoints too: only others count.
  void on_publisher_discovery(fdds::DomainParticipant* p,
                              eprosima::fastrtps::rtps::WriterDiscoveryInfo&& info) override {
    if (info.info.guid().guidPrefix != p->guid().guidPrefix) ++endpoints;
  }
  void on_subscriber_discovery(fdds::DomainParticipant* p,
                               eprosima::fastrtps::rtps::ReaderDiscoveryInfo&& info) override {
    if (info.info.guid().guidPrefix != p->guid().guidPrefix) ++endpoints;
  }
  void on_publication_matched(fdds::DataWriter*, const fdds::PublicationMatchedStatus& s) override {
    matched += s.current_count_change > 0 ? 1 : 0;
  }
  void on_subscription_matched(fdds::DataReader*,
                               const fdds::SubscriptionMatchedStatus& s) override {
    matched += s.current_count_change > 0 ? 1 : 0;
  }
  void on_data_available(fdds::DataReader* r) override {
    fdds::SampleInfo info;
    msg::ServerStatus st;
    msg::Observation obs;
    // Either type: count what arrives, whatever it is.
    if (r->get_topicdescription()->get_name() == dds::kTopicServerStatus) {
      while (r->take_next_sample(&st, &info) == ReturnCode_t::RETCODE_OK) ++samples;
    } else {
      while (r->take_next_sample(&obs, &info) == ReturnCode_t::RETCODE_OK) ++samples;
    }
  }
  using ReturnCode_t = eprosima::fastrtps::types::ReturnCode_t;
  std::atomic<int> endpoints{0}, matched{0}, samples{0};
};

TEST(SecurityIt, UnauthenticatedParticipantDiscoversNothingReadsNoScanMovesNoRobot) {
  auto t = MakeTestDds("secunauth");
  const std::string sec = InitSecurity(t);
  server::ChildProcess srv;
  ASSERT_TRUE(StartSecureServer(t, sec, &srv).ok());
  // An authenticated learner finds the server (the test can see a server
  // that is there).
  std::unique_ptr<client::Client> learner;
  ASSERT_TRUE(
      client::Client::Create(SecureOpts(t, sec, dds::Role::kLearner, "learner"), &learner).ok());
  const std::string id = OnlyServerId(*learner);
  ASSERT_FALSE(id.empty()) << srv.ReadLog();
  const std::string part = dds::DataPartition(t.partition, id);

  // The intruder: the same domain, no security.
  Seen seen;
  dds::DdsOptions o;
  o.domain_id = t.domain;
  o.partition = t.partition;
  o.transport = dds::Transport::kLoopback;
  o.clean_zombie_shm = false;
  fdds::DomainParticipant* p = nullptr;
  ASSERT_TRUE(dds::CreateParticipant(o, &seen, fdds::StatusMask::all(), &p).ok());
  fdds::Topic *t_status, *t_obs, *t_act, *t_ctrl;
  ASSERT_TRUE(
      dds::GetTopicOf<msg::ServerStatusPubSubType>(p, dds::kTopicServerStatus, &t_status).ok());
  ASSERT_TRUE(dds::GetTopicOf<msg::ObservationPubSubType>(p, dds::kTopicObservation, &t_obs).ok());
  ASSERT_TRUE(dds::GetTopicOf<msg::ActionPubSubType>(p, dds::kTopicAction, &t_act).ok());
  ASSERT_TRUE(dds::GetTopicOf<msg::ControlPubSubType>(p, dds::kTopicControl, &t_ctrl).ok());
  fdds::Subscriber *status_sub, *data_sub;
  fdds::Publisher* pub;
  ASSERT_TRUE(dds::CreateSubscriber(p, t.partition, &status_sub).ok());
  ASSERT_TRUE(dds::CreateSubscriber(p, part, &data_sub).ok());
  ASSERT_TRUE(dds::CreatePublisher(p, part, &pub).ok());
  const auto rm = fdds::StatusMask::subscription_matched() << fdds::StatusMask::data_available();
  const auto wm = fdds::StatusMask::publication_matched();
  fdds::DataReader *status_r, *obs_r;
  fdds::DataWriter *act_w, *ctrl_w;
  ASSERT_TRUE(
      dds::CreateReader(status_sub, t_status, dds::kQosStatusReader, &seen, rm, &status_r).ok());
  ASSERT_TRUE(
      dds::CreateReader(data_sub, t_obs, dds::kQosObservationReader, &seen, rm, &obs_r).ok());
  ASSERT_TRUE(dds::CreateWriter(pub, t_act, dds::kQosActionWriter, &seen, wm, &act_w).ok());
  ASSERT_TRUE(dds::CreateWriter(pub, t_ctrl, dds::kQosControlWriter, &seen, wm, &ctrl_w).ok());

  // 4 s of resets and actions for every env.
  msg::Control c;
  c.server_id(id);
  c.client_id("intruder");
  c.command(msg::CONTROL_RESET);
  c.takeover(true);
  msg::Action a;
  a.server_id(id);
  a.v_mps(0.5);
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(4);
  for (uint64_t req = 1; std::chrono::steady_clock::now() < end; ++req) {
    c.request_id(req);
    ctrl_w->write(&c);
    for (uint32_t e = 0; e < 2; ++e) {
      a.env_id(e);
      act_w->write(&a);
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  EXPECT_EQ(seen.endpoints.load(), 0) << "the intruder discovered a writer or reader";
  EXPECT_EQ(seen.matched.load(), 0) << "an intruder's endpoint matched";
  EXPECT_EQ(seen.samples.load(), 0) << "the intruder read a status or an observation";

  // The server saw nothing of it: a fresh status, read by the learner.
  client::ServerInfo si;
  ASSERT_TRUE(learner->Server(id, &si));
  const uint64_t seq = si.status.heartbeat_seq();
  ASSERT_TRUE(
      Eventually(5.0, [&] { return learner->Server(id, &si) && si.status.heartbeat_seq() > seq; }));
  EXPECT_EQ(si.status.counters().controls_received(), 0u);
  EXPECT_EQ(si.status.counters().actions_received(), 0u);
  EXPECT_EQ(si.status.counters().steps(), 0u);
  EXPECT_EQ(si.status.counters().episodes(), 0u);
  for (const auto& e : si.status.envs()) EXPECT_EQ(e.phase(), msg::PHASE_IDLE) << e.env_id();
  dds::DeleteParticipant(p);

  // The authenticated learner does move a robot (the counters above could
  // have changed).
  ASSERT_TRUE(learner->Attach({{id, 0}}, client::AttachOptions{}).ok());
  Action act;
  act.v_mps = 0.5;
  ASSERT_TRUE(learner->Step(&act, 10.0).ok());
  ASSERT_TRUE(Eventually(
      5.0, [&] { return learner->Server(id, &si) && si.status.counters().steps() > 0; }));
  learner.reset();
  EXPECT_EQ(srv.Stop(5.0), 0) << srv.ReadLog();
}

TEST(SecurityIt, AuthenticatedEvaluatorCannotWriteActionsOrControls) {
  auto t = MakeTestDds("seceval");
  const std::string sec = InitSecurity(t);
  server::ChildProcess srv;
  ASSERT_TRUE(StartSecureServer(t, sec, &srv).ok());
  auto make = [&](dds::Role role, fdds::DomainParticipant** p) {
    dds::DdsOptions o;
    o.domain_id = t.domain;
    o.partition = t.partition;
    o.transport = dds::Transport::kLoopback;
    o.clean_zombie_shm = false;
    o.security_dir = sec;
    o.security_role = role;
    const Status st = dds::CreateParticipant(o, nullptr, fdds::StatusMask::none(), p);
    ASSERT_TRUE(st.ok()) << st.ToString();
  };
  fdds::DomainParticipant *ev = nullptr, *pl = nullptr;
  make(dds::Role::kEvaluator, &ev);
  make(dds::Role::kPlanner, &pl);
  const std::string part = dds::DataPartition(t.partition, "any-server");
  dds::DataTopics te, tp;
  ASSERT_TRUE(dds::GetDataTopics(ev, &te).ok());
  ASSERT_TRUE(dds::GetDataTopics(pl, &tp).ok());
  fdds::Publisher *ev_pub, *pl_pub;
  fdds::Subscriber* ev_sub;
  ASSERT_TRUE(dds::CreatePublisher(ev, part, &ev_pub).ok());
  ASSERT_TRUE(dds::CreatePublisher(pl, part, &pl_pub).ok());
  ASSERT_TRUE(dds::CreateSubscriber(ev, part, &ev_sub).ok());
  const auto none = fdds::StatusMask::none();
  fdds::DataWriter* w = nullptr;
  // Access control (the signed permissions) refuses the evaluator's writers.
  EXPECT_FALSE(dds::CreateWriter(ev_pub, te.action, dds::kQosActionWriter, nullptr, none, &w).ok());
  EXPECT_EQ(w, nullptr);
  EXPECT_FALSE(
      dds::CreateWriter(ev_pub, te.action_batch, dds::kQosBatchWriter, nullptr, none, &w).ok());
  EXPECT_FALSE(
      dds::CreateWriter(ev_pub, te.control, dds::kQosControlWriter, nullptr, none, &w).ok());
  EXPECT_FALSE(
      dds::CreateWriter(ev_pub, te.observation, dds::kQosObservationWriter, nullptr, none, &w)
          .ok());
  // ... but not its readers, nor a planner's action and control writers.
  fdds::DataReader* r = nullptr;
  EXPECT_TRUE(
      dds::CreateReader(ev_sub, te.world_state, dds::kQosWorldStateReader, nullptr, none, &r).ok());
  EXPECT_TRUE(
      dds::CreateReader(ev_sub, te.observation, dds::kQosObservationReader, nullptr, none, &r)
          .ok());
  EXPECT_TRUE(dds::CreateWriter(pl_pub, tp.action, dds::kQosActionWriter, nullptr, none, &w).ok());
  EXPECT_TRUE(
      dds::CreateWriter(pl_pub, tp.control, dds::kQosControlWriter, nullptr, none, &w).ok());
  // A planner reads no control and writes no observation.
  EXPECT_FALSE(
      dds::CreateWriter(pl_pub, tp.observation, dds::kQosObservationWriter, nullptr, none, &w)
          .ok());
  dds::DeleteParticipant(ev);
  dds::DeleteParticipant(pl);
  // The evaluator's own navsafe::client-free path works: it finds the server.
  std::unique_ptr<client::Client> watcher;
  ASSERT_TRUE(
      client::Client::Create(SecureOpts(t, sec, dds::Role::kLearner, "watch"), &watcher).ok());
  EXPECT_FALSE(OnlyServerId(*watcher).empty()) << srv.ReadLog();
  watcher.reset();
  EXPECT_EQ(srv.Stop(5.0), 0) << srv.ReadLog();
}

TEST(SecurityIt, TakeoverAndStageRestOnTheAuthenticatedRole) {
  auto t = MakeTestDds("sectake");
  const std::string sec = InitSecurity(t);
  server::ChildProcess srv;
  ASSERT_TRUE(StartSecureServer(t, sec, &srv).ok());
  std::unique_ptr<client::Client> learner, planner, scheduler;
  ASSERT_TRUE(
      client::Client::Create(SecureOpts(t, sec, dds::Role::kLearner, "learner"), &learner).ok());
  ASSERT_TRUE(
      client::Client::Create(SecureOpts(t, sec, dds::Role::kPlanner, "planner"), &planner).ok());
  ASSERT_TRUE(
      client::Client::Create(SecureOpts(t, sec, dds::Role::kScheduler, "sched"), &scheduler).ok());
  const std::string id = OnlyServerId(*learner);
  ASSERT_FALSE(id.empty()) << srv.ReadLog();
  ASSERT_TRUE(planner->WaitForServer(id, 20.0).ok());
  ASSERT_TRUE(scheduler->WaitForServer(id, 20.0).ok());
  ASSERT_TRUE(learner->Attach({{id, 0}}, client::AttachOptions{}).ok());
  // The scheduler schedules a free env's next episode (keep_owner) ...
  msg::Control c;
  c.command(msg::CONTROL_RESET);
  c.env_ids({1});
  c.keep_owner(true);
  msg::ControlReply reply;
  const Status sched = scheduler->SendControl(id, c, 5.0, &reply);
  EXPECT_TRUE(sched.ok()) << sched.ToString();
  // ... but sends no plain RESET, and drives nothing.
  c.keep_owner(false);
  const Status plain = scheduler->SendControl(id, c, 5.0, &reply);
  EXPECT_FALSE(plain.ok());
  EXPECT_NE(plain.message().find("role scheduler may not"), std::string::npos) << plain.ToString();
  const Status drive = scheduler->Attach({{id, 1}}, client::AttachOptions{});
  EXPECT_FALSE(drive.ok());
  EXPECT_NE(drive.message().find("may not write actions"), std::string::npos) << drive.ToString();
  // The planner drives a free env ...
  ASSERT_TRUE(planner->Attach({{id, 1}}, client::AttachOptions{}).ok());
  // ... but may not take the learner's, whatever flag it sets.
  std::unique_ptr<client::Client> planner2;
  ASSERT_TRUE(
      client::Client::Create(SecureOpts(t, sec, dds::Role::kPlanner, "planner2"), &planner2).ok());
  ASSERT_TRUE(planner2->WaitForServer(id, 20.0).ok());
  client::AttachOptions take;
  take.takeover = true;
  const Status st = planner2->Attach({{id, 0}}, take);
  EXPECT_FALSE(st.ok());
  EXPECT_NE(st.message().find("role planner may not take over"), std::string::npos)
      << st.ToString();
  // The curriculum is the learner's.
  const Status stage = planner->SetStage(id, 3, 5.0);
  EXPECT_FALSE(stage.ok());
  EXPECT_NE(stage.message().find("may not set the curriculum stage"), std::string::npos)
      << stage.ToString();
  EXPECT_TRUE(learner->SetStage(id, 3, 5.0).ok());
  // A learner may take over (the flag is honoured for the role allowed it).
  std::unique_ptr<client::Client> learner2;
  ASSERT_TRUE(
      client::Client::Create(SecureOpts(t, sec, dds::Role::kLearner, "learner2"), &learner2).ok());
  ASSERT_TRUE(learner2->WaitForServer(id, 20.0).ok());
  EXPECT_TRUE(learner2->Attach({{id, 1}}, take).ok());
  client::ServerInfo si;
  ASSERT_TRUE(learner->Server(id, &si));
  learner2.reset();
  planner2.reset();
  scheduler.reset();
  planner.reset();
  learner.reset();
  EXPECT_EQ(srv.Stop(5.0), 0) << srv.ReadLog();
}

// `navsafe eval --security DIR` checks DIR for every role before it starts
// anything, and names the file that is wrong.
TEST(SecurityIt, LauncherChecksTheDirectoryBeforeStarting) {
  auto t = MakeTestDds("seclaunch");
  const std::string sec = InitSecurity(t);
  ASSERT_EQ(::unlink((sec + "/evaluator/key.pem").c_str()), 0);
  for (const auto& [dir, file] : std::vector<std::pair<std::string, std::string>>{
           {t.dir + "/none", t.dir + "/none/ca/cert.pem"}, {sec, sec + "/evaluator/key.pem"}}) {
    server::ChildProcess p;
    ASSERT_TRUE(p.Start({NAVSAFE_LAUNCHER_EXE, "eval", "--security", dir, "--episodes", "1",
                         "--out", t.dir + "/out"},
                        {{"NAVSAFE_SECURITY", ""}}, t.dir + "/launch.log")
                    .ok());
    int code = -1;
    if (!p.Wait(30.0, &code)) p.Kill();
    const std::string log = p.ReadLog();
    EXPECT_EQ(code, 1) << log;
    EXPECT_NE(log.find(file), std::string::npos) << log;
    EXPECT_EQ(log.find("started"), std::string::npos) << "a process was started:\n" << log;
  }
}

// PKI-DH binds the GUID prefix to the certificate subject: each identity's
// participant has a prefix RoleOfPrefix maps back to its role, and an
// unsecured one maps to none.
TEST(SecurityIt, EachIdentitysPrefixNamesItsRole) {
  auto t = MakeTestDds("secprefix");
  const std::string sec = InitSecurity(t);
  for (dds::Role role : dds::AllRoles()) {
    dds::DdsOptions o;
    o.domain_id = t.domain;
    o.partition = t.partition;
    o.transport = dds::Transport::kLoopback;
    o.clean_zombie_shm = false;
    o.security_dir = sec;
    o.security_role = role;
    fdds::DomainParticipant* p = nullptr;
    const Status st = dds::CreateParticipant(o, nullptr, fdds::StatusMask::none(), &p);
    ASSERT_TRUE(st.ok()) << st.ToString();
    EXPECT_EQ(dds::RoleOfPrefix(dds::PrefixOf(p->guid())), role) << dds::RoleName(role);
    dds::DeleteParticipant(p);
  }
  dds::DdsOptions o;
  o.domain_id = t.domain;
  o.transport = dds::Transport::kLoopback;
  o.clean_zombie_shm = false;
  fdds::DomainParticipant* p = nullptr;
  ASSERT_TRUE(dds::CreateParticipant(o, nullptr, fdds::StatusMask::none(), &p).ok());
  EXPECT_EQ(dds::RoleOfPrefix(dds::PrefixOf(p->guid())), dds::Role::kNone);
  dds::DeleteParticipant(p);
}

}  // namespace
}  // namespace testing
}  // namespace navsafe
